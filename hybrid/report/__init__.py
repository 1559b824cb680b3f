"""Outputs people look at: PNG views, the JSON report and the self-contained HTML report."""

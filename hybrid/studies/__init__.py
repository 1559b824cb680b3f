"""[Dual-task]'s comparisons and [DetSMRF]'s Table 2 as runnable, restartable studies.

=====================  ===================================================================
``catalog``            :data:`STUDIES`: each a table of rows read from trained cells, with
                       the paper's figures
``budget``             :class:`Budget` (data and training of every cell), :data:`BUDGETS`
                       (``small`` for 2 CPU cores, ``paper`` for a GPU)
``runner``             :func:`run_studies` / :class:`StudyRunner`: data, cached cells,
                       predictions on the test split
``tables``             scores from the saved predictions, JSON and Markdown tables
=====================  ===================================================================

>>> from hybrid.studies import STUDIES
>>> STUDIES["rules"].source
'[Dual-task] Tables 8-9'
>>> run_studies(["scene", "rules"], "studies", budget=get_budget("small"))  # doctest: +SKIP

The command line is ``hybrid study``; docs/studies.md lists the studies, the budgets and
their cost. Names are imported lazily, so the command's ``--help`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "BUDGETS": "budget", "Budget": "budget", "get_budget": "budget",
    "STUDIES": "catalog", "Cell": "catalog", "Row": "catalog", "Study": "catalog",
    "get_studies": "catalog", "StudyRunner": "runner", "run_studies": "runner",
    "build_table": "tables", "row_scores": "tables", "to_markdown": "tables",
    "write_table": "tables",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hybrid.studies' has no attribute {name!r}")
    return getattr(importlib.import_module(f"hybrid.studies.{_EXPORTS[name]}"), name)

"""Execute the research notebooks and render them to HTML under docs/notebooks/.

Usage: python scripts/render_notebooks.py [NOTEBOOK ...]   (default: notebooks/*.ipynb)

Each notebook runs in a fresh temporary folder (as the test suite runs it); its HTML starts
with a comment holding :func:`source_hash` of the notebook's cells, which
tests/test_notebooks.py compares with the notebook to tell a stale rendering. The exporter's
stylesheet (the same 260 kB in every page) is written once, to docs/notebooks/notebook.css,
and each page links it. The exporter's head scripts (require.js, MathJax, a mermaid loader, all
fetched from a CDN) are dropped: the notebooks use no widgets, formulas or diagrams, and the
pages then read offline with nothing left to fetch.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HTML_DIR = ROOT / "docs" / "notebooks"
MARK = "<!-- notebook-source-sha256: {} -->\n"
CSS_NAME = "notebook.css"
STYLE_BLOCK = re.compile(r"<style[^>]*>(.*?)</style>\s*", flags=re.S)
SCRIPT_BLOCK = re.compile(r"<script[^>]*>.*?</script>\s*", flags=re.S)


def source_hash(notebook) -> str:
    """SHA-256 of the notebook's cell types and sources (outputs and metadata ignored)."""
    cells = [[c["cell_type"], c["source"]] for c in notebook["cells"]]
    return hashlib.sha256(json.dumps(cells).encode()).hexdigest()


def share_styles(page: str) -> tuple[str, str]:
    """The page with its ``<style>`` blocks replaced by one link to :data:`CSS_NAME`, and
    the stylesheet those blocks held."""
    css = "\n".join(block.strip() for block in STYLE_BLOCK.findall(page))
    first = STYLE_BLOCK.search(page)
    if first is None:
        return page, css
    link = f'<link rel="stylesheet" href="{CSS_NAME}">\n'
    head, tail = page[: first.start()], STYLE_BLOCK.sub("", page[first.start():])
    return head + link + tail, css


def drop_head_scripts(page: str) -> str:
    """The page without the ``<script>`` blocks of its ``<head>`` (body scripts stay)."""
    end = page.find("</head>")
    if end < 0:
        return page
    return SCRIPT_BLOCK.sub("", page[:end]) + page[end:]


def render(path: Path, timeout: int = 600) -> Path:
    """Execute ``path`` and write ``docs/notebooks/<stem>.html``; returns the HTML path."""
    import nbformat
    from nbclient import NotebookClient
    from nbconvert import HTMLExporter

    from hybrid.fileio import write_atomic

    notebook = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:
        NotebookClient(notebook, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": tmp}}).execute()
    page, _ = HTMLExporter().from_notebook_node(notebook)
    page, css = share_styles(drop_head_scripts(page))
    css_path = HTML_DIR / CSS_NAME
    if not css_path.is_file() or css_path.read_text() != css:
        write_atomic(css_path, lambda p: p.write_text(css))
    text = MARK.format(source_hash(notebook)) + page
    return write_atomic(HTML_DIR / f"{path.stem}.html", lambda p: p.write_text(text))


def main(argv: list[str]) -> int:
    paths = [Path(a) for a in argv] or sorted((ROOT / "notebooks").glob("*.ipynb"))
    for path in paths:
        tic = time.perf_counter()
        out = render(path)
        print(f"{path.name}: {time.perf_counter() - tic:.1f} s -> {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

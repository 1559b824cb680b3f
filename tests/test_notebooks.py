"""Every research notebook runs top to bottom (they are the toolkit's examples), and its
HTML rendering under docs/notebooks/ is that of its current cells."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _render_module():
    spec = importlib.util.spec_from_file_location("render_notebooks",
                                                  ROOT / "scripts" / "render_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 5
    assert {"01_segmentation", "02_mrf", "03_rules", "04_pipeline", "06_studies"} <= {
        p.stem for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_draws(path, tmp_path):
    notebook = nbformat.read(path, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    figures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert figures, f"{path.name} draws no figure"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_rendered_html_is_up_to_date(path):
    render = _render_module()
    html = ROOT / "docs" / "notebooks" / f"{path.stem}.html"
    assert html.is_file(), f"{html} is missing: run scripts/render_notebooks.sh {path}"
    first = html.read_text().split("\n", 1)[0]
    digest = render.source_hash(nbformat.read(path, as_version=4))
    assert first == render.MARK.format(digest).strip(), (
        f"{html.name} was rendered from other cells than {path.name}'s: run "
        f"scripts/render_notebooks.sh {path}")
    assert 'src="data:image/png;base64,' in html.read_text()
    assert f'<link rel="stylesheet" href="{render.CSS_NAME}">' in html.read_text()
    assert "<style" not in html.read_text()
    assert "cdnjs" not in html.read_text().split("</head>")[0]
    assert (html.parent / render.CSS_NAME).stat().st_size > 0


def test_drop_head_scripts_keeps_the_body_scripts():
    render = _render_module()
    page = ('<html><head><script src="https://cdn/x.js"></script>\n<meta/>'
            '<script type="text/x-mathjax-config">\nMathJax.Hub.Config({});\n</script>\n'
            "</head><body><script>draw()</script></body></html>")
    assert render.drop_head_scripts(page) == (
        "<html><head><meta/></head><body><script>draw()</script></body></html>")
    assert render.drop_head_scripts("<p>no head</p>") == "<p>no head</p>"


def test_share_styles_moves_every_style_block_into_one_link():
    render = _render_module()
    page = ("<html><head><title>t</title><style>a { x: 1 }</style>\n"
            "<style type='text/css'>b { y: 2 }</style>\n</head><body>hi</body></html>")
    linked, css = render.share_styles(page)
    assert css == "a { x: 1 }\nb { y: 2 }"
    assert linked == ('<html><head><title>t</title><link rel="stylesheet" href="notebook.css">\n'
                      "</head><body>hi</body></html>")
    assert render.share_styles("<p>no style</p>") == ("<p>no style</p>", "")


def test_source_hash_ignores_outputs_but_not_sources():
    render = _render_module()
    book = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(1)")])
    before = render.source_hash(book)
    book.cells[0].outputs = [nbformat.v4.new_output("stream", text="1\n")]
    book.cells[0].execution_count = 3
    assert render.source_hash(book) == before
    book.cells[0].source = "print(2)"
    assert render.source_hash(book) != before

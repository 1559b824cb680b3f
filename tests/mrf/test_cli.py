"""`hybrid mrf GRAPH.npz`: solve a stored MRF from the command line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import mrf
from hybrid.cli.main import main
from hybrid.cli.mrf import load_graph
from hybrid.errors import InputError

UNARY = np.array([[0.0, 1.0], [0.6, 0.0], [0.0, 1.0], [1.0, 0.2]])
EDGES = np.array([[0, 1], [1, 2], [2, 3]])
NORMALS = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0]])


@pytest.fixture
def weights_file(tmp_path):
    path = tmp_path / "graph.npz"
    np.savez(path, unary=UNARY, edges=EDGES, weights=np.array([0.5, 0.5, 0.5]))
    return path


@pytest.fixture
def normals_file(tmp_path):
    path = tmp_path / "normals.npz"
    np.savez(path, unary=UNARY, edges=EDGES, normals=NORMALS, contact=np.array([1, 2, 3]))
    return path


def test_solves_weights_file_and_writes_labels(weights_file, tmp_path, capsys):
    out = tmp_path / "out" / "labels.npz"
    assert main(["mrf", str(weights_file), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    expected = mrf.solve(UNARY, EDGES, [0.5, 0.5, 0.5])
    assert "4 nodes, 3 edges, 2 labels; weights from file" in text
    assert f"cycle 0 (initial): energy {expected.history[0]:.6f}" in text
    assert f"final energy {expected.energy:.6f}" in text and "(converged)" in text
    with np.load(out) as saved:
        np.testing.assert_array_equal(saved["labels"], expected.labels)
        np.testing.assert_allclose(saved["history"], expected.history)
        assert str(saved["method"]) == "expansion"
    assert sorted(p.name for p in out.parent.iterdir()) == ["labels.npz"]  # no temp files


def test_normals_file_uses_lam_eta_and_contact(normals_file, capsys):
    assert main(["mrf", str(normals_file), "--method", "exact", "--lam", "2", "--eta",
                 "0.5"]) == 0
    text = capsys.readouterr().out
    weights = mrf.pairwise_weights(NORMALS, EDGES, 2.0, 0.5, contact=[1, 2, 3])
    expected = mrf.brute_force(UNARY, EDGES, weights)
    assert "(lam=2, eta=0.5, contact counts)" in text
    assert f"exact: final energy {expected.energy:.6f}" in text


def test_max_cycles_is_reported(weights_file, capsys):
    assert main(["mrf", str(weights_file), "--method", "icm", "--max-cycles", "1"]) == 0
    assert "icm: final energy" in capsys.readouterr().out


def _write(tmp_path, **arrays):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(("arrays", "options", "match"), [
    ({"unary": UNARY}, {}, r"lacks array\(s\) \['edges'\]"),
    ({"unary": UNARY, "edges": EDGES}, {}, "has neither weights"),
    ({"unary": UNARY, "edges": EDGES, "weights": np.ones(3), "normals": NORMALS}, {},
     "has both weights and normals"),
    ({"unary": UNARY, "edges": EDGES, "weights": np.ones(3)}, {"lam": 1.0},
     "--lam/--eta do not apply"),
])
def test_load_graph_rejects_bad_files(tmp_path, arrays, options, match):
    with pytest.raises(InputError, match=match):
        load_graph(_write(tmp_path, **arrays), **options)


def test_load_graph_rejects_non_npz(tmp_path):
    path = tmp_path / "graph.npz"
    path.write_text("not a zip")
    with pytest.raises(InputError, match="not a readable .npz file"):
        load_graph(path)


@pytest.mark.parametrize(("arrays", "args", "message"), [
    ({"unary": UNARY}, [], "lacks array(s) ['edges']"),
    ({"unary": UNARY, "edges": EDGES, "weights": -np.ones(3)}, [], "weights must be >= 0"),
    ({"unary": UNARY, "edges": EDGES, "normals": NORMALS}, ["--max-cycles", "0"],
     "max_cycles == 0, must be >= 1"),
])
def test_errors_are_one_line_and_exit_1(tmp_path, capsys, arrays, args, message):
    assert main(["mrf", str(_write(tmp_path, **arrays)), *args]) == 1
    err = capsys.readouterr().err
    assert err.startswith("hybrid mrf: error: ") and message in err
    assert err.count("\n") == 1


def test_missing_file_and_unknown_method(tmp_path, capsys):
    assert main(["mrf", str(tmp_path / "nope.npz")]) == 1
    assert "nope.npz does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["mrf", str(tmp_path / "nope.npz"), "--method", "gibbs"])
    assert exit_info.value.code == 2


def test_console_script_in_a_subprocess(weights_file):
    done = subprocess.run([sys.executable, "-m", "hybrid.cli.main", "mrf", str(weights_file),
                           "--method", "swap"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "swap: final energy" in done.stdout


def test_help_lists_every_solver_without_importing_them(modules_loaded_by):
    from hybrid.cli.mrf import METHODS

    assert METHODS == {name: solver.description for name, solver in mrf.SOLVERS.items()}
    # `hybrid --help` builds every sub-parser: none may load the heavy libraries
    code = "from hybrid.cli.main import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
    assert modules_loaded_by(code, ("numba", "torch", "pandas", "maxflow", "scipy", "mrf",
                                    "sklearn", "mlxtend", "segmentation.estimator",
                                    "rules.miner", "laspy")) == []

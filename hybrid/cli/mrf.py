"""`hybrid mrf`: solve a Potts MRF saved as an .npz file and report its energies."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_file, write_atomic

if TYPE_CHECKING:
    import mrf

_DESCRIPTION = """\
Solve E(y) = sum_v unary[v, y_v] + sum_(i,j) w_ij [y_i != y_j] for a graph stored in
GRAPH.npz with arrays
  unary   (V, C) float   data costs (e.g. -log probabilities)
  edges   (E, 2) int     node pairs
and either
  weights (E,)   float   final Potts weights (lambda already applied), or
  normals (V, 3) float   node normals: w_ij = lam * c_ij * [|<n_i, n_j>| > eta],
  contact (E,)   float   optional contact counts c_ij (normalised to mean 1; else 1).
Prints the energy of the initial labeling (unary argmin), after every cycle, and the
time. With --out, writes LABELS.npz (labels, energy, history, time, method) atomically.
"""


#: mrf.SOLVERS' names and descriptions, spelled out so that `hybrid --help` need not import
#: the solvers (numba, PyMaxflow); tests/mrf/test_cli.py checks them against mrf.SOLVERS.
METHODS = {
    "expansion": "alpha-expansion graph cuts (within 2x of the optimum for Potts)",
    "swap": "alpha-beta swap graph cuts",
    "icm": "iterated conditional modes (weak; for contrast)",
    "exact": "brute force over all labelings (tiny graphs only)",
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    methods = ", ".join(f"{name}: {description}" for name, description in METHODS.items())
    parser = subparsers.add_parser(
        "mrf", help="solve a Potts MRF (graph cuts) stored in an .npz file",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("graph", type=Path, metavar="GRAPH.npz", help="the MRF to solve")
    parser.add_argument("--method", choices=sorted(METHODS), default="expansion",
                        help=f"solver (default: expansion). {methods}")
    parser.add_argument("--lam", type=float, default=None,
                        help="smoothing constant lambda when weights come from normals "
                             "(default: 0.5, [DetSMRF])")
    parser.add_argument("--eta", type=float, default=None,
                        help="normal gate threshold on |<n_i, n_j>| (default: 0.8, [DetSMRF])")
    parser.add_argument("--max-cycles", type=int, default=100,
                        help="most solver cycles (default: 100)")
    parser.add_argument("--out", type=Path, default=None, metavar="LABELS.npz",
                        help="write the labels and energies here (default: print only)")
    parser.set_defaults(func=run)


def load_graph(path: Path, lam: float | None = None, eta: float | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Read ``(unary, edges, weights, how the weights were made)`` from an MRF .npz file."""
    import mrf
    from hybrid.data.fileformats.common import load_npz

    check_input_file(path, "graph")
    arrays = load_npz(path)  # declared array sizes checked before loading
    missing = [key for key in ("unary", "edges") if key not in arrays]
    if missing:
        raise InputError(f"{path} lacks array(s) {missing}; it has {sorted(arrays)} and needs "
                         f"unary (V, C), edges (E, 2) and weights (E,) or normals (V, 3)")
    unary, edges = arrays["unary"], arrays["edges"]
    if "weights" in arrays:
        if "normals" in arrays:
            raise InputError(f"{path} has both weights and normals; keep one of them")
        if lam is not None or eta is not None:
            raise InputError(f"{path} stores final weights, so --lam/--eta do not apply; drop "
                             f"them or store normals instead of weights")
        return unary, edges, arrays["weights"], "weights from file"
    if "normals" not in arrays:
        raise InputError(f"{path} has neither weights (E,) nor normals (V, 3); add one")
    lam = 0.5 if lam is None else lam
    eta = 0.8 if eta is None else eta
    weights = mrf.pairwise_weights(arrays["normals"], edges, lam=lam, eta=eta,
                                   contact=arrays.get("contact"))
    how = f"weights from normals (lam={lam:g}, eta={eta:g}" + (
        ", contact counts)" if "contact" in arrays else ")")
    return unary, edges, weights, how


def run(args: argparse.Namespace) -> int:
    import mrf

    if args.out is not None:
        check_output_file(args.out, [args.graph], flag="--out")
    unary, edges, weights, how = load_graph(args.graph, args.lam, args.eta)
    result = mrf.solve(unary, edges, weights, method=args.method, max_cycles=args.max_cycles)
    n_nodes, n_labels = np.shape(unary)
    print(f"{args.graph}: {n_nodes} nodes, {len(weights)} edges, {n_labels} labels; {how}")
    print(f"cycle 0 (initial): energy {format_energy(result.history[0])}")
    for cycle, value in enumerate(result.history[1:], start=1):
        print(f"cycle {cycle}: energy {format_energy(value)}")
    state = "converged" if result.converged else f"stopped at --max-cycles {args.max_cycles}"
    print(f"{result.method}: final energy {format_energy(result.energy)} after "
          f"{result.iterations} cycle(s) in {result.time:.3f} s ({state})")
    if args.out is not None:
        write_atomic(args.out, lambda tmp: _save(tmp, result))
        print(f"wrote {args.out}")
    return 0


def format_energy(value: float) -> str:
    """Six decimals, or scientific notation beyond 1e12 (huge unaries would otherwise
    print hundreds of digits)."""
    return f"{value:.6f}" if abs(value) < 1e12 else f"{value:.6e}"


def _save(path: Path, result: mrf.MRFResult) -> None:
    with open(path, "wb") as handle:  # a handle, so numpy does not append ".npz"
        np.savez(handle, labels=result.labels, energy=result.energy,
                 history=np.asarray(result.history), time=result.time, method=result.method)

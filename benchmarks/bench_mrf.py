"""Speed and quality of the mrf solvers on random geometric segment graphs, against GCO.

Instances mimic a segment adjacency graph: nodes are random points in the unit square
joined to their ``k`` nearest neighbours (mean degree about 6), the ground truth is a
Voronoi partition into regions with a random label (15 labels), unaries are
``-log softmax(onehot(truth) + N(0, 1))`` and the pairwise weights come from
``mrf.pairwise_weights`` (lambda = 0.5, eta = 0.8, one noisy normal per region, random
contact counts).

GCO-v3 (``gco-wrapper``, ``pip install .[bench]``) runs on the same instances in the same
process. GCO takes int32 costs, so unaries and weights are multiplied by
``GCO_SCALE / max(max unary, max weight)`` and rounded to integers (GCO_SCALE = 2**20:
each term keeps about 6 significant digits and no sum of terms near a node can reach
2**31); GCO's labeling is then scored with our float energy, so the energy ratio
compares the two labelings on the same float energy. GCO starts from label 0
everywhere (setting its initial labels goes through a Python loop per node), ours from
the unary argmin.

Usage: ``python benchmarks/bench_mrf.py [--sizes 1000 10000 100000] [--labels 15]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import peak_rss_mb
from scipy.spatial import cKDTree

import mrf

GCO_SCALE = 2**20


def make_instance(n_nodes: int, n_labels: int = 15, k: int = 5, seed: int = 0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random geometric segment graph: ``(unary, edges, weights)``."""
    rng = np.random.default_rng(seed)
    xy = rng.random((n_nodes, 2))
    _, nn = cKDTree(xy).query(xy, k + 1)
    edges = np.stack([np.repeat(np.arange(n_nodes), k), nn[:, 1:].ravel()], axis=1)
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    n_regions = max(n_labels, n_nodes // 150)
    seeds = rng.random((n_regions, 2))
    region = cKDTree(seeds).query(xy)[1]
    truth = rng.integers(0, n_labels, n_regions)[region]
    logits = 1.0 * np.eye(n_labels)[truth] + rng.normal(size=(n_nodes, n_labels))
    log_p = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
    region_normals = rng.normal(size=(n_regions, 3))
    normals = region_normals[region] + 0.1 * rng.normal(size=(n_nodes, 3))
    contact = rng.integers(1, 50, edges.shape[0])
    weights = mrf.pairwise_weights(normals, edges, lam=0.5, eta=0.8, contact=contact)
    return -log_p, edges, weights


def run_gco(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray
            ) -> tuple[np.ndarray, float, float]:
    """GCO alpha-expansion on integer-scaled costs: ``(labels, wall s, cpu s)``."""
    import gco

    scale = GCO_SCALE / max(unary.max(), weights.max())
    unary_int = np.rint(unary * scale).astype(np.int32)
    weights_int = np.rint(weights * scale).astype(np.int32)
    potts = (1 - np.eye(unary.shape[1])).astype(np.int32)
    start, cpu = time.perf_counter(), time.process_time()
    # integer inputs and down_weight_factor=1: GCO uses our rounded costs unchanged
    labels = gco.cut_general_graph(edges.astype(np.int32), weights_int, unary_int, potts,
                                   n_iter=-1, algorithm="expansion", down_weight_factor=1)
    return labels.astype(np.int64), time.perf_counter() - start, time.process_time() - cpu


def run_ours(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, method: str
             ) -> tuple[mrf.MRFResult, float]:
    """``mrf.solve``: ``(result, cpu s)``; ``result.time`` is the wall time."""
    cpu = time.process_time()
    result = mrf.solve(unary, edges, weights, method, max_cycles=1000)
    return result, time.process_time() - cpu




def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--labels", type=int, default=15)
    parser.add_argument("--repeats", type=int, default=3, help="best of N timings")
    parser.add_argument("--no-gco", action="store_true", help="skip the GCO comparison")
    args = parser.parse_args()
    print(f"GCO costs: round(x * {GCO_SCALE} / max term) to int32; energies scored in float")
    print("times in seconds (wall and CPU; the machine is shared, so CPU time is the steadier "
          f"figure), best of {args.repeats}; ratios are ours / GCO, time ratio on CPU time")
    print(f"{'nodes':>7} {'edges':>7} {'deg':>4} | {'exp wall':>8} {'exp cpu':>7} {'cyc':>3} "
          f"{'cpu/cyc':>7} {'nodes/s':>8} {'E exp':>12} | {'icm cpu':>7} {'E icm':>12} | "
          f"{'gco wall':>8} {'gco cpu':>7} {'E gco':>12} {'E ratio':>8} {'t ratio':>7} | "
          f"{'RSS MB':>6}")
    for n in args.sizes:
        unary, edges, weights = make_instance(n, args.labels, seed=n)
        ours, cpu = min((run_ours(unary, edges, weights, "expansion")
                         for _ in range(args.repeats)), key=lambda r: r[1])
        icm, icm_cpu = run_ours(unary, edges, weights, "icm")
        line = (f"{n:>7} {edges.shape[0]:>7} {2 * edges.shape[0] / n:>4.1f} | {ours.time:>8.3f} "
                f"{cpu:>7.3f} {ours.iterations:>3} {cpu / ours.iterations:>7.3f} "
                f"{n / cpu:>8.0f} {ours.energy:>12.3f} | {icm_cpu:>7.3f} {icm.energy:>12.3f} | ")
        if args.no_gco:
            line += f"{'-':>8} {'-':>7} {'-':>12} {'-':>8} {'-':>7} | "
        else:
            labels, wall_gco, cpu_gco = min((run_gco(unary, edges, weights)
                                             for _ in range(args.repeats)), key=lambda r: r[2])
            energy_gco = mrf.energy(labels, unary, edges, weights)
            line += (f"{wall_gco:>8.3f} {cpu_gco:>7.3f} {energy_gco:>12.3f} "
                     f"{ours.energy / energy_gco:>8.5f} {cpu / cpu_gco:>7.2f} | ")
        print(line + f"{peak_rss_mb():>6.0f}", flush=True)


if __name__ == "__main__":
    main()

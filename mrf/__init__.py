"""Potts MRFs over segment, voxel or point graphs, solved with graph cuts (seed 001 §3).

The energy of a labeling ``y`` of a graph with nodes ``v`` and edges ``(i, j)`` is

``E(y) = sum_v U[v, y_v] + sum_(i,j) w_ij [y_i != y_j]``

with plain arrays: ``unary`` (n_nodes, n_labels), ``edges`` (n_edges, 2), ``weights``
(n_edges,). :func:`solve` minimises it with alpha-expansion (default), alpha-beta swap,
ICM or brute force; :func:`contrast_weights` gives GrabCut-style edge factors
(boundary, colour contrast, normal angle); :class:`SegmentMRF` and :class:`VoxelMRF` build the energy from
per-point class probabilities (DetS3DMRF and Det3DMRF of seed 001). No torch, no
``hybrid``: the package stands alone.

>>> import numpy as np, mrf
>>> result = mrf.solve(np.array([[0.0, 2.0], [1.0, 0.0]]), [[0, 1]], [1.5])
>>> result.labels.tolist(), result.energy
([0, 0], 1.0)
"""

from mrf._validation import check_graph
from mrf.contrast import contrast_beta, contrast_weights
from mrf.energy import energy, pairwise_weights, unary_from_point_probs
from mrf.result import Move, MRFResult
from mrf.segment_mrf import SegmentMRF, segment_mrf
from mrf.solvers import (
    SOLVERS,
    alpha_beta_swap,
    alpha_expansion,
    brute_force,
    icm,
    solve,
)
from mrf.voxel import VoxelMRF, voxel_edges, voxel_mrf, voxelize

__all__ = [
    "SOLVERS",
    "MRFResult",
    "Move",
    "SegmentMRF",
    "VoxelMRF",
    "alpha_beta_swap",
    "alpha_expansion",
    "brute_force",
    "check_graph",
    "contrast_beta",
    "contrast_weights",
    "energy",
    "icm",
    "pairwise_weights",
    "segment_mrf",
    "solve",
    "unary_from_point_probs",
    "voxel_edges",
    "voxel_mrf",
    "voxelize",
]

"""Curvature-ordered seeded region growing (step 3 of [DetSMRF]'s Algorithm 1).

Regions start, one after another, at the unlabelled point of minimum curvature. Each
seed ``s`` of the current region visits its k nearest neighbours; an unlabelled
neighbour ``q`` joins when

* ``|<n_s, n_q>| > cos(theta)`` -- the normals differ by less than ``theta``, sign
  ignored (normals are sign-ambiguous), and
* ``||rgb_s - rgb_q|| < d`` -- RGB (0-255) Euclidean distance to the *current seed*
  (skipped when colours are not used);

a joined point becomes a seed itself when its curvature is below ``c``. The
comparison is against the current seed, not the region's first point, as in PCL.

One O(n k) numba pass with a flat FIFO queue; the tie order of equal curvatures is
the (stable) point order, so the result is deterministic.
"""

from __future__ import annotations

import numba
import numpy as np

__all__: list[str] = []


def _grow(neighbors: np.ndarray, normals: np.ndarray, colors: np.ndarray | None,
          curvature: np.ndarray, theta_deg: float, color_threshold: float,
          curvature_threshold: float, order: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Region id of every point, and the number of regions.

    Assumes validated input: ``neighbors`` int32 (n, k) with entries in [-1, n),
    unit float32 ``normals`` (n, 3), float32 0-255 ``colors`` (n, 3) or None,
    float32 ``curvature`` (n,); ``order`` is ``np.argsort(curvature, kind="stable")``
    when the caller has it already.
    """
    if order is None:
        order = np.argsort(curvature, kind="stable")
    cos_theta = float(np.cos(np.deg2rad(theta_deg)))
    use_color = colors is not None
    palette = colors if use_color else np.zeros((1, 3), np.float32)
    labels = np.empty(len(curvature), np.int64)
    n_regions = _grow_kernel(order, neighbors, normals, palette, use_color, curvature,
                             cos_theta, float(color_threshold) ** 2,
                             float(curvature_threshold), labels)
    return labels, n_regions


@numba.njit(cache=True, nogil=True)
def _grow_kernel(order, neighbors, normals, colors, use_color, curvature, cos_theta,
                 color_threshold2, curvature_threshold, labels):  # pragma: no cover - numba
    labels[:] = -1
    queue = np.empty(len(order), np.int64)
    k = neighbors.shape[1]
    region = 0
    for start in order:
        if labels[start] >= 0:
            continue
        labels[start] = region
        queue[0] = start
        head, tail = 0, 1
        while head < tail:
            s = queue[head]
            head += 1
            sx, sy, sz = normals[s, 0], normals[s, 1], normals[s, 2]
            for j in range(k):
                q = neighbors[s, j]
                if q < 0 or labels[q] >= 0:
                    continue
                dot = sx * normals[q, 0] + sy * normals[q, 1] + sz * normals[q, 2]
                if abs(dot) <= cos_theta:
                    continue
                if use_color:
                    dr = colors[s, 0] - colors[q, 0]
                    dg = colors[s, 1] - colors[q, 1]
                    db = colors[s, 2] - colors[q, 2]
                    if dr * dr + dg * dg + db * db >= color_threshold2:
                        continue
                labels[q] = region
                if curvature[q] < curvature_threshold:
                    queue[tail] = q
                    tail += 1
        region += 1
    return region

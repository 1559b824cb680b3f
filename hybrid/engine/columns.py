"""Which points make a sample: whole-room draws and vertical columns of a room.

:func:`sample_indices` draws a whole-room training sample; :func:`partition` cuts a set
of points into inference chunks that cover every point.

Columns are the dense local samples of two-scale segmentation.

A column is every point whose frame coordinates ``uv`` (:class:`~hybrid.engine.features.
RoomFrame`, metres) lie in the square of side ``size`` around a centre, at every height.
Training draws centres at random points of the room (optionally weighted by class, so
that columns around rare classes are drawn more often: :func:`center_weights`) and
``n_points`` of the column's points (:func:`column_indices`); inference covers the room
with an overlapping grid of columns (:func:`grid_centers`) and cuts each into chunks of
``n_points`` so that every point is predicted (:func:`column_chunks`).
"""

from __future__ import annotations

import numpy as np

from hybrid.engine.losses import class_weights


def sample_indices(n_total: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """``n_points`` indices into ``n_total`` points, uniform over them.

    Without replacement when ``n_total >= n_points``; otherwise every point once (in a
    random order) followed by ``n_points - n_total`` draws with replacement.

    Returns
    -------
    ndarray of shape (n_points,), int64
    """
    perm = rng.permutation(n_total)
    if n_total >= n_points:
        return perm[:n_points]
    return np.concatenate([perm, rng.integers(0, n_total, n_points - n_total)])


def partition(n_total: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """Chunks (k, n_points) of indices into ``n_total`` points that hold every point:
    a random permutation cut into ``k = ceil(n_total / n_points)`` chunks, the last one
    filled up with random points (fewer points than ``n_points``: all once plus random
    repeats)."""
    k = max(1, -(-n_total // n_points))
    fill = rng.integers(0, n_total, k * n_points - n_total)
    return np.concatenate([rng.permutation(n_total), fill]).reshape(k, n_points)


def in_column(uv: np.ndarray, center: np.ndarray, size: float) -> np.ndarray:
    """Boolean mask (n,) of the points of ``uv`` (n, 2) in the column of side ``size``
    around ``center`` (2,) (boundary included)."""
    half = size / 2
    return (np.abs(uv[:, 0] - center[0]) <= half) & (np.abs(uv[:, 1] - center[1]) <= half)


def center_weights(labels: np.ndarray, counts: np.ndarray, mode: str) -> np.ndarray | None:
    """Probability of each point of a room being drawn as a column centre.

    Parameters
    ----------
    labels : ndarray of shape (n,), int64
        Classes of the room's points (-1: unlabelled).
    counts : ndarray of shape (n_classes,)
        Labelled points per class over the training rooms.
    mode : {"none", "balanced", "balanced_cbrt"}
        Class weights of :func:`hybrid.engine.losses.class_weights`; a point is drawn
        with probability proportional to its class's weight (unlabelled points: never,
        unless the room has no labelled point). ``"none"``: uniform over the points.

    Returns
    -------
    ndarray of shape (n,), float64, summing to 1, or None for uniform draws
    """
    weights = class_weights(counts, mode)
    if weights is None:
        return None
    p = np.where(labels >= 0, weights[np.maximum(labels, 0)], 0.0).astype(np.float64)
    total = p.sum()
    return None if total <= 0 else p / total


def column_indices(uv: np.ndarray, center: np.ndarray, size: float, n_points: int,
                   rng: np.random.Generator) -> np.ndarray:
    """``n_points`` indices of points in a column, uniform over the column.

    Without replacement when the column holds at least ``n_points`` points; otherwise
    every point once followed by draws with replacement. A column that holds no point
    (its centre is always a room point in training, so only on request) takes the point
    nearest to the centre.

    Returns
    -------
    ndarray of shape (n_points,), int64
    """
    members = np.flatnonzero(in_column(uv, center, size))
    if len(members) == 0:
        members = np.array([np.argmin(((uv - center) ** 2).sum(axis=1))])
    return members[sample_indices(len(members), n_points, rng)]


def grid_centers(lo: np.ndarray, hi: np.ndarray, size: float, stride: float) -> np.ndarray:
    """Centres (k, 2) of an overlapping grid of columns covering the box [lo, hi].

    Along each axis the centres are ``stride`` apart (``stride <= size``), the first and
    last ``size / 2`` inside the box ends (one centre in the middle when the box is no
    wider than a column), the grid centred on the box, so every point of the box lies in
    at least one column.
    """
    axes = []
    for a, b in zip(lo, hi, strict=True):
        extent = b - a
        # rounding can only add a column, never lose one
        count = 1 if extent <= size else int(np.ceil((extent - size) / stride)) + 1
        first = (a + b) / 2 - stride * (count - 1) / 2
        axes.append(first + stride * np.arange(count))
    gu, gv = np.meshgrid(*axes, indexing="ij")
    return np.stack([gu.ravel(), gv.ravel()], axis=1)


def column_chunks(uv: np.ndarray, size: float, stride: float, n_points: int, votes: int,
                  seed: int, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inference samples of the sliding grid: every point once per vote and column.

    Each non-empty column of :func:`grid_centers` is, for every vote, cut into
    ``ceil(m / n_points)`` chunks of a random permutation of its ``m`` points (the last
    one filled up with random points of the column).

    Parameters
    ----------
    uv : ndarray of shape (n, 2), metres
    size, stride : float, metres
    n_points, votes, seed : int
    lo, hi : ndarray of shape (2,)
        The room box in ``uv``.

    Returns
    -------
    chunks : ndarray of shape (k, n_points), int64
        Point indices of each sample.
    centers : ndarray of shape (k, 2), float64
        The column centre of each sample (``uv``).
    """
    chunks, centers = [], []
    for c, center in enumerate(grid_centers(lo, hi, size, stride)):
        members = np.flatnonzero(in_column(uv, center, size))
        if len(members) == 0:
            continue
        for vote in range(votes):
            part = members[partition(len(members), n_points,
                                     np.random.default_rng([seed, vote, c]))]
            chunks.append(part)
            centers.append(np.repeat(center[None], len(part), axis=0))
    return np.concatenate(chunks), np.concatenate(centers)

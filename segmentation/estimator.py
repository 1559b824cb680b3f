"""`RegionGrowing`: [DetSMRF]'s Algorithm 1 as an estimator, plus `region_growing(...)`.

Stages (each timed in ``timings_``):

``thinning``   voxel-grid representatives of very large clouds (``voxel_size``; else off)
``neighbors``  Morton sort, KD-tree, one k-NN table (wide enough for the sparse filter)
``filter``     sparse-point filter (density-aware radius for ``auto``), table of kept points
``normals``    covariance normals and curvature (skipped normals when given; curvature kept)
``growing``    curvature-ordered seeded region growing
``merging``    region adjacency graph, colour merging, small-region merging
``graph``      canonical ids, final adjacency (contracted), per-segment statistics
"""

from __future__ import annotations

import logging
import numbers
import time
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from pykdtree.kdtree import KDTree  # for annotations

from estimator_base import BaseEstimator, check_param
from segmentation._validation import (
    check_colors,
    check_normals,
    check_points,
)
from segmentation.filtering import AUTO_RADIUS_FACTOR, _auto_radius, _within
from segmentation.graph import _adjacency, _contract, _first_seen_ids, _segment_statistics
from segmentation.merging import _merge_by_color, _merge_small, _orientation_features
from segmentation.neighbors import (
    _build_tree,
    _knn_table,
    _morton_order,
    _query,
    _self_first,
)
from segmentation.normals import _normals
from segmentation.presets import PARAMETERS, PRESETS
from segmentation.seed_growth import _grow
from segmentation.segmentation import Segmentation
from segmentation.thinning import thin_to, voxel_thin

__all__ = ["RegionGrowing", "region_growing", "PRESETS"]

logger = logging.getLogger(__name__)

#: (type, minimum, maximum) of every parameter; the bounds are inclusive.
_RANGES: Mapping[str, tuple[type, float | None, float | None]] = {
    "k": (numbers.Integral, 3, None), "theta_deg": (numbers.Real, 0.0, 90.0),
    "color_threshold": (numbers.Real, 0.0, None),
    "curvature_threshold": (numbers.Real, 0.0, None),
    "min_size": (numbers.Integral, 0, None),
    "merge_color_threshold": (numbers.Real, 0.0, None),
    "merge_theta_deg": (numbers.Real, 0.0, 90.0), "sparse_k": (numbers.Integral, 0, None),
    "sparse_radius": (numbers.Real, 0.0, None), "voxel_size": (numbers.Real, 0.0, None),
}


class RegionGrowing(BaseEstimator):
    """Normal- and colour-based region-growing oversegmentation ([DetSMRF], Algorithm 1).

    Every parameter left as None takes the value of ``preset`` (see :data:`PRESETS`).

    Parameters
    ----------
    k : int, optional
        Neighbours per point, the point itself included, for normals, growing and the
        adjacency graph (>= 3). ``paper``: 30 (PCL's default); ``auto``: 15.
    theta_deg : float, optional
        Normal-angle threshold in degrees, sign ignored (0-90). Presets: 7.
    color_threshold : float, optional
        RGB (0-255) Euclidean distance to the current seed below which a point may join.
        Presets: 30.
    curvature_threshold : float, optional
        A joined point becomes a seed when its curvature is below this (0-1/3 range;
        >= 1/3 makes every point a seed). Presets: 0.05.
    min_size : int, optional
        Regions with fewer points merge into their closest neighbour (0 or 1: off).
        Presets: 30.
    merge_color_threshold : float, optional
        Adjacent regions whose mean colours differ by less than this merge (0: off).
        Presets: 10.
    merge_theta_deg : float, optional
        When set, colour merging also needs the mean normals within this angle.
        ``paper``: None (colour only, as in the paper); ``auto``: 15.
    sparse_k : int, optional
        Points with fewer than ``sparse_k`` neighbours within ``sparse_radius`` are
        removed (0: keep all, as PCL does). ``paper``: 40; ``auto``: 4.
    sparse_radius : float, optional
        Radius of the sparse filter, metres. ``paper``: 0.01. None under ``auto``:
        derived from the cloud (10 x the median distance to the ``sparse_k``-th
        neighbour), because the paper's 1 cm suits ~13 points/cm^2 and deletes most
        points of S3DIS-density scans.
    voxel_size : float, optional
        Segment one representative (mean position and colour) per occupied grid cell of
        this size, metres, and give every point its cell's segment (0: off).
        ``paper``: 0. None under ``auto``: clouds of more than 1.5M points get the cell
        that thins them to about 1.5M representatives, smaller clouds none
        (:func:`segmentation.auto_voxel_size`). With thinning, ``min_size`` and the
        growing work on cells; sizes, centroids and colours of the result count points.
    preset : {"auto", "paper"}, default="auto"
        Where unset parameters come from.
    use_color : bool, default=True
        Use the colour test in growing and colour merging. Needs ``rgb``.

    Attributes
    ----------
    segmentation_ : Segmentation
        The result.
    params_ : dict
        Parameters used (preset resolved; ``sparse_radius`` as derived).
    timings_ : dict of str to float
        Seconds per stage (neighbors, filter, normals, growing, merging, graph) and total.
    normals_ : ndarray of shape (n_points, 3), float32
        Point normals used (NaN for filtered-out points).
    curvature_ : ndarray of shape (n_points,), float32
        Point curvature (NaN for filtered-out points).

    Examples
    --------
    >>> import numpy as np
    >>> g = np.stack(np.meshgrid(np.arange(20.0), np.arange(20.0)), -1).reshape(-1, 2)
    >>> floor = np.c_[g, np.zeros(400)]
    >>> wall = np.c_[g[:, 0], np.zeros(400), g[:, 1] + 1]
    >>> seg = RegionGrowing(use_color=False).segment(np.r_[floor, wall] * 0.05)
    >>> seg.n_segments, seg.sizes.tolist(), seg.edges.tolist()
    (2, [400, 400], [[0, 1]])
    """

    def __init__(self, *, k: int | None = None, theta_deg: float | None = None,
                 color_threshold: float | None = None,
                 curvature_threshold: float | None = None, min_size: int | None = None,
                 merge_color_threshold: float | None = None,
                 merge_theta_deg: float | None = None, sparse_k: int | None = None,
                 sparse_radius: float | None = None, voxel_size: float | None = None,
                 preset: str = "auto",
                 use_color: bool = True) -> None:
        self.k = k
        self.theta_deg = theta_deg
        self.color_threshold = color_threshold
        self.curvature_threshold = curvature_threshold
        self.min_size = min_size
        self.merge_color_threshold = merge_color_threshold
        self.merge_theta_deg = merge_theta_deg
        self.sparse_k = sparse_k
        self.sparse_radius = sparse_radius
        self.voxel_size = voxel_size
        self.preset = preset
        self.use_color = use_color

    def _validate_params(self) -> dict[str, Any]:
        """The parameters with the preset's values filled in, checked.

        Returns
        -------
        dict
            Every name of :data:`segmentation.presets.PARAMETERS`; ``sparse_radius``
            and ``voxel_size`` may be None (derived from the cloud in :meth:`fit`).

        Raises
        ------
        ValueError
            An unknown preset, or a value out of range.
        TypeError
            A value of the wrong type.
        """
        if self.preset not in PRESETS:
            raise ValueError(
                f"unknown preset {self.preset!r}; choose one of {', '.join(map(repr, PRESETS))}"
            )
        if not isinstance(self.use_color, bool | np.bool_):
            raise TypeError(f"use_color must be True or False, got {self.use_color!r}")
        p = {name: PRESETS[self.preset][name] if getattr(self, name) is None
             else getattr(self, name) for name in PARAMETERS}
        for name, (kind, low, high) in _RANGES.items():
            if p[name] is not None:  # None: off (merge_theta_deg) or derived from the cloud
                p[name] = check_param(p[name], name, kind, min_val=low, max_val=high)
        return p

    def fit(self, xyz: np.ndarray, rgb: np.ndarray | None = None,
            normals: np.ndarray | None = None) -> RegionGrowing:
        """Oversegment a cloud.

        Parameters
        ----------
        xyz : ndarray of shape (n_points, 3)
            Coordinates, metres (finite).
        rgb : ndarray of shape (n_points, 3), optional
            Colours 0-255; required when ``use_color=True``.
        normals : ndarray of shape (n_points, 3), optional
            Point normals to use instead of estimated ones (curvature is still
            computed from the neighbourhood covariance).

        Returns
        -------
        self

        Raises
        ------
        ValueError
            Bad arrays or parameters, ``rgb`` missing with ``use_color=True``, or fewer
            points (left by the sparse filter) than ``k``.
        """
        points = check_points(xyz)
        n = len(points)
        params = self._validate_params()
        if self.use_color and rgb is None:
            raise ValueError(
                "rgb is None but use_color=True; pass colours (0-255) or "
                "RegionGrowing(use_color=False) to grow on normals only"
            )
        colors = None if rgb is None else check_colors(rgb, n)
        given_normals = None if normals is None else check_normals(normals, n)
        clock = _Stopwatch()

        # very large clouds: segment one representative per grid cell (segmentation.thinning)
        cell_of_point, cells, cell_colors, cell_normals = _thinned(points, colors,
                                                                   given_normals, params)
        clock.lap("thinning", f"{n} points -> {len(cells)} cells of "
                  f"{params['voxel_size']:g} m" if cell_of_point is not None else "off")
        regions = self._grow_regions(cells, cell_colors, cell_normals, params, clock)
        if cell_of_point is not None:
            regions = regions.spread(cell_of_point)
        self.normals_, self.curvature_ = regions.normals, regions.curvature
        self.segmentation_ = _segmentation(regions, points, colors)
        clock.lap("graph", f"{self.segmentation_.n_segments} segments, "
                  f"{len(self.segmentation_.edges)} edges")
        self.timings_ = {**clock.timings, "total": sum(clock.timings.values())}
        self.params_ = params
        return self

    def _grow_regions(self, points: np.ndarray, colors: np.ndarray | None,
                      given_normals: np.ndarray | None, params: dict[str, Any],
                      clock: _Stopwatch) -> _Regions:
        """Neighbourhoods, sparse filter, normals, growing and merging of one cloud (the
        representatives when thinned); validated arrays."""
        # Morton order and float32 coordinates from here on
        order = _morton_order(points)
        pts = points[order].astype(np.float32)
        neighbors, keep = self._neighborhoods(pts, params, clock)
        kept = order[keep]
        pts = pts[keep]

        point_normals, curvature = _normals(pts, neighbors)
        if given_normals is not None:
            point_normals = given_normals[kept]
        clock.lap("normals", "covariance normals and curvature")

        grown_colors = colors[kept] if self.use_color else None
        by_curvature = np.argsort(curvature, kind="stable")
        labels, n_regions = _grow(neighbors, point_normals, grown_colors, curvature,
                                  params["theta_deg"], params["color_threshold"],
                                  params["curvature_threshold"], by_curvature)
        clock.lap("growing", f"{n_regions} regions")

        mapping, edges, contact = _merge_regions(labels, n_regions, neighbors, pts,
                                                 point_normals, grown_colors, by_curvature,
                                                 params, clock)
        segment = np.full(len(points), -1, np.int64)
        segment[kept] = mapping[labels]
        all_normals = np.full((len(points), 3), np.nan, np.float32)
        all_normals[kept] = point_normals
        all_curvature = np.full(len(points), np.nan, np.float32)
        all_curvature[kept] = curvature
        return _Regions(segment, all_normals, all_curvature, kept, by_curvature,
                        int(mapping.max()) + 1, edges, contact)

    def _neighborhoods(self, pts: np.ndarray, params: dict[str, Any],
                       clock: _Stopwatch) -> tuple[np.ndarray, np.ndarray]:
        """k-NN table of the points the sparse filter keeps, and the keep mask.

        One KD-tree and one k-NN query of all points, wide enough for the filter's
        count; ``params["sparse_radius"]`` is filled in when derived.
        """
        n, k, sparse_k = len(pts), params["k"], params["sparse_k"]
        width = max(k, sparse_k + 1) if sparse_k else k
        if width > n:
            raise ValueError(self._too_few_message(n, 0 if sparse_k >= n else n, params))
        tree = _build_tree(pts)
        # column sparse_k of the distances is the filter's; 0 (self, unused) without filter
        kth, table = _knn_table(pts, width, tree, dist_column=sparse_k)
        clock.lap("neighbors", f"{width}-NN of {n} points")
        if sparse_k and params["sparse_radius"] is None:
            params["sparse_radius"] = _auto_radius(kth, AUTO_RADIUS_FACTOR)
        keep = _within(kth, params["sparse_radius"]) if sparse_k else np.ones(n, bool)
        if keep.sum() < k:
            raise ValueError(self._too_few_message(n, int(keep.sum()), params))
        neighbors = _kept_neighbors(table, keep, k, tree, pts)
        clock.lap("filter", f"kept {int(keep.sum())} of {n} points")
        return neighbors, keep

    def segment(self, xyz: np.ndarray, rgb: np.ndarray | None = None,
                normals: np.ndarray | None = None) -> Segmentation:
        """``fit(xyz, rgb, normals).segmentation_``."""
        return self.fit(xyz, rgb, normals).segmentation_

    @staticmethod
    def _too_few_message(n: int, n_kept: int, params: Mapping[str, Any]) -> str:
        if n_kept == n:
            return (f"k={params['k']} neighbours requested but the cloud has only {n} points; "
                    "lower k")
        radius = params["sparse_radius"]
        within = "the auto radius" if radius is None else f"{radius:g}"
        return (f"only {n_kept} of {n} points survive the sparse filter (points with fewer "
                f"than sparse_k={params['sparse_k']} neighbours within {within} are "
                f"removed), fewer than k={params['k']}; use preset='auto', lower sparse_k "
                "or raise sparse_radius")


class _Stopwatch:
    """Seconds per stage, logged as each stage ends."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, stage: str, detail: str) -> None:
        now = time.perf_counter()
        self.timings[stage] = now - self._last
        self._last = now
        logger.info("%s: %s (%.2f s)", stage, detail, self.timings[stage])


class _Regions(NamedTuple):
    """Merged regions of a cloud, per point (-1 / NaN for points the filter removed)."""

    segment: np.ndarray  # (n,) int64, merged region id (not yet canonical)
    normals: np.ndarray  # (n, 3) float32
    curvature: np.ndarray  # (n,) float32
    kept: np.ndarray  # indices of the points in a region, in the order of by_curvature's ranks
    by_curvature: np.ndarray  # order of the kept points by curvature (ties: kept order)
    n_segments: int
    edges: np.ndarray  # (n_edges, 2) region adjacency
    contact: np.ndarray  # (n_edges,) k-NN contact counts

    def spread(self, cell_of_point: np.ndarray) -> _Regions:
        """Every point takes the values of its grid cell (undoes the thinning)."""
        segment, normals, curvature = (values[cell_of_point] for values in
                                       (self.segment, self.normals, self.curvature))
        kept = np.flatnonzero(segment >= 0)
        return _Regions(segment, normals, curvature, kept,
                        np.argsort(curvature[kept], kind="stable"), self.n_segments,
                        self.edges, self.contact)


def _segmentation(regions: _Regions, points: np.ndarray,
                  colors: np.ndarray | None) -> Segmentation:
    """Canonical ids (in order of first point), the contracted graph and per-segment
    statistics, which count points (not cells) and use every colour."""
    kept = regions.kept
    canonical = _first_seen_ids(regions.segment, regions.n_segments)
    renumber = np.empty(regions.n_segments, np.int64)
    renumber[regions.segment[kept]] = canonical[kept]
    edges, contact = _contract(regions.edges, regions.contact, renumber)
    sizes, centroids, seg_normals, seg_colors = _segment_statistics(
        canonical[kept], regions.n_segments, points[kept], regions.normals[kept],
        None if colors is None else colors[kept], regions.by_curvature)
    return Segmentation(point_segment=canonical, sizes=sizes, centroids=centroids,
                        normals=seg_normals, colors=seg_colors, edges=edges, contact=contact)


def _thinned(points: np.ndarray, colors: np.ndarray | None, normals: np.ndarray | None,
             params: dict[str, Any]) -> tuple[np.ndarray | None, np.ndarray,
                                              np.ndarray | None, np.ndarray | None]:
    """``(cell_of_point, cell points, cell colours, cell normals)`` under ``voxel_size``, or
    ``(None, points, colors, normals)`` unthinned; fills in a derived ``voxel_size``."""
    if params["voxel_size"] is None:
        params["voxel_size"], thinned = thin_to(points, rgb=colors)
    elif params["voxel_size"] > 0:
        thinned = voxel_thin(points, params["voxel_size"], colors)
    else:
        thinned = None
    if thinned is None:
        return None, points, colors, normals
    cell_of_point, cell_points, cell_colors, _ = thinned
    if normals is not None:  # a cell keeps the normal of its first point
        first = np.full(len(cell_points), len(points), np.int64)
        np.minimum.at(first, cell_of_point, np.arange(len(points)))
        normals = normals[first]
    return cell_of_point, cell_points, cell_colors, normals


def _kept_neighbors(table: np.ndarray, keep: np.ndarray, k: int, tree: KDTree,
                    pts: np.ndarray) -> np.ndarray:
    """k-NN among the kept points, renumbered to them, from the table of all points.

    Rows whose first k neighbours were all kept are already right; the others are
    asked again of the KD-tree with the removed points masked out.
    """
    if keep.all():
        return np.ascontiguousarray(table[:, :k])
    removed = ~keep
    renumber = (np.cumsum(keep) - 1).astype(np.int32)
    rows = np.flatnonzero(keep & removed[table[:, :k]].any(axis=1))
    neighbors = table[keep, :k]
    if len(rows):
        dist, fixed = _query(tree, pts[rows], k, mask=removed)
        _self_first(fixed, dist, rows)
        neighbors[renumber[rows]] = fixed
    return renumber[neighbors]


def _merge_regions(labels: np.ndarray, n_regions: int, neighbors: np.ndarray, pts: np.ndarray,
                   point_normals: np.ndarray, colors: np.ndarray | None,
                   by_curvature: np.ndarray, params: Mapping[str, Any],
                   clock: _Stopwatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Region adjacency, colour merging, small-region merging ([DetSMRF], step 4).

    Returns the mapping grown region -> merged region and the merged graph (edges,
    contact). ``colors`` is None when the colour test is off; then small regions pick
    their neighbour by orientation.
    """
    edges, contact = _adjacency(labels, neighbors)
    sizes, _, region_normals, region_colors = _segment_statistics(
        labels, n_regions, pts, point_normals, colors, by_curvature)
    mapping = np.arange(n_regions, dtype=np.int64)
    if colors is not None and params["merge_color_threshold"] > 0:
        gate = params["merge_theta_deg"]
        mapping = _merge_by_color(edges, region_colors, params["merge_color_threshold"],
                                  region_normals,
                                  None if gate is None else float(np.cos(np.deg2rad(gate))))
        edges, contact = _contract(edges, contact, mapping)
    n_colour = int(mapping.max()) + 1
    if params["min_size"] > 1:
        point_features = colors if colors is not None else _orientation_features(point_normals)
        feature_sums = np.stack([np.bincount(mapping[labels], weights=f, minlength=n_colour)
                                 for f in point_features.T], axis=1)
        step, edges, contact = _merge_small(
            edges, contact, np.bincount(mapping, weights=sizes).astype(np.int64),
            params["min_size"], feature_sums, euclidean=colors is not None)
        mapping = step[mapping]
    clock.lap("merging", f"{n_regions} -> {n_colour} (colour) -> {int(mapping.max()) + 1} regions")
    return mapping, edges, contact


def region_growing(xyz: np.ndarray, rgb: np.ndarray | None = None,
                   normals: np.ndarray | None = None, *, preset: str = "auto",
                   use_color: bool | None = None, **params: Any) -> Segmentation:
    """Oversegment a cloud in one call: ``RegionGrowing(**params).segment(xyz, rgb, normals)``.

    Parameters
    ----------
    xyz, rgb, normals
        As in :meth:`RegionGrowing.fit`.
    preset : {"auto", "paper"}, default="auto"
        Source of unset parameters.
    use_color : bool, optional
        Default: use colours when ``rgb`` is given.
    **params
        Any :class:`RegionGrowing` parameter (``k``, ``theta_deg``, ...).

    Returns
    -------
    Segmentation
    """
    unknown = set(params) - set(PARAMETERS)
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {', '.join(sorted(unknown))}; valid: {', '.join(PARAMETERS)}"
        )
    use = rgb is not None if use_color is None else use_color
    return RegionGrowing(preset=preset, use_color=use, **params).segment(xyz, rgb, normals)

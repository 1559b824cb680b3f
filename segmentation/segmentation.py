"""`Segmentation`: the result of an oversegmentation, the input of the segment MRF."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Segmentation"]


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Per-point segment ids, per-segment statistics and the segment adjacency graph.

    Segment ids are canonical: ``0 .. n_segments - 1`` in order of each segment's first
    point, so equal partitions give equal arrays.

    Parameters
    ----------
    point_segment : ndarray of shape (n_points,), int64
        Segment of every point. Every kept point is in exactly one segment; points
        removed by the sparse-point filter get -1 (label them afterwards, e.g. from
        their nearest kept point).
    sizes : ndarray of shape (n_segments,), int64
        Points per segment.
    centroids : ndarray of shape (n_segments, 3), float64
        Mean coordinates, in the units of the input.
    normals : ndarray of shape (n_segments, 3), float64
        Unit mean normal: point normals are flipped to agree with the normal of the
        segment's minimum-curvature point (its seed) and then averaged.
    colors : ndarray of shape (n_segments, 3), float64, or None
        Mean RGB (0-255); None when no colours were given.
    edges : ndarray of shape (n_edges, 2), int64
        Adjacent segment pairs ``i < j``, unique, sorted lexicographically.
    contact : ndarray of shape (n_edges,), int64
        Number of k-NN links ``p -> q`` (``q`` among the k nearest of ``p``) between the
        two segments, in either direction (a mutual pair counts twice).
    """

    point_segment: np.ndarray
    sizes: np.ndarray
    centroids: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None
    edges: np.ndarray
    contact: np.ndarray

    @property
    def n_segments(self) -> int:
        """Number of segments V."""
        return len(self.sizes)

    @property
    def n_points(self) -> int:
        """Number of points N, removed ones included."""
        return len(self.point_segment)

    @property
    def assigned(self) -> np.ndarray:
        """ndarray of shape (n_points,), bool: points in a segment (not filtered out)."""
        return self.point_segment >= 0

    def to_points(self, values: np.ndarray, fill: object = -1) -> np.ndarray:
        """Spread per-segment values to the points.

        Parameters
        ----------
        values : ndarray of shape (n_segments, ...)
            One value (or row) per segment, e.g. segment labels from the MRF.
        fill : scalar, default=-1
            Value for points outside every segment.

        Returns
        -------
        ndarray of shape (n_points, ...)

        Raises
        ------
        ValueError
            When ``values`` does not have one entry per segment.

        Examples
        --------
        >>> import numpy as np
        >>> seg = Segmentation(np.array([1, 0, -1]), np.array([1, 1]), np.zeros((2, 3)),
        ...                    np.zeros((2, 3)), None, np.array([[0, 1]]), np.array([1]))
        >>> seg.to_points(np.array([7, 9])).tolist()
        [9, 7, -1]
        """
        values = np.asarray(values)
        if values.ndim == 0 or len(values) != self.n_segments:
            raise ValueError(
                f"values must have one entry per segment ({self.n_segments}), "
                f"got shape {values.shape}"
            )
        out = np.full((self.n_points, *values.shape[1:]), fill, dtype=values.dtype)
        out[self.assigned] = values[self.point_segment[self.assigned]]
        return out

    def __repr__(self) -> str:
        return (f"Segmentation({self.n_segments} segments over {self.n_points} points, "
                f"{int((~self.assigned).sum())} unassigned, {len(self.edges)} edges)")

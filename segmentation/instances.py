"""Objects of a labeled segmentation: the connected groups of adjacent segments that
share a class.

A chair's seat, back and legs grow into several segments, adjacent in the segment
graph and given one class by the labeling; two chairs a few centimetres apart share no
k-NN link and stay apart. So the connected components of the graph restricted to edges
whose two ends carry the same class estimate the objects of each class: the fourteen
chairs of a conference room against the four of an office, the one meeting table
against a restaurant's five.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["count_instances"]


def count_instances(segment_labels: np.ndarray, edges: np.ndarray, sizes: np.ndarray,
                    n_classes: int, min_points: int = 1) -> np.ndarray:
    """Objects per class: connected components of same-class adjacent segments holding at
    least ``min_points`` points.

    Parameters
    ----------
    segment_labels : ndarray of shape (n_segments,), integer
        Class of each segment, in [0, n_classes).
    edges : ndarray of shape (n_edges, 2), integer
        Segment adjacency (:attr:`Segmentation.edges`).
    sizes : ndarray of shape (n_segments,), integer
        Points per segment.
    n_classes : int >= 1
    min_points : int >= 1, default=1
        Smaller groups (stray fragments of a class) are not counted.

    Returns
    -------
    ndarray of shape (n_classes,), int64

    Examples
    --------
    >>> # segments 0-1 (chair) touch, 2 (chair) stands apart, 3 (table) touches 2
    >>> count_instances(np.array([0, 0, 0, 1]), np.array([[0, 1], [2, 3]]),
    ...                 np.array([5, 5, 8, 20]), 2).tolist()
    [2, 1]
    >>> count_instances(np.array([0, 0, 0, 1]), np.array([[0, 1], [2, 3]]),
    ...                 np.array([5, 5, 8, 20]), 2, min_points=9).tolist()
    [1, 1]
    """
    labels = np.asarray(segment_labels)
    edges = np.asarray(edges).reshape(-1, 2)
    sizes = np.asarray(sizes)
    if labels.ndim != 1 or sizes.shape != labels.shape:
        raise ValueError(f"segment_labels and sizes must be (n_segments,) arrays of one length, "
                         f"got shapes {labels.shape} and {sizes.shape}")
    if len(labels) and (labels.min() < 0 or labels.max() >= n_classes):
        raise ValueError(f"segment_labels must lie in [0, {n_classes}), got "
                         f"[{labels.min()}, {labels.max()}]")
    if len(edges) and (edges.min() < 0 or edges.max() >= len(labels)):
        raise ValueError(f"edges must index the {len(labels)} segments")
    if min_points < 1:
        raise ValueError(f"min_points must be >= 1, got {min_points}")
    if not len(labels):
        return np.zeros(n_classes, np.int64)
    same = edges[labels[edges[:, 0]] == labels[edges[:, 1]]]
    graph = coo_matrix((np.ones(len(same), np.int8), (same[:, 0], same[:, 1])),
                       shape=(len(labels), len(labels)))
    n_groups, group = connected_components(graph, directed=False)
    group_points = np.bincount(group, weights=sizes, minlength=n_groups)
    group_label = np.empty(n_groups, np.int64)
    group_label[group] = labels  # one class per group, by construction
    return np.bincount(group_label[group_points >= min_points],
                       minlength=n_classes).astype(np.int64)

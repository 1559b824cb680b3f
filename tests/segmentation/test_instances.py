"""Objects per class of a labeled segment graph, against a union-find by hand."""

from __future__ import annotations

import numpy as np
import pytest

from segmentation import count_instances


def union_find_counts(labels, edges, sizes, n_classes, min_points):
    parent = list(range(len(labels)))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for a, b in edges:
        if labels[a] == labels[b]:
            parent[root(a)] = root(b)
    points: dict[int, int] = {}
    for i in range(len(labels)):
        points[root(i)] = points.get(root(i), 0) + sizes[i]
    counts = [0] * n_classes
    for r, total in points.items():
        if total >= min_points:
            counts[labels[r]] += 1
    return counts


@pytest.mark.parametrize("seed", range(20))
def test_matches_union_find(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    labels = rng.integers(0, 4, n)
    edges = rng.integers(0, n, (int(rng.integers(0, 3 * n)), 2))
    sizes = rng.integers(1, 50, n)
    min_points = int(rng.integers(1, 60))
    assert count_instances(labels, edges, sizes, 4, min_points).tolist() == \
        union_find_counts(labels, edges, sizes, 4, min_points)


def test_edge_cases_and_refusals():
    assert count_instances(np.zeros(0, int), np.zeros((0, 2), int), np.zeros(0, int), 3).tolist() \
        == [0, 0, 0]
    # no edges: every segment is an object of its own
    assert count_instances(np.array([2, 2, 0]), np.zeros((0, 2), int), np.array([1, 1, 1]),
                           3).tolist() == [1, 0, 2]
    with pytest.raises(ValueError, match="segment_labels must lie in"):
        count_instances(np.array([0, 3]), np.zeros((0, 2), int), np.array([1, 1]), 3)
    with pytest.raises(ValueError, match="edges must index"):
        count_instances(np.array([0, 1]), np.array([[0, 2]]), np.array([1, 1]), 3)
    with pytest.raises(ValueError, match="one length"):
        count_instances(np.array([0, 1]), np.zeros((0, 2), int), np.array([1]), 3)
    with pytest.raises(ValueError, match="min_points"):
        count_instances(np.array([0, 1]), np.zeros((0, 2), int), np.array([1, 1]), 3, 0)

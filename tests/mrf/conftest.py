"""Shared helpers of the mrf tests: random graphs small enough for brute force."""

from __future__ import annotations

import numpy as np
import pytest


def random_graph(rng: np.random.Generator, n_nodes: int, n_labels: int, density: float = 0.5,
                 weight_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(unary, edges, weights)`` with uniform unaries in [0, 2) and weights in [0, scale)."""
    unary = 2.0 * rng.random((n_nodes, n_labels))
    i, j = np.triu_indices(n_nodes, k=1)
    keep = rng.random(i.size) < density
    edges = np.stack([i[keep], j[keep]], axis=1).astype(np.int64)
    weights = weight_scale * rng.random(edges.shape[0])
    return unary, edges, weights


@pytest.fixture(scope="session")
def make_graph():
    """The :func:`random_graph` factory."""
    return random_graph


@pytest.fixture
def path_graph():
    """A 5-node path with unaries that disagree with their neighbours."""
    unary = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0, 0.0],
                      [0.0, 0.8, 1.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    return unary, edges, np.full(4, 0.7)

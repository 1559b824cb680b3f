"""Region growing against a plain-Python transcription of Algorithm 1 ([DetSMRF])."""

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segmentation import knn
from segmentation.seed_growth import _grow


def reference_grow(nbr, normals, colors, curvature, theta_deg, d_th, c_th):
    n = len(curvature)
    labels = [-1] * n
    region = 0
    for start in sorted(range(n), key=lambda i: (curvature[i], i)):
        if labels[start] >= 0:
            continue
        labels[start] = region
        seeds = deque([start])
        while seeds:
            s = seeds.popleft()
            for q in nbr[s]:
                if q < 0 or labels[q] >= 0:
                    continue
                cos = min(1.0, abs(float(np.dot(normals[s].astype(float), normals[q]))))
                if np.degrees(np.arccos(cos)) >= theta_deg:
                    continue
                if colors is not None and np.linalg.norm(
                        colors[s].astype(float) - colors[q]) >= d_th:
                    continue
                labels[q] = region
                if float(curvature[q]) < c_th:
                    seeds.append(q)
        region += 1
    return np.array(labels), region


@settings(max_examples=25, deadline=None)
@given(n=st.integers(5, 60), k=st.integers(2, 6), seed=st.integers(0, 2**16),
       theta=st.floats(5, 80), use_color=st.booleans(), c_th=st.floats(0.0, 0.4))
def test_grow_matches_reference(n, k, seed, theta, use_color, c_th):
    rng = np.random.default_rng(seed)
    xyz = rng.random((n, 3))
    _, nbr = knn(xyz, min(k, n))
    normals = rng.normal(size=(n, 3))
    normals = (normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32)
    # few distinct curvature values: exercises the tie order
    curvature = (rng.integers(0, 4, n) / 10).astype(np.float32)
    colors = rng.integers(0, 80, (n, 3)).astype(np.float32) if use_color else None
    labels, count = _grow(nbr, normals, colors, curvature, theta, 40.0, c_th)
    ref, ref_count = reference_grow(nbr, normals, colors, curvature, theta, 40.0, c_th)
    assert count == ref_count
    np.testing.assert_array_equal(labels, ref)


def _perpendicular_planes():
    g = np.stack(np.meshgrid(np.arange(15.0), np.arange(15.0)), -1).reshape(-1, 2) * 0.02
    floor = np.c_[g, np.zeros(len(g))]
    wall = np.c_[g[:, 0], np.zeros(len(g)), g[:, 1] + 0.02]
    return np.r_[floor, wall]


def test_seed_and_curvature_rules_on_a_chain():
    # a path 0-1-2-3 with identical normals; point 2 is not a seed (high curvature),
    # so growth from 0 reaches 1 and 2 but never 3
    nbr = np.array([[1, -1], [0, 2], [1, 3], [2, -1]], np.int32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    curvature = np.array([0.0, 0.01, 0.2, 0.3], np.float32)
    labels, count = _grow(nbr, normals, None, curvature, 7.0, 30.0, 0.05)
    assert labels.tolist() == [0, 0, 0, 1] and count == 2
    labels, _ = _grow(nbr, normals, None, curvature, 7.0, 30.0, 1.0)  # all seeds
    assert labels.tolist() == [0, 0, 0, 0]


def test_colour_is_compared_with_the_current_seed():
    # colours drift by 20 per step: each step passes d=30 against its seed, even
    # though the ends differ by 60
    nbr = np.array([[1, -1], [0, 2], [1, 3], [2, -1]], np.int32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    colors = np.array([[0, 0, 0], [20, 0, 0], [40, 0, 0], [60, 0, 0]], np.float32)
    labels, _ = _grow(nbr, normals, colors, np.zeros(4, np.float32), 7.0, 30.0, 0.05)
    assert labels.tolist() == [0, 0, 0, 0]
    labels, _ = _grow(nbr, normals, colors, np.zeros(4, np.float32), 7.0, 20.0, 0.05)
    assert labels.tolist() == [0, 1, 2, 3]  # strict "< d"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_normal_sign_is_ignored(sign):
    nbr = np.array([[1], [0]], np.int32)
    normals = np.array([[0, 0, 1], [0, 0, sign]], np.float32)
    labels, _ = _grow(nbr, normals, None, np.zeros(2, np.float32), 7.0, 30.0, 0.05)
    assert labels.tolist() == [0, 0]

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segmentation import knn, segment_adjacency
from segmentation.graph import _contract


def brute_force_adjacency(seg, nbr):
    pairs = {}
    for i, row in enumerate(nbr):
        for q in row:
            if q >= 0 and seg[i] >= 0 and seg[q] >= 0 and seg[i] != seg[q]:
                key = (min(seg[i], seg[q]), max(seg[i], seg[q]))
                pairs[key] = pairs.get(key, 0) + 1
    keys = sorted(pairs)
    return np.array(keys, dtype=np.int64).reshape(-1, 2), np.array([pairs[k] for k in keys])


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 50), n_seg=st.integers(1, 6), k=st.integers(1, 5),
       seed=st.integers(0, 2**16))
def test_adjacency_matches_brute_force(n, n_seg, k, seed):
    rng = np.random.default_rng(seed)
    xyz = rng.random((n, 3))
    seg = rng.integers(-1, n_seg, n)
    _, nbr = knn(xyz, min(k, n))
    edges, contact = segment_adjacency(seg, nbr)
    ref_edges, ref_contact = brute_force_adjacency(seg, nbr)
    np.testing.assert_array_equal(edges, ref_edges)
    np.testing.assert_array_equal(contact, ref_contact)
    assert (edges[:, 0] < edges[:, 1]).all()


def test_links_count_per_direction_and_far_segments_are_not_adjacent():
    seg = np.array([0, 1, 2])
    nbr = np.array([[1], [0], [1]])  # 0<->1 mutual (two links), 2->1
    edges, contact = segment_adjacency(seg, nbr)
    assert edges.tolist() == [[0, 1], [1, 2]] and contact.tolist() == [2, 1]
    edges, contact = segment_adjacency(np.array([0, 0, 1, 1]), np.array([[1], [0], [3], [2]]))
    assert len(edges) == 0 and len(contact) == 0


@settings(max_examples=20, deadline=None)
@given(n=st.integers(3, 40), seed=st.integers(0, 2**16))
def test_contraction_equals_rebuilding(n, seed):
    # merging segments then rebuilding == contracting the graph of the unmerged ones
    rng = np.random.default_rng(seed)
    seg = rng.integers(0, 8, n)
    mapping = rng.integers(0, 3, 8)
    _, nbr = knn(rng.random((n, 3)), 3)
    edges, contact = segment_adjacency(seg, nbr)
    merged = _contract(edges, contact, mapping)
    rebuilt = segment_adjacency(mapping[seg], nbr)
    np.testing.assert_array_equal(merged[0], rebuilt[0])
    np.testing.assert_array_equal(merged[1], rebuilt[1])


def test_adjacency_errors():
    with pytest.raises(ValueError, match=r"point_segment must be >= -1 \(-1 = none\), got"):
        segment_adjacency(np.array([0, -2]), np.array([[1], [0]]))
    with pytest.raises(ValueError, match="point_segment must hold integers"):
        segment_adjacency(np.array([0.5, 1]), np.array([[1], [0]]))
    with pytest.raises(ValueError, match=r"neighbors must have shape \(2, k\)"):
        segment_adjacency(np.array([0, 1]), np.array([1, 0]))

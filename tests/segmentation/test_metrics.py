import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics.cluster import contingency_matrix

from segmentation import (
    achievable_segmentation_accuracy,
    boundary_recall_precision,
    evaluate_segmentation,
    knn,
    segment_count,
    undersegmentation_error,
)


def test_hand_computed_values():
    seg = np.array([0, 0, 0, 0, 1, 1, 2, -1])
    lab = np.array([3, 3, 3, 4, 4, 4, 5, 3])
    # segment 0 majority 3 (3 of 4), segment 1 all 4, segment 2 all 5; point 7 ignored
    assert achievable_segmentation_accuracy(seg, lab) == pytest.approx(6 / 7)
    # UE: segment 0 meets label 3 (min(3, 1) = 1) and label 4 (min(1, 3) = 1)
    assert undersegmentation_error(seg, lab) == pytest.approx(2 / 7)
    assert segment_count(seg) == 3
    assert np.isnan(achievable_segmentation_accuracy([0, 1], [-1, -1]))  # nothing labelled
    assert np.isnan(undersegmentation_error([-1], [0]))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 200), n_seg=st.integers(1, 30), n_lab=st.integers(1, 8),
       seed=st.integers(0, 2**16))
def test_asa_and_ue_against_sklearn_contingency(n, n_seg, n_lab, seed):
    rng = np.random.default_rng(seed)
    seg = rng.integers(0, n_seg, n)
    lab = rng.integers(0, n_lab, n)
    table = contingency_matrix(lab, seg)  # rows labels, columns segments
    assert achievable_segmentation_accuracy(seg, lab) == pytest.approx(
        table.max(axis=0).sum() / n)
    sizes = table.sum(axis=0)
    expected = sum(min(table[g, s], sizes[s] - table[g, s])
                   for g in range(table.shape[0]) for s in range(table.shape[1])
                   if table[g, s] > 0) / n
    assert undersegmentation_error(seg, lab) == pytest.approx(expected)
    # one segment per label: perfect
    assert achievable_segmentation_accuracy(lab, lab) == 1.0
    assert undersegmentation_error(lab, lab) == 0.0


def brute_force_boundary(xyz, seg, lab, k):
    _, nbr = knn(xyz, k, include_self=False)
    adj = [set() for _ in range(len(xyz))]
    for i, row in enumerate(nbr):
        for q in row:
            adj[i].add(q)
            adj[q].add(i)
    true_b = [any(lab[q] != lab[i] for q in adj[i]) for i in range(len(xyz))]
    pred_b = [any(seg[q] != seg[i] for q in adj[i]) for i in range(len(xyz))]
    rec = [any(pred_b[j] for j in adj[i] | {i}) for i in range(len(xyz)) if true_b[i]]
    pre = [any(true_b[j] for j in adj[i] | {i}) for i in range(len(xyz)) if pred_b[i]]
    return np.mean(rec), np.mean(pre)


def test_boundary_recall_precision_brute_force_and_hand_case():
    rng = np.random.default_rng(1)
    xyz = rng.random((150, 3))
    lab = (xyz[:, 0] > 0.5).astype(int)
    seg = (xyz[:, 0] > 0.45).astype(int) + 2 * (xyz[:, 1] > 0.7)
    got = boundary_recall_precision(xyz, seg, lab, k=6)
    np.testing.assert_allclose(got, brute_force_boundary(xyz, seg, lab, 6))
    # a line with growing gaps (each point's nearest neighbour is the previous one):
    # graph edges 0-1, 1-2, 2-3, 3-4, 4-5; true boundary edge 2-3
    line = np.c_[[0, 1, 2.1, 3.3, 4.6, 6.0], np.zeros(6), np.zeros(6)]
    truth = [0, 0, 0, 1, 1, 1]
    # predicted edge 3-4, one hop off: points 3, 4 vs true 2, 3 -> all within a hop
    assert boundary_recall_precision(line, [0, 0, 0, 0, 1, 1], truth, k=1) == (1.0, 1.0)
    # predicted edge 0-1: true 2 sees 1 (hit), true 3 does not; pred 1 sees 2, pred 0 not
    assert boundary_recall_precision(line, [0, 1, 1, 1, 1, 1], truth, k=1) == (0.5, 0.5)
    r, p = boundary_recall_precision(line, [0] * 6, truth, k=1)
    assert r == 0.0 and np.isnan(p)


def test_evaluate_segmentation_summary():
    xyz = np.c_[np.arange(8.0), np.zeros(8), np.zeros(8)]
    seg = np.array([0, 0, 0, 0, 1, 1, -1, -1])
    lab = np.array([0, 0, 0, 1, 1, 1, 1, 1])
    out = evaluate_segmentation(seg, lab, xyz, k=1)
    assert out["asa"] == pytest.approx(5 / 6)
    assert out["segments"] == 2 and out["assigned_fraction"] == 0.75
    assert out["segments_per_point"] == 0.25
    assert set(out) >= {"boundary_recall", "boundary_precision", "undersegmentation_error"}
    assert "boundary_recall" not in evaluate_segmentation(seg, lab)


def test_metric_errors():
    with pytest.raises(ValueError, match=r"labels must have shape \(3,\), one id per point"):
        achievable_segmentation_accuracy([0, 1, 2], [0, 1])
    with pytest.raises(ValueError, match=r"point_segment must have shape \(n_points,\), one id"):
        segment_count(np.zeros((2, 2), int))
    with pytest.raises(ValueError, match="xyz has 2 rows but point_segment has 3"):
        boundary_recall_precision(np.zeros((2, 3)), [0, 1, 2], [0, 1, 2])
    with pytest.raises(ValueError, match="only 3 points are labelled and assigned, need more"):
        boundary_recall_precision(np.zeros((3, 3)), [0, 1, 2], [0, 1, 2], k=5)

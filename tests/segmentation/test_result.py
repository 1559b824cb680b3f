import numpy as np
import pytest

from segmentation import Segmentation


def _small():
    return Segmentation(point_segment=np.array([0, 1, 1, -1]), sizes=np.array([1, 2]),
                        centroids=np.zeros((2, 3)), normals=np.tile([0.0, 0, 1], (2, 1)),
                        colors=None, edges=np.array([[0, 1]]), contact=np.array([2]))


def test_to_points_spreads_rows_and_fills_unassigned():
    seg = _small()
    assert seg.to_points(np.array([5, 6])).tolist() == [5, 6, 6, -1]
    rows = seg.to_points(np.array([[1.0, 2.0], [3.0, 4.0]]), fill=np.nan)
    np.testing.assert_array_equal(rows[:3], [[1, 2], [3, 4], [3, 4]])
    assert np.isnan(rows[3]).all()
    assert (seg.n_segments, seg.n_points, seg.assigned.tolist()) == (2, 4, [True] * 3 + [False])
    assert repr(seg) == "Segmentation(2 segments over 4 points, 1 unassigned, 1 edges)"


def test_to_points_needs_one_value_per_segment():
    with pytest.raises(ValueError, match=r"one entry per segment \(2\), got shape \(3,\)"):
        _small().to_points(np.arange(3))
    with pytest.raises(ValueError, match=r"one entry per segment \(2\), got shape \(\)"):
        _small().to_points(np.int64(1))

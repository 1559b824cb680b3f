import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid.data.cloud import LabeledCloud
from hybrid.engine.columns import (
    center_weights,
    column_chunks,
    column_indices,
    grid_centers,
    in_column,
    partition,
)
from hybrid.engine.dataset import InputSpec, RoomSamples, room_features
from hybrid.errors import InputError


def _room(n=6000, seed=0, rare=60):
    """An 8 x 5 m room 3 m high: walls/floor/ceiling (classes 0-2) and ``rare`` points of
    class 11 (pillow) on a bed-high blob in one corner."""
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([0, 0, 0], [8, 5, 3], (n, 3))
    labels = rng.integers(0, 3, n)
    xyz[labels == 2, 2] = 0.0
    xyz[labels == 1, 2] = 3.0
    labels[:rare] = 11
    xyz[:rare] = rng.uniform([7.0, 4.0, 0.5], [7.6, 4.6, 0.7], (rare, 3))
    return LabeledCloud(xyz=xyz, rgb=rng.integers(0, 256, (n, 3)), labels=labels, scene=0)


def test_in_column_boundary():
    uv = np.array([[0.0, 0.0], [1.0, 1.0], [1.0001, 0.0], [-1.0, 0.5], [0.0, -1.2]])
    assert in_column(uv, np.array([0.0, 0.0]), 2.0).tolist() == [True, True, False, True,
                                                                 False]


@pytest.mark.parametrize("n_points", [1, 64, 5000])
def test_column_samples_stay_in_the_square_at_every_height(n_points):
    room = _room()
    spec = InputSpec(scale="none", sampling="two_scale", column_size=2.0)
    ds = RoomSamples([room], spec=spec, n_points=n_points, kind="column", samples_per_room=20)
    feats = ds.features[0]
    heights = []
    for i in range(len(ds)):
        item = ds[i]
        pts = item["points"]
        assert pts.shape == (n_points, 9) and item["seg"].shape == (n_points,)
        # x, y centred on the column (scale none: metres): inside the 2 m square
        assert np.abs(pts[:, :2]).max() <= 1.0 + 1e-5
        # the rows are the room's points (labels and room_xyz match the cache)
        rows = np.flatnonzero(np.isin(feats.inputs[:, 3:6], pts[:, 3:6]).all(axis=1))
        assert len(rows) > 0
        heights.append((pts[:, 2].min(), pts[:, 2].max()))
    if n_points == 5000:  # every height: floor and ceiling in every column
        lo, hi = np.array(heights).T
        assert lo.max() < 0.01 and hi.min() > 2.99


def test_column_indices_all_points_of_a_small_column():
    uv = np.array([[0.0, 0.0], [0.5, 0.5], [3.0, 3.0], [0.9, -0.9]])
    idx = column_indices(uv, np.array([0.0, 0.0]), 2.0, 7, np.random.default_rng(0))
    assert len(idx) == 7 and set(idx.tolist()) == {0, 1, 3}
    empty = column_indices(uv, np.array([2.6, 2.6]), 0.2, 3, np.random.default_rng(0))
    assert empty.tolist() == [2, 2, 2]  # nearest point when the square holds none


def test_center_weights_by_hand():
    labels = np.array([0, 0, 0, 1, -1])
    counts = np.array([30, 10, 0])
    # balanced: total / (2 present * count) = 40 / 60, 40 / 20; unlabelled: 0
    p = center_weights(labels, counts, "balanced")
    w = np.array([40 / 60] * 3 + [2.0, 0.0])
    np.testing.assert_allclose(p, w / w.sum())
    assert center_weights(labels, counts, "none") is None
    assert center_weights(np.array([-1, -1]), counts, "balanced") is None


def test_balanced_centres_draw_rare_classes_more_often():
    room = _room()
    spec = InputSpec(scale="none", sampling="two_scale", column_size=1.0)

    def pillow_share(balance):
        ds = RoomSamples([room], spec=spec, n_points=256, kind="column", samples_per_room=200,
                         center_balance=balance, seed=3)
        seg = np.concatenate([ds[i]["seg"] for i in range(len(ds))])
        return (seg == 11).mean()

    uniform, balanced = pillow_share("none"), pillow_share("balanced")
    # the pillow holds 1 % of the points: uniform centres land on it 1 % of the time;
    # balanced weights (25 vs 0.75) centre a quarter of the columns on it, whose points
    # are then about 60 / (60 + 150) pillow: 0.25 * 0.29 = 0.07
    assert 0.005 < uniform < 0.02
    assert 0.05 < balanced < 0.1


def test_column_kind_errors():
    room = _room(n=100)
    with pytest.raises(InputError, match="kind must be one of room, column, got 'block'"):
        RoomSamples([room], kind="block")
    with pytest.raises(InputError, match="center_balance must be one of none, balanced, "
                                         "balanced_cbrt, got 'rare'"):
        RoomSamples([room], kind="column", center_balance="rare")
    feats = [room_features(room, InputSpec())]
    with pytest.raises(InputError, match="1 precomputed features for 2 rooms"):
        RoomSamples([room, room], features=feats)


def test_grid_centers_by_hand():
    # 5 m with 2 m columns at stride 1: centres at 1, 2, 3, 4 (ends 1 m inside)
    got = grid_centers(np.array([0.0, 0.0]), np.array([5.0, 1.5]), 2.0, 1.0)
    np.testing.assert_allclose(got, [[1, 0.75], [2, 0.75], [3, 0.75], [4, 0.75]])
    # 4.5 m: (4.5 - 2) / 1 -> 3 strides, 4 centres, centred: 0.75 .. 3.75
    got = grid_centers(np.array([0.0, 0.0]), np.array([4.5, 1.0]), 2.0, 1.0)
    np.testing.assert_allclose(got[:, 0], [0.75, 1.75, 2.75, 3.75])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.3, 3.0), st.floats(0.2, 1.0))
def test_grid_covers_every_point(seed, size, overlap):
    rng = np.random.default_rng(seed)
    uv = rng.uniform([-4, -1], [3, 6], (500, 2))
    lo, hi = uv.min(0), uv.max(0)
    stride = size * overlap
    centers = grid_centers(lo, hi, size, stride)
    covered = np.zeros(len(uv), bool)
    for c in centers:
        covered |= in_column(uv, c, size)
    assert covered.all()


def test_column_chunks_cover_every_point_every_vote():
    rng = np.random.default_rng(0)
    uv = rng.uniform(0, 5, (900, 2))
    chunks, centers = column_chunks(uv, 2.0, 1.0, 64, 2, 0, uv.min(0), uv.max(0))
    assert chunks.shape[1] == 64 and len(centers) == len(chunks)
    for chunk, c in zip(chunks, centers, strict=True):
        assert in_column(uv[chunk], c, 2.0).all()
    # per vote, a point is in as many chunks as columns hold it (once per column)
    per_column = sum(in_column(uv, c, 2.0) for c in grid_centers(uv.min(0), uv.max(0), 2.0, 1.0))
    seen = np.zeros(len(uv), int)
    for chunk in chunks:
        seen[np.unique(chunk)] += 1
    assert (seen >= 2 * per_column).all() and per_column.min() >= 1


def test_partition_holds_every_point():
    parts = partition(10, 4, np.random.default_rng(1))
    assert parts.shape == (3, 4) and set(parts.ravel().tolist()) == set(range(10))
    assert sorted(parts.ravel()[:10].tolist()) == list(range(10))
    assert partition(2, 5, np.random.default_rng(0)).shape == (1, 5)

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid.data.cloud import LabeledCloud
from hybrid.engine.features import (
    InputSpec,
    RoomFrame,
    check_input_spec,
    normalize_xyz,
    room_features,
    room_inputs,
)
from hybrid.errors import CheckpointError


def _yaw(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _room(seed=0, n=3000):
    """A 6 x 4 m room, 3 m high: floor, ceiling, four walls, a table in one corner (so
    the footprint's third moments are not zero) - asymmetric under every turn."""
    rng = np.random.default_rng(seed)
    part = rng.integers(0, 7, n)
    xyz = rng.uniform([0, 0, 0], [6, 4, 3], (n, 3))
    xyz[part == 0, 2] = 0.0
    xyz[part == 1, 2] = 3.0
    xyz[part == 2, 0] = 0.0
    xyz[part == 3, 0] = 6.0
    xyz[part == 4, 1] = 0.0
    xyz[part == 5, 1] = 4.0
    table = part == 6
    xyz[table] = rng.uniform([4.5, 2.8, 0.0], [5.8, 3.9, 0.75], (table.sum(), 3))
    xyz[table & (rng.random(n) < 0.7), 2] = 0.75  # mostly the top
    rgb = rng.integers(0, 256, (n, 3))
    return LabeledCloud(xyz=xyz + [10.0, -3.0, 0.2], rgb=rgb)


def test_channel_layout():
    spec = InputSpec(features=("height", "rgb", "normals", "room_xyz"))
    assert spec.n_channels == 10
    assert spec.channels("height") == slice(3, 4) and spec.channels("rgb") == slice(4, 7)
    assert spec.channels("normals") == slice(7, 10) and spec.channels("room_xyz") == slice(10, 13)
    assert room_inputs(_room(n=200), spec).shape == (200, 13)


def test_height_above_floor_by_hand():
    # 300 floor points at z = 0.5, two strays below (under 1 %: they do not move the
    # floor), a point at 1.25 and the ceiling at 3.0
    xyz = np.zeros((304, 3))
    xyz[:, 0] = np.arange(304) % 10
    xyz[:300, 2] = 0.5
    xyz[300:, 2] = [-0.4, -0.1, 1.25, 3.0]
    spec = InputSpec(features=("height",), scale="none")
    got = room_inputs(LabeledCloud(xyz=xyz), spec)[:, 3]
    np.testing.assert_allclose(got[:300], 0.0, atol=1e-6)
    np.testing.assert_allclose(got[300:], [-0.9, -0.6, 0.75, 2.5], atol=1e-6)
    # the normalised z of normalize="floor" still starts at the lowest point
    np.testing.assert_allclose(room_inputs(LabeledCloud(xyz=xyz), spec)[300:, 2],
                               [0.0, 0.3, 1.65, 3.4], atol=1e-6)


def test_box_frame_matches_normalize_xyz():
    cloud = _room(n=500)
    spec = InputSpec(features=("room_xyz",))
    got = room_inputs(cloud, spec)
    np.testing.assert_allclose(got[:, :3], normalize_xyz(cloud.xyz), atol=1e-6)
    lo, hi = cloud.xyz.min(0), cloud.xyz.max(0)
    np.testing.assert_allclose(got[:, 3:], (cloud.xyz - lo) / (hi - lo), atol=1e-6)


def test_oriented_frame_of_a_turned_rectangle():
    # the rectangle's long side is found whatever the turn, and the box is its extent
    cloud = _room()
    turned = cloud.xyz @ _yaw(0.6).T
    frame = RoomFrame.of(turned, InputSpec(frame="oriented", scale="none"))
    u = frame.axes[0]
    assert abs(abs(u @ [np.cos(0.6), np.sin(0.6)]) - 1) < 1e-9
    np.testing.assert_allclose(frame.hi - frame.lo, [6.0, 4.0], atol=1e-6)
    np.testing.assert_allclose(frame.floor, 0.2, atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(st.floats(0, 2 * np.pi), st.floats(-50, 50), st.floats(-50, 50))
def test_oriented_features_are_yaw_invariant(angle, dx, dy):
    cloud = _room(n=1500)
    spec = InputSpec(features=("room_xyz", "height", "normals"), frame="oriented")
    turned = LabeledCloud(xyz=cloud.xyz @ _yaw(angle).T + [dx, dy, 0.0], rgb=cloud.rgb)
    a, b = room_features(cloud, spec), room_features(turned, spec)
    # room_xyz and height: equal; uv (where columns are cut): equal
    np.testing.assert_allclose(b.inputs[:, 3:7], a.inputs[:, 3:7], atol=1e-4)
    np.testing.assert_allclose(b.uv, a.uv, atol=1e-3)
    # normalised xyz and normals turn with the room (world axes, yaw augmentation's job)
    rot = _yaw(angle)[:, :].astype(np.float32)
    np.testing.assert_allclose(b.inputs[:, :3], a.inputs[:, :3] @ rot.T, atol=1e-4)
    np.testing.assert_allclose(b.inputs[:, 7:10], a.inputs[:, 7:10] @ rot.T, atol=1e-3)


def test_box_room_xyz_is_not_yaw_invariant():
    # why the oriented frame exists: the axis-aligned box of a turned room differs
    cloud = _room(n=1500)
    spec = InputSpec(features=("room_xyz",))
    turned = LabeledCloud(xyz=cloud.xyz @ _yaw(0.5).T)
    assert np.abs(room_inputs(turned, spec)[:, 3:] - room_inputs(cloud, spec)[:, 3:]).max() > 0.1


def test_normals_face_the_room_centre():
    cloud = _room(n=20000)
    spec = InputSpec(features=("normals",), scale="none")
    normals = room_inputs(cloud, spec)[:, 3:6]
    x, y, z = (cloud.xyz - [10.0, -3.0, 0.2]).T
    inner = (x > 0.5) & (x < 5.5) & (y > 0.5) & (y < 3.5)  # away from the walls
    floor = (np.abs(z) < 1e-5) & inner & (x < 4)  # and from the table
    ceiling = (np.abs(z - 3) < 1e-5) & inner
    wall = (np.abs(x) < 1e-5) & (z > 0.5) & (z < 2.5) & (y > 0.5) & (y < 3.5)
    for mask, want in ((floor, [0, 0, 1]), (ceiling, [0, 0, -1]), (wall, [1, 0, 0])):
        assert mask.sum() > 100
        np.testing.assert_allclose(normals[mask], np.broadcast_to(want, (mask.sum(), 3)),
                                   atol=1e-3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)


def test_given_normals_are_not_used():
    # the cloud's own normals (here all pointing down) are ignored: estimated ones are
    # what a scan without normals gets too
    cloud = _room(n=5000)
    spec = InputSpec(features=("normals",))
    given = LabeledCloud(xyz=cloud.xyz, normals=np.tile([[0.0, 0.0, -1.0]], (5000, 1)))
    np.testing.assert_array_equal(room_inputs(given, spec), room_inputs(cloud, spec))


def test_normals_cached_once(tmp_path, monkeypatch):
    import segmentation

    cloud = _room(n=400)
    spec = InputSpec(features=("normals",))
    first = room_inputs(cloud, spec)
    cached = room_features(cloud, spec, cache_dir=tmp_path).inputs
    np.testing.assert_array_equal(cached, first)
    assert len(list(tmp_path.glob("normals_*.npy"))) == 1

    def fail(*_):
        raise AssertionError("normals estimated again")

    monkeypatch.setattr(segmentation, "estimate_normals", fail)
    np.testing.assert_array_equal(room_features(cloud, spec, cache_dir=tmp_path).inputs, first)


def test_old_spec_dict_loads_with_defaults():
    old = {"features": ["rgb", "room_xyz"], "normalize": "floor", "scale": "unit"}
    spec = InputSpec.from_dict(old)
    assert spec == InputSpec()
    assert (spec.frame, spec.sampling, spec.column_size) == ("box", "room", 2.0)
    new = InputSpec(features=("height",), frame="oriented", sampling="two_scale",
                    column_size=1.5)
    assert InputSpec.from_dict(new.to_dict()) == new


def test_check_input_spec():
    check_input_spec(InputSpec(), InputSpec(), "a.pt")
    with pytest.raises(CheckpointError, match=r"checkpoint a.pt was trained on other inputs "
                       r"\(features: checkpoint \['rgb', 'room_xyz'\] vs data \['rgb'\]; "
                       r"sampling: checkpoint 'room' vs data 'two_scale'\)"):
        check_input_spec(InputSpec(), InputSpec(features=("rgb",), sampling="two_scale"),
                         "a.pt")


def test_degenerate_footprint_keeps_world_axes():
    xyz = np.c_[np.linspace(0, 3, 20), np.zeros(20), np.linspace(0, 2, 20)]  # a vertical line
    frame = RoomFrame.of(xyz, InputSpec(frame="oriented"))
    np.testing.assert_array_equal(frame.axes, np.eye(2))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(3, 3000), st.booleans())
def test_hull_candidates_keep_the_hull(seed, n, rounded):
    # the points the Akl-Toussaint filter keeps have the same convex hull as all points
    # (rounded coordinates: ties, repeated points and collinear runs on the edges)
    from scipy.spatial import ConvexHull, QhullError

    from hybrid.engine.features import _hull_candidates

    rng = np.random.default_rng(seed)
    xy = rng.normal(size=(n, 2)) * rng.uniform(0.1, 5, 2) + rng.uniform(-50, 50, 2)
    if rounded:
        xy = np.round(xy, 1)
    kept = _hull_candidates(xy)
    assert len(kept) <= len(xy) and set(map(tuple, kept)) <= set(map(tuple, xy))
    try:
        full = ConvexHull(xy)
    except QhullError:  # all points on one line: nothing to compare
        return
    sub = ConvexHull(kept)
    assert set(map(tuple, xy[full.vertices])) == set(map(tuple, kept[sub.vertices]))
    # a room-like footprint: a filled rectangle leaves only points near its outline
    room = rng.uniform([0, 0], [6, 4], size=(20_000, 2))
    assert len(_hull_candidates(room)) < 2_000


@pytest.mark.parametrize("frame", ["box", "oriented"])
def test_rows_are_those_rows_of_the_whole_room(frame, tmp_path):
    from hybrid.data.synthetic import generate_room

    room = generate_room("office", 2, points=3000)
    spec = InputSpec(features=("rgb", "room_xyz", "normals", "height"), frame=frame)
    rows = np.sort(np.random.default_rng(0).choice(len(room), 700, replace=False))
    whole = room_features(room, spec, cache_dir=tmp_path)
    part = room_features(room, spec, cache_dir=tmp_path, rows=rows)
    np.testing.assert_array_equal(part.inputs, whole.inputs[rows])
    np.testing.assert_array_equal(part.uv, whole.uv[rows])
    for name in ("center", "axes", "lo", "hi", "z_lo", "z_hi", "floor", "radius"):
        np.testing.assert_array_equal(getattr(part.frame, name), getattr(whole.frame, name))

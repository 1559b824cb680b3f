import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid.data.cloud import LabeledCloud
from hybrid.engine.dataset import (
    NEUTRAL_RGB,
    AugmentConfig,
    InputSpec,
    RoomSamples,
    augment_points,
    normalize_xyz,
    room_inputs,
    sample_indices,
)
from hybrid.errors import InputError

BOX = np.array([[1.0, 2.0, 0.5], [3.0, 6.0, 0.5], [1.0, 6.0, 3.5], [3.0, 2.0, 3.5]])


def test_normalize_floor_unit_by_hand():
    # bbox centre (2, 4), floor 0.5; largest distance sqrt(1 + 4 + 9)
    got = normalize_xyz(BOX, "floor", "unit")
    want = np.array([[-1, -2, 0], [1, 2, 0], [-1, 2, 3], [1, -2, 3]]) / np.sqrt(14)
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert got.dtype == np.float32


def test_normalize_center_none_by_hand():
    got = normalize_xyz(BOX, "center", "none")
    np.testing.assert_allclose(got, [[-1, -2, -1.5], [1, 2, -1.5], [-1, 2, 1.5], [1, -2, 1.5]])


def test_normalize_single_point_and_far_offset():
    np.testing.assert_array_equal(normalize_xyz(np.array([[5.0, 5.0, 5.0]])), [[0, 0, 0]])
    far = BOX + np.array([5e5, 4e6, 100.0])  # survey coordinates: float64 inside
    np.testing.assert_allclose(normalize_xyz(far), normalize_xyz(BOX), atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))
def test_normalize_translation_invariant(seed, dx, dy):
    xyz = np.random.default_rng(seed).uniform(-5, 5, (17, 3))
    moved = xyz + np.array([dx, dy, 0.0])
    np.testing.assert_allclose(normalize_xyz(moved), normalize_xyz(xyz), atol=1e-5)
    assert np.abs(np.linalg.norm(normalize_xyz(xyz), axis=1).max() - 1) < 1e-6


def test_room_inputs_channels():
    rgb = np.array([[0, 0, 0], [255, 255, 255], [51, 102, 153], [0, 255, 0]], np.uint8)
    cloud = LabeledCloud(xyz=BOX, rgb=rgb)
    spec = InputSpec(features=("room_xyz", "rgb"), normalize="center", scale="none")
    got = room_inputs(cloud, spec)
    assert got.shape == (4, 9) and spec.n_channels == 6
    np.testing.assert_allclose(got[:, :3], normalize_xyz(BOX, "center", "none"))
    np.testing.assert_allclose(got[:, 3:6], [[0, 0, 0], [1, 1, 0], [0, 1, 1], [1, 0, 1]])
    np.testing.assert_allclose(got[:, 6:], rgb / 255.0, rtol=1e-6)
    assert spec.channels("rgb") == slice(6, 9) and spec.channels("room_xyz") == slice(3, 6)
    assert InputSpec(features=()).channels("rgb") is None


def test_room_inputs_needs_rgb():
    with pytest.raises(InputError, match="has no colours but the model expects 'rgb'"):
        room_inputs(LabeledCloud(xyz=BOX, name="bare"), InputSpec())


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"features": ("rgb", "curvature")},
     "features must be distinct names from rgb, room_xyz, normals, height"),
    ({"features": ("rgb", "rgb")}, "features must be distinct"),
    ({"normalize": "mean"}, "normalize must be one of floor, center"),
    ({"scale": "cm"}, "scale must be one of unit, none"),
    ({"frame": "pca"}, "frame must be one of box, oriented"),
    ({"sampling": "blocks"}, "sampling must be one of room, two_scale"),
    ({"column_size": 0}, "column_size must be > 0 metres"),
])
def test_input_spec_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        InputSpec(**kwargs)


def test_input_spec_roundtrip():
    spec = InputSpec(features=("room_xyz",), normalize="center", scale="none")
    assert InputSpec.from_dict(spec.to_dict()) == spec


@pytest.mark.parametrize(("n_total", "n_points"), [(1, 4), (2, 2), (31, 16), (33, 40), (5, 1)])
def test_sample_indices(n_total, n_points):
    idx = sample_indices(n_total, n_points, np.random.default_rng(0))
    assert idx.shape == (n_points,) and idx.min() >= 0 and idx.max() < n_total
    if n_total >= n_points:
        assert len(np.unique(idx)) == n_points  # without replacement
    else:
        assert set(idx) == set(range(n_total))  # every point at least once


def test_augment_steps():
    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(-1, 1, (50, 3)), rng.uniform(0, 1, (50, 3))], 1)
    pts = pts.astype(np.float32)
    spec = InputSpec()
    rot = augment_points(pts, np.random.default_rng(1), AugmentConfig(
        scale_low=1, scale_high=1, jitter_sigma=0, color_sigma=0), spec)
    np.testing.assert_allclose(rot[:, 2], pts[:, 2])  # z kept
    np.testing.assert_allclose(np.linalg.norm(rot[:, :2], axis=1),
                               np.linalg.norm(pts[:, :2], axis=1), rtol=1e-5)
    np.testing.assert_array_equal(rot[:, 3:], pts[:, 3:])
    assert not np.allclose(rot[:, :2], pts[:, :2])
    scaled = augment_points(pts, np.random.default_rng(1), AugmentConfig(
        rotate_z=False, scale_low=2, scale_high=2, jitter_sigma=0, color_sigma=0), spec)
    np.testing.assert_allclose(scaled[:, :3], 2 * pts[:, :3], rtol=1e-6)
    jit = augment_points(pts, np.random.default_rng(1), AugmentConfig(
        rotate_z=False, scale_low=1, scale_high=1, jitter_sigma=1.0, jitter_clip=0.01,
        color_sigma=0.5), spec)
    assert np.abs(jit[:, :3] - pts[:, :3]).max() <= 0.01 + 1e-6
    assert jit[:, 3:].min() >= 0 and jit[:, 3:].max() <= 1 and not np.allclose(jit[:, 3:], pts[:, 3:])
    off = augment_points(pts, rng, AugmentConfig(enabled=False), spec)
    np.testing.assert_array_equal(off, pts)
    assert off is not pts


_COLOR_ONLY = {"rotate_z": False, "scale_low": 1, "scale_high": 1, "jitter_sigma": 0,
               "color_sigma": 0}


def _colored(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.uniform(-1, 1, (n, 3)), rng.uniform(0.2, 0.8, (n, 3))],
                          1).astype(np.float32)


def test_color_dropout_rate():
    # Bernoulli(p) per sample: 2000 samples at p = 0.3, within 5 standard deviations
    pts, spec, p, n = _colored(20), InputSpec(features=("rgb",)), 0.3, 2000
    cfg = AugmentConfig(**_COLOR_ONLY, color_dropout=p)
    dropped = 0
    for i in range(n):
        out = augment_points(pts, np.random.default_rng([9, i]), cfg, spec)
        grey = np.allclose(out[:, 3:], 128 / 255)
        assert grey or np.array_equal(out[:, 3:], pts[:, 3:])  # all or nothing
        dropped += grey
        np.testing.assert_array_equal(out[:, :3], pts[:, :3])  # only colours touched
    assert abs(dropped / n - p) <= 5 * np.sqrt(p * (1 - p) / n)
    assert NEUTRAL_RGB == 128 / 255


def test_color_jitter_bounds():
    # brightness b, contrast c, white balance w: every output colour lies in
    # mean + (x - mean) * [1-c, 1+c] * [1-w, 1+w] + [-b, b], clipped to [0, 1]
    pts, spec = _colored(), InputSpec(features=("rgb",))
    b, c, w = 0.1, 0.2, 0.15
    mean = pts[:, 3:].mean(axis=0)
    dev = np.abs(pts[:, 3:] - mean)
    changed = 0
    for i in range(200):
        cfg = AugmentConfig(**_COLOR_ONLY, brightness=b, contrast=c, white_balance=w)
        out = augment_points(pts, np.random.default_rng([4, i]), cfg, spec)[:, 3:]
        assert out.min() >= 0 and out.max() <= 1
        centre = mean * (1 + w)  # the largest the gain can take the mean
        bound = centre + dev * (1 + c) * (1 + w) + b
        assert (out <= np.minimum(bound, 1) + 1e-6).all()
        assert (out >= np.maximum(mean * (1 - w) - dev * (1 + c) * (1 + w) - b, 0) - 1e-6).all()
        changed += not np.allclose(out, pts[:, 3:])
        # one brightness / contrast per sample: the order of the points' colours along
        # each channel survives (a gain and a shift are monotone)
        for ch in range(3):
            order = np.argsort(pts[:, 3 + ch], kind="stable")
            assert (np.diff(out[order, ch]) >= -1e-6).all()
    assert changed == 200


def test_yaw_turns_normals_with_the_points():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-1, 1, (40, 3))
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    spec = InputSpec(features=("normals", "height"))
    pts = np.concatenate([xyz, normals, rng.uniform(0, 3, (40, 1))], 1).astype(np.float32)
    cfg = AugmentConfig(**{**_COLOR_ONLY, "rotate_z": True})
    out = augment_points(pts, np.random.default_rng(2), cfg, spec)
    # the same rotation: find it from the first point, check it on all
    angle = np.arctan2(out[0, 1], out[0, 0]) - np.arctan2(pts[0, 1], pts[0, 0])
    rot = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                    [0, 0, 1]])
    np.testing.assert_allclose(out[:, :3], pts[:, :3] @ rot.T, atol=1e-5)
    np.testing.assert_allclose(out[:, 3:6], pts[:, 3:6] @ rot.T, atol=1e-5)
    np.testing.assert_array_equal(out[:, 6], pts[:, 6])  # height is not turned


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"scale_low": 1.3, "scale_high": 1.2}, "0 < low <= high, got 1.3, 1.2"),
    ({"scale_low": 0.0}, "0 < low <= high"),
    ({"jitter_sigma": -1.0}, r"augment.jitter_sigma must be >= 0, got -1.0"),
    ({"brightness": -0.1}, r"augment.brightness must be >= 0, got -0.1"),
    ({"contrast": 1.5}, r"augment.contrast must lie in \[0, 1\], got 1.5"),
    ({"white_balance": -0.2}, r"augment.white_balance must lie in \[0, 1\]"),
    ({"color_dropout": 2.0}, r"augment.color_dropout must lie in \[0, 1\], got 2.0"),
])
def test_augment_config_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AugmentConfig(**kwargs)


def test_samples_deterministic_and_epoch_dependent(rooms):
    ds = RoomSamples(rooms, n_points=64, samples_per_room=2, augment=AugmentConfig(), seed=5)
    twin = RoomSamples(rooms, n_points=64, samples_per_room=2, augment=AugmentConfig(), seed=5)
    assert len(ds) == 2 * len(rooms)
    a, b = ds[3], twin[3]
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert a["room"] == 1 and a["scene"] == rooms[1].scene and a["scene"].shape == ()
    assert a["points"].shape == (64, 9) and a["points"].dtype == np.float32
    assert a["seg"].shape == (64,) and a["seg"].dtype == np.int64
    assert not np.array_equal(ds[2]["points"], ds[3]["points"])  # two samples of a room
    ds.set_epoch(1)
    assert not np.array_equal(ds[3]["points"], a["points"])


def test_samples_match_room(rooms):
    # without augmentation a sample's rows are rows of the room's input, labels aligned
    ds = RoomSamples(rooms, n_points=50)
    full = room_inputs(rooms[0], InputSpec())
    item = ds[0]
    rows = {tuple(r): lab for r, lab in zip(full.round(6), rooms[0].labels, strict=True)}
    for r, lab in zip(item["points"].round(6), item["seg"], strict=True):
        assert rows[tuple(r)] == lab


def test_fixed_samples_ignore_epoch(rooms):
    ds = RoomSamples(rooms, n_points=32, fixed=True)
    first = ds[0]["points"]
    ds.set_epoch(7)
    np.testing.assert_array_equal(ds[0]["points"], first)


def test_point_loading_and_small_rooms():
    from _tiny import make_room

    ds = RoomSamples([make_room(0, 4, n=5)], n_points=12, loading="point")
    item = ds[0]
    assert item["scene"].shape == (12,) and (item["scene"] == 4).all()
    assert item["points"].shape == (12, 9)


def test_counts(rooms):
    ds = RoomSamples(rooms, n_points=8)
    labels = np.concatenate([r.labels for r in rooms])
    np.testing.assert_array_equal(ds.class_counts(), np.bincount(labels, minlength=15))
    np.testing.assert_array_equal(ds.scene_counts(), [3, 0, 0, 3, 0, 0])


def test_samples_errors(rooms):
    with pytest.raises(InputError, match="no rooms to sample from"):
        RoomSamples([])
    with pytest.raises(InputError, match="has no point labels"):
        RoomSamples([LabeledCloud(xyz=BOX, name="x")])
    with pytest.raises(InputError, match="loading must be 'scene' or 'point', got 'room'"):
        RoomSamples(rooms, loading="room")
    with pytest.raises(ValueError, match="n_points == 0, must be >= 1"):
        RoomSamples(rooms, n_points=0)
    with pytest.raises(ValueError, match="samples_per_room == -1, must be >= 1"):
        RoomSamples(rooms, samples_per_room=-1)
    with pytest.raises(TypeError, match="n_points must be an instance of"):
        RoomSamples(rooms, n_points=True)
    with pytest.raises(IndexError, match="sample 99 out of range"):
        RoomSamples(rooms)[99]
    from hybrid.data.taxonomy import Taxonomy

    other = Taxonomy(scenes=("a", "b"))
    odd = LabeledCloud(xyz=BOX, labels=[0, 0, 1, 1], taxonomy=other, name="odd")
    with pytest.raises(InputError, match="room 'odd' uses a different taxonomy"):
        RoomSamples([rooms[0], odd])

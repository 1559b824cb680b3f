"""hybrid.data.cloud.LabeledCloud: normalisation and validation of the point container."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.errors import InputError


def make(n=5, seed=0, **kwargs):
    rng = np.random.default_rng(seed)
    fields = dict(xyz=rng.normal(size=(n, 3)), rgb=rng.integers(0, 256, (n, 3)),
                  normals=rng.normal(size=(n, 3)), labels=rng.integers(-1, 15, n),
                  instances=rng.integers(-1, 3, n), scene=3, name="room")
    fields.update(kwargs)
    return LabeledCloud(**fields)


def test_fields_are_normalised_to_canonical_dtypes():
    c = make(n=7)
    assert c.xyz.dtype == np.float32 and c.xyz.flags.c_contiguous
    assert c.rgb.dtype == np.uint8
    assert c.normals.dtype == np.float32
    assert c.labels.dtype == np.int64 and c.instances.dtype == np.int64
    assert len(c) == 7 and c.scene_name == "office" and c.has_colors and c.has_labels
    assert c.taxonomy is DEFAULT_TAXONOMY


def test_minimal_cloud():
    c = LabeledCloud([[0, 0, 0]])
    assert c.rgb is None and c.labels is None and c.scene == -1
    assert c.scene_name is None and not c.has_colors and not c.has_labels
    assert repr(c) == "LabeledCloud('': 1 points)"


def test_all_unlabeled_is_not_has_labels():
    assert not LabeledCloud(np.zeros((2, 3)), labels=[-1, -1]).has_labels


def test_float_colours():
    unit = LabeledCloud(np.zeros((2, 3)), rgb=[[0.0, 0.5, 1.0], [1.0, 1.0, 1.0]])
    np.testing.assert_array_equal(unit.rgb, [[0, 128, 255], [255, 255, 255]])
    byte = LabeledCloud(np.zeros((2, 3)), rgb=[[0.0, 127.6, 300.0], [2.0, 3.0, 4.0]])
    np.testing.assert_array_equal(byte.rgb, [[0, 128, 255], [2, 3, 4]])


def test_float_labels_that_are_integers_are_accepted():
    c = LabeledCloud(np.zeros((2, 3)), labels=[1.0, -1.0], instances=[0.0, 2.0])
    assert c.labels.tolist() == [1, -1] and c.labels.dtype == np.int64


def test_select_keeps_fields_aligned():
    c = make(n=9)
    mask = c.labels >= 0
    sub = c.select(mask)
    np.testing.assert_array_equal(sub.xyz, c.xyz[mask])
    np.testing.assert_array_equal(sub.rgb, c.rgb[mask])
    np.testing.assert_array_equal(sub.labels, c.labels[mask])
    np.testing.assert_array_equal(sub.instances, c.instances[mask])
    assert sub.scene == c.scene and sub.name == c.name
    picked = c.select(np.array([4, 0]))
    np.testing.assert_array_equal(picked.normals, c.normals[[4, 0]])


def test_repr_lists_fields():
    assert repr(make()) == ("LabeledCloud('room': 5 points, rgb, normals, labels, instances, "
                            "scene=office)")


def test_custom_taxonomy_bounds_labels_and_scene():
    t = Taxonomy(classes=("a", "b"), scenes=("s",), colors=((0, 0, 0), (1, 1, 1)))
    c = LabeledCloud(np.zeros((2, 3)), labels=[0, 1], scene=0, taxonomy=t)
    assert c.scene_name == "s"
    with pytest.raises(InputError, match=r"labels must lie in \[-1, 1\], got \[0, 2\]"):
        LabeledCloud(np.zeros((2, 3)), labels=[0, 2], taxonomy=t)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"xyz": np.zeros((0, 3))}, r"'room' is empty \(0 points\)"),
        ({"xyz": np.zeros((4, 2))}, r"xyz must have shape \(n_points, 3\), got \(4, 2\)"),
        ({"xyz": np.zeros(3)}, r"xyz must have shape \(n_points, 3\), got \(3,\)"),
        ({"xyz": np.array([["a", "b", "c"]])}, "xyz must be numeric, got dtype <U1"),
        ({"xyz": np.array([[0, 0, np.nan], [0, 0, 0], [np.inf, 0, 0]])},
         "has 2 points with NaN/inf coordinates"),
        ({"rgb": np.zeros((4, 3))}, "rgb has 4 rows but xyz has 5"),
        ({"rgb": np.full((5, 3), np.nan)}, "rgb has NaN/inf values"),
        ({"rgb": np.full((5, 3), 256)}, r"integer rgb must lie in \[0, 255\], got \[256, 256\]"),
        ({"rgb": np.full((5, 3), -1)}, r"integer rgb must lie in \[0, 255\]"),
        ({"rgb": np.full((5, 3), "x")}, "rgb must be numeric"),
        ({"normals": np.zeros((5, 4))}, r"normals must have shape \(n_points, 3\)"),
        ({"normals": np.full((5, 3), np.nan)}, "normals have NaN/inf values"),
        ({"labels": np.zeros(4)}, r"labels must have shape \(5,\), got \(4,\)"),
        ({"labels": np.full(5, 0.5)}, "labels must be integers"),
        ({"labels": np.full(5, np.nan)}, "labels must be integers"),
        ({"labels": np.full(5, "a")}, "labels must be integers, got dtype"),
        ({"labels": np.full(5, 15)}, r"labels must lie in \[-1, 14\], got \[15, 15\]"),
        ({"labels": np.full(5, -2)}, r"labels must lie in \[-1, 14\]"),
        ({"instances": np.zeros((5, 1))}, r"instances must have shape \(5,\)"),
        ({"scene": 6}, r"scene must lie in \[-1, 5\], got 6"),
        ({"scene": -2}, r"scene must lie in \[-1, 5\], got -2"),
    ],
)
def test_invalid_clouds_raise_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        make(**kwargs)


def test_input_error_is_a_value_error():
    with pytest.raises(ValueError, match="empty"):
        LabeledCloud(np.zeros((0, 3)))


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 1000))
def test_select_of_everything_is_identity(n, seed):
    c = make(n=n, seed=seed)
    same = c.select(np.ones(n, dtype=bool))
    for field in ("xyz", "rgb", "normals", "labels", "instances"):
        np.testing.assert_array_equal(getattr(same, field), getattr(c, field))
    order = np.random.default_rng(seed).permutation(n)
    back = c.select(order).select(np.argsort(order))
    np.testing.assert_array_equal(back.xyz, c.xyz)
    np.testing.assert_array_equal(back.labels, c.labels)

"""Presence and occurrence: hand-computed tables and every error."""

import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rules import occurrence_table, presence_matrix


def test_presence_by_points_or_fraction():
    counts = [[10, 0, 5],    # total 15: 10 >= 10 points; 5 >= 0.25 * 15
              [9, 1, 90],    # total 100: 9 < 10 points and < 25
              [0, 0, 0]]     # empty scene: nothing present
    got = presence_matrix(counts, min_points=10, min_fraction=0.25)
    assert got.tolist() == [[True, False, True], [False, False, True],
                            [False, False, False]]


def test_zero_fraction_means_any_point_but_never_zero():
    got = presence_matrix([[0, 1, 1000]], min_points=500, min_fraction=0.0)
    assert got.tolist() == [[False, True, True]]


def test_occurrence_by_hand(caplog):
    # scene 0: three samples; scene 1: one; scene 2: none
    counts = [[60, 0, 70], [80, 10, 0], [55, 60, 0], [0, 0, 99]]
    with caplog.at_level(logging.WARNING, logger="rules.occurrence"):
        table = occurrence_table(counts, [0, 0, 0, 1], n_scenes=3, min_points=50,
                                 min_fraction=0.5)
    # presence (50 points or half of the row): [T F T], [T F F], [T T F], [F F T]
    np.testing.assert_allclose(table[:2], [[1.0, 1 / 3, 1 / 3], [0.0, 0.0, 1.0]])
    assert np.isnan(table[2]).all()
    assert "no sample of scene index(es) [2]" in caplog.text


def test_default_n_scenes_from_labels():
    assert occurrence_table([[100], [0]], [1, 1]).shape == (2, 1)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), n_scenes=st.integers(1, 4))
def test_occurrence_matches_a_loop(seed, n, n_scenes):
    rng = np.random.default_rng(seed)
    counts = rng.integers(0, 120, size=(n, 5)) * (rng.random((n, 5)) < 0.6)
    labels = rng.integers(0, n_scenes, size=n)
    table = occurrence_table(counts, labels, n_scenes=n_scenes, min_points=50,
                             min_fraction=0.3)
    for s in range(n_scenes):
        rows = counts[labels == s]
        if not len(rows):
            assert np.isnan(table[s]).all()
            continue
        present = [[c > 0 and (c >= 50 or c >= 0.3 * row.sum()) for c in row] for row in rows]
        np.testing.assert_allclose(table[s], np.mean(present, axis=0))
    finite = table[np.isfinite(table)]
    assert ((finite >= 0) & (finite <= 1)).all()


@pytest.mark.parametrize("counts, match", [
    ([1, 2, 3], r"for one scene pass counts\[None\]"),
    (np.zeros((0, 3)), "at least one of each"),
    ([["a", "b"]], "must be numeric point counts"),
    ([[1, -2]], "non-negative integer point counts"),
    ([[1.5, 2]], "non-negative integer point counts"),
    ([[np.nan, 2]], "non-negative integer point counts"),
])
def test_bad_counts(counts, match):
    with pytest.raises(ValueError, match=match):
        presence_matrix(counts)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"min_points": 0}, ValueError, "min_points == 0, must be >= 1"),
    ({"min_points": True}, TypeError, "min_points must be an instance of int, not bool"),
    ({"min_fraction": 1.5}, ValueError, "min_fraction == 1.5, must be <= 1"),
])
def test_bad_thresholds(kwargs, error, match):
    with pytest.raises(error, match=match):
        presence_matrix([[1, 2]], **kwargs)


@pytest.mark.parametrize("labels, kwargs, match", [
    ([0], {}, r"scene_labels must have shape \(2,\)"),
    ([0, 2], {"n_scenes": 2}, r"scene_labels must lie in \[0, 1\]"),
    ([0, -1], {"n_scenes": 2}, "drop samples of unknown scene"),
    ([0.5, 1], {"n_scenes": 2}, "must be integer scene indices"),
    ([0, 1], {"n_scenes": 0}, "n_scenes == 0, must be >= 1"),
])
def test_bad_scene_labels(labels, kwargs, match):
    with pytest.raises(ValueError, match=match):
        occurrence_table([[1, 2], [3, 4]], labels, **kwargs)

"""Det3DMRF voxel baseline: voxelisation, grid neighbourhoods, a two-block scene."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import mrf


@pytest.mark.parametrize("n_points", [1, 2, 31, 33, 400])
def test_voxelize_matches_dictionary_oracle(n_points):
    rng = np.random.default_rng(n_points)
    xyz = rng.uniform(-1.0, 2.0, (n_points, 3))
    ids, coords = mrf.voxelize(xyz, 0.3)
    cells = np.floor((xyz - xyz.min(axis=0)) / 0.3).astype(int)
    assert ids.shape == (n_points,) and coords.shape[1] == 3
    np.testing.assert_array_equal(coords[ids], cells)  # every point lands in its own cell
    assert len({tuple(c) for c in cells}) == coords.shape[0]  # one voxel per occupied cell
    assert np.all(np.diff(coords @ [10**8, 10**4, 1]) > 0)  # lexicographic, no repeats


def _edge_oracle(coords, connectivity):
    out = []
    for a, b in itertools.combinations(range(len(coords)), 2):
        step = np.abs(coords[a] - coords[b])
        near = step.sum() == 1 if connectivity == 6 else step.max() == 1
        if near:
            out.append([a, b])
    return np.array(out, dtype=np.int64).reshape(-1, 2)


@pytest.mark.parametrize("connectivity", [6, 26])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_voxel_edges_match_all_pairs_oracle(connectivity, seed):
    rng = np.random.default_rng(seed)
    coords = np.unique(rng.integers(-3, 3, (70, 3)), axis=0)
    coords = coords[rng.permutation(len(coords))]  # any order
    got = mrf.voxel_edges(coords, connectivity)
    np.testing.assert_array_equal(got, _edge_oracle(coords, connectivity))


def test_voxel_edges_small_cases():
    assert mrf.voxel_edges([[5, 5, 5]]).shape == (0, 2)
    assert mrf.voxel_edges(np.empty((0, 3), dtype=int)).shape == (0, 2)
    assert mrf.voxel_edges([[0, 0, 0], [1, 1, 1]], 6).shape == (0, 2)
    assert mrf.voxel_edges([[0, 0, 0], [1, 1, 1]], 26).tolist() == [[0, 1]]


def _two_blocks(rng, n_per_block=600, flip=0.3):
    # two touching 0.4 m boxes side by side; truth = block; 30% of points misled
    left = rng.uniform([0.0, 0, 0], [0.4, 0.4, 0.4], (n_per_block, 3))
    right = rng.uniform([0.4, 0, 0], [0.8, 0.4, 0.4], (n_per_block, 3))
    xyz = np.concatenate([left, right])
    truth = np.repeat([0, 1], n_per_block)
    confident = np.where(rng.random(truth.size) < flip, 1 - truth, truth)
    probs = np.full((truth.size, 2), 0.3)
    probs[np.arange(truth.size), confident] = 0.7
    return xyz, probs, truth


# 26 neighbours: the 16-voxel interface has ~100 edges, so lambda must be smaller for the
# cut between the blocks (cost ~100 lambda) to stay below the unary gain (~64 x 0.34)
@pytest.mark.parametrize(("connectivity", "lam"), [(6, 0.5), (26, 0.1)])
def test_two_block_scene_is_cleaned_up(connectivity, lam):
    xyz, probs, truth = _two_blocks(np.random.default_rng(0))
    argmax_acc = (probs.argmax(axis=1) == truth).mean()
    model = mrf.VoxelMRF(voxel_size=0.1, connectivity=connectivity, lam=lam).fit(probs, xyz)
    acc = (model.point_labels_ == truth).mean()
    assert argmax_acc < 0.75 and acc > 0.97
    assert model.coords_.shape[0] == 128  # an 8 x 4 x 4 grid, 4 x 4 x 4 per block
    assert model.result_.energy <= model.result_.history[0]
    np.testing.assert_array_equal(model.point_labels_, model.labels_[model.voxel_ids_])
    labels, result = mrf.voxel_mrf(probs, xyz, voxel_size=0.1, connectivity=connectivity,
                                   lam=lam)
    np.testing.assert_array_equal(labels, model.point_labels_)
    assert result.energy == pytest.approx(model.result_.energy)


def test_zero_lambda_gives_voxel_geometric_mean_argmax():
    xyz, probs, _ = _two_blocks(np.random.default_rng(1), n_per_block=200)
    model = mrf.VoxelMRF(voxel_size=0.1, lam=0.0).fit(probs, xyz)
    unary = mrf.unary_from_point_probs(probs, model.voxel_ids_)
    np.testing.assert_array_equal(model.labels_, unary.argmin(axis=1))
    np.testing.assert_array_equal(model.fit_predict(probs, xyz), model.point_labels_)


@pytest.mark.parametrize(("call", "match"), [
    (lambda: mrf.voxelize(np.ones((3, 3)), 0.0), "voxel_size == 0.0, must be > 0"),
    (lambda: mrf.voxelize(np.ones((3, 3)), np.nan), "voxel_size == nan, must be a finite number"),
    (lambda: mrf.voxelize(np.ones((3, 2)), 0.1), r"xyz must have shape \(n_points, 3\)"),
    (lambda: mrf.voxelize(np.empty((0, 3)), 0.1), "xyz has no points"),
    (lambda: mrf.voxelize([[0, 0, np.nan]], 0.1), "xyz has 1 NaN"),
    (lambda: mrf.voxel_edges([[0, 0, 0]], 8), r"connectivity must be one of \[6, 26\]"),
    (lambda: mrf.voxel_edges([[0, 0, 0], [0, 0, 0]]), "coords has repeated voxels"),
    (lambda: mrf.voxel_edges([[0, 0, 0.5]]), "coords must hold integers"),
    (lambda: mrf.VoxelMRF().fit(np.ones((2, 2)), np.ones((3, 3))),
     "probs has 2 rows but there are 3 points"),
    (lambda: mrf.VoxelMRF(lam=-1).fit(np.ones((2, 2)), np.ones((2, 3))), "lam == -1, must be >= 0"),
    (lambda: mrf.VoxelMRF(connectivity=8).fit(np.ones((2, 2)), np.ones((2, 3))),
     r"connectivity must be one of \[6, 26\]"),
])
def test_voxel_input_checks(call, match):
    with pytest.raises(ValueError, match=match):
        call()

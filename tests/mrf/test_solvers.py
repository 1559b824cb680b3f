"""One contract suite for every registered solver, plus solver-specific checks."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mrf
from mrf._graphcut import reordered
from mrf.expansion import expansion_cycles

METHODS = sorted(mrf.SOLVERS)
GRAPH_CUT = sorted(name for name, s in mrf.SOLVERS.items() if s.graph_cut)


@pytest.mark.parametrize("method", METHODS)
def test_result_contract(method, make_graph):
    rng = np.random.default_rng(1)
    unary, edges, weights = make_graph(rng, 7, 3, weight_scale=2.0)
    result = mrf.solve(unary, edges, weights, method)
    assert isinstance(result, mrf.MRFResult)
    assert result.method == method and result.converged
    assert result.labels.shape == (7,) and result.labels.dtype == np.int64
    assert result.labels.min() >= 0 and result.labels.max() < 3
    assert result.history[0] == pytest.approx(
        mrf.energy(unary.argmin(axis=1), unary, edges, weights))
    assert result.energy == pytest.approx(mrf.energy(result.labels, unary, edges, weights))
    assert result.energy == pytest.approx(result.history[-1])
    assert np.all(np.diff(result.history) <= 1e-12)
    assert result.iterations == len(result.history) - 1 >= 1
    assert result.time >= 0
    assert result.summary() == {"method": method, "energy": result.energy,
                                "history": result.history, "iterations": result.iterations,
                                "time": result.time, "converged": True}


@pytest.mark.parametrize("method", METHODS)
def test_zero_lambda_gives_unary_argmin(method, make_graph):
    rng = np.random.default_rng(2)
    unary, edges, weights = make_graph(rng, 8, 4)
    result = mrf.solve(unary, edges, 0.0 * weights, method)
    np.testing.assert_array_equal(result.labels, unary.argmin(axis=1))


@pytest.mark.parametrize("method", [*GRAPH_CUT, "exact"])
def test_huge_lambda_on_connected_graph_gives_one_label(method, make_graph):
    rng = np.random.default_rng(3)
    unary, _, _ = make_graph(rng, 8, 4)
    edges = np.stack([np.arange(7), np.arange(1, 8)], axis=1)  # a path: connected
    result = mrf.solve(unary, edges, np.full(7, 1e3), method)
    assert np.unique(result.labels).size == 1
    # the one label is the one with the smallest total unary
    assert result.labels[0] == unary.sum(axis=0).argmin()


@pytest.mark.parametrize("method", METHODS)
def test_isolated_nodes_and_single_label(method):
    unary = np.array([[0.3, 0.1], [0.0, 2.0], [5.0, 1.0]])
    result = mrf.solve(unary, np.empty((0, 2), dtype=int), [], method)
    np.testing.assert_array_equal(result.labels, [1, 0, 1])
    single = mrf.solve(np.array([[1.0], [2.0]]), [[0, 1]], [4.0], method)
    assert single.labels.tolist() == [0, 0] and single.energy == pytest.approx(3.0)
    lone = mrf.solve([[0.5, 0.25]], np.empty((0, 2)), [], method)
    assert lone.labels.tolist() == [1]


@pytest.mark.parametrize("method", METHODS)
def test_duplicate_edges_add_their_weights(method, make_graph):
    rng = np.random.default_rng(4)
    unary, edges, weights = make_graph(rng, 7, 3, weight_scale=1.5)
    doubled = mrf.solve(unary, np.concatenate([edges, edges[:, ::-1]]),
                        np.concatenate([0.4 * weights, 0.6 * weights]), method)
    single = mrf.solve(unary, edges, weights, method)
    assert doubled.energy == pytest.approx(single.energy)


@pytest.mark.parametrize("method", METHODS)
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_nodes=st.integers(1, 7), n_labels=st.integers(1, 4))
def test_energy_never_above_the_initial_labeling(method, seed, n_nodes, n_labels):
    rng = np.random.default_rng(seed)
    unary = rng.normal(size=(n_nodes, n_labels))  # any sign
    i, j = np.triu_indices(n_nodes, k=1)
    edges = np.stack([i, j], axis=1)
    weights = rng.exponential(size=i.size) * (rng.random(i.size) < 0.6)
    init = rng.integers(0, n_labels, n_nodes)
    result = mrf.solve(unary, edges, weights, method, init=init)
    start = mrf.energy(init, unary, edges, weights)
    assert result.history[0] == pytest.approx(start)
    assert result.energy <= start + 1e-9
    assert np.all(np.diff(result.history) <= 1e-12)


BAD_GRAPHS = [
    ((np.ones(3), [[0, 1]], [1.0]), r"unary must have shape \(n_nodes, n_labels\)"),
    ((np.ones((0, 2)), np.empty((0, 2)), []), "at least one node and one label"),
    (([[0.0, np.nan], [1, 1]], [[0, 1]], [1.0]), "unary has 1 NaN or infinite"),
    (([[0.0, np.inf], [1, 1]], [[0, 1]], [1.0]), "unary has 1 NaN or infinite"),
    ((np.ones((2, 2)), [[0, 1, 1]], [1.0]), r"edges must have shape \(n_edges, 2\)"),
    ((np.ones((2, 2)), [[0, 2]], [1.0]), "there are 2 nodes"),
    ((np.ones((2, 2)), [[-1, 1]], [1.0]), "there are 2 nodes"),
    ((np.ones((2, 2)), [[1, 1]], [1.0]), "1 self-loop"),
    ((np.ones((2, 2)), [[0, 1.5]], [1.0]), "edges must hold integers"),
    ((np.ones((2, 2)), [[0, 1]], [-0.5]), "weights must be >= 0"),
    ((np.ones((2, 2)), [[0, 1]], [np.nan]), "weights has 1 NaN"),
    ((np.ones((2, 2)), [[0, 1]], [1.0, 2.0]), "weights has 2 values but there are 1 edges"),
    ((np.ones((2, 2)), [[0, 1]], [[1.0]]), r"weights must have shape \(n_edges,\)"),
    (([[0.0, 1.0], [1.0]], [[0, 1]], [1.0]), "could not be read as an array"),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("graph", "match"), BAD_GRAPHS)
def test_bad_graphs_are_rejected(method, graph, match):
    with pytest.raises(ValueError, match=match):
        mrf.solve(*graph, method=method)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"method": "annealing"}, r"unknown MRF method 'annealing'; choose one of \['exact', "),
    ({"max_cycles": 0}, "max_cycles == 0, must be >= 1"),
    ({"init": [0, 2]}, r"init must lie in \[0, 1\]"),
    ({"init": [0]}, "init has 1 entries but the graph has 2 nodes"),
    ({"method": "icm", "callback": print}, r"'icm' makes no graph-cut moves.*'expansion'"),
    ({"method": "exact", "callback": print}, "'exact' makes no graph-cut moves"),
])
def test_bad_options_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mrf.solve(np.ones((2, 2)), [[0, 1]], [1.0], **kwargs)


@pytest.mark.parametrize(("max_cycles", "given"), [(2.5, "float"), (True, "bool")])
def test_max_cycles_of_the_wrong_type_is_a_type_error(max_cycles, given):
    with pytest.raises(TypeError, match=f"max_cycles must be an instance of int, not {given}"):
        mrf.solve(np.ones((2, 2)), [[0, 1]], [1.0], max_cycles=max_cycles)


def test_exact_refuses_large_graphs():
    with pytest.raises(ValueError, match=r"would enumerate 4\*\*11 .* use method='expansion'"):
        mrf.brute_force(np.zeros((11, 4)), np.empty((0, 2)), [])


def test_max_cycles_stops_early_and_warns(caplog):
    # a cascade: node k can follow to label 1 only after node k - 1 did (one per ICM round)
    unary = np.array([[5.0, 0.0]] + [[0.1, 0.0]] * 4)
    edges = np.stack([np.arange(4), np.arange(1, 5)], axis=1)
    weights, init = np.ones(4), np.zeros(5, dtype=int)
    with caplog.at_level(logging.WARNING, logger="mrf.solvers"):
        result = mrf.icm(unary, edges, weights, init=init, max_cycles=1)
    assert result.iterations == 1 and not result.converged
    assert result.labels.tolist() == [1, 0, 0, 0, 0]
    assert "stopped after max_cycles=1" in caplog.text
    full = mrf.icm(unary, edges, weights, init=init)
    assert full.converged and full.iterations == 5 and full.labels.tolist() == [1] * 5


def test_wrappers_equal_solve(path_graph):
    unary, edges, weights = path_graph
    for wrapper, method in [(mrf.alpha_expansion, "expansion"), (mrf.alpha_beta_swap, "swap"),
                            (mrf.icm, "icm"), (mrf.brute_force, "exact")]:
        np.testing.assert_array_equal(wrapper(unary, edges, weights).labels,
                                      mrf.solve(unary, edges, weights, method).labels)


def test_path_graph_optimum_by_hand(path_graph):
    unary, edges, weights = path_graph
    # all 0: data 0+1+0+1+0 = 2, no cut; best alternatives cost more (checked by brute force)
    assert mrf.brute_force(unary, edges, weights).labels.tolist() == [0, 0, 0, 0, 0]
    result = mrf.alpha_expansion(unary, edges, weights)
    assert result.labels.tolist() == [0, 0, 0, 0, 0] and result.energy == pytest.approx(2.0)
    assert result.history[0] == pytest.approx(2.8)


def test_expansion_escapes_where_icm_is_stuck():
    # a chain that prefers label 1 as a whole, while no single node gains by leaving 0
    n = 6
    unary = np.tile([0.0, -0.1], (n, 1))  # label 1 is better by 0.1 per node ...
    edges = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    weights = np.full(n - 1, 1.0)  # ... but leaving alone costs 1 (ends) or 2
    init = np.zeros(n, dtype=int)
    stuck = mrf.icm(unary, edges, weights, init=init)
    assert stuck.labels.tolist() == [0] * n and stuck.energy == 0.0
    best = mrf.alpha_expansion(unary, edges, weights, init=init)
    assert best.labels.tolist() == [1] * n
    assert best.energy == pytest.approx(-0.6)
    assert best.energy == pytest.approx(mrf.brute_force(unary, edges, weights).energy)


def test_locality_renumbering_changes_nothing(make_graph):
    rng = np.random.default_rng(5)
    unary, edges, weights = make_graph(rng, 60, 5, density=0.08)
    weights[::7] = 0.0  # dropped by the wrapper
    labels = unary.argmin(axis=1)
    start = mrf.energy(labels, unary, edges, weights)
    plain = expansion_cycles(unary, edges, weights, labels, start, 100, None)
    renumbered = reordered(expansion_cycles)(unary, edges, weights, labels, start, 100, None)
    np.testing.assert_array_equal(plain[0], renumbered[0])
    np.testing.assert_allclose(plain[1], renumbered[1])

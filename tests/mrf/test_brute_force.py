"""Solvers against the exact optimum on hundreds of random tiny graphs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import mrf
from mrf.expansion import ExpansionMoves
from mrf.swap import swap_move

N_GRAPHS = 300


@pytest.fixture(scope="module")
def tiny_graphs(make_graph):
    rng = np.random.default_rng(20240611)
    graphs = []
    for _ in range(N_GRAPHS):
        n_nodes, n_labels = int(rng.integers(1, 9)), int(rng.integers(1, 5))
        graphs.append(make_graph(rng, n_nodes, n_labels, density=rng.uniform(0.2, 0.9),
                                 weight_scale=rng.choice([0.3, 1.0, 3.0])))
    return graphs


def _all_labelings(n_nodes: int, n_labels: int) -> np.ndarray:
    return np.array(list(itertools.product(range(n_labels), repeat=n_nodes)), dtype=np.int64)


def test_exact_solver_matches_itertools_enumeration(tiny_graphs):
    for unary, edges, weights in tiny_graphs[:100]:
        states = _all_labelings(*unary.shape)
        energies = (unary[np.arange(unary.shape[0]), states].sum(axis=1)
                    + ((states[:, edges[:, 0]] != states[:, edges[:, 1]]) * weights).sum(axis=1))
        result = mrf.brute_force(unary, edges, weights)
        assert result.energy == pytest.approx(energies.min())
        assert mrf.energy(result.labels, unary, edges, weights) == pytest.approx(energies.min())


def test_expansion_within_factor_two_and_mostly_optimal(tiny_graphs):
    optimal = 0
    for unary, edges, weights in tiny_graphs:
        best = mrf.brute_force(unary, edges, weights).energy
        found = mrf.alpha_expansion(unary, edges, weights).energy
        assert best - 1e-9 <= found <= 2 * best + 1e-9
        optimal += found <= best + 1e-9
    fraction = optimal / len(tiny_graphs)
    print(f"expansion reached the optimum on {fraction:.1%} of {len(tiny_graphs)} graphs")
    assert fraction >= 0.9


@pytest.mark.parametrize("method", ["swap", "icm"])
def test_swap_and_icm_never_below_the_optimum(tiny_graphs, method):
    optimal = 0
    for unary, edges, weights in tiny_graphs:
        best = mrf.brute_force(unary, edges, weights).energy
        found = mrf.solve(unary, edges, weights, method).energy
        assert found >= best - 1e-9
        optimal += found <= best + 1e-9
    print(f"{method} reached the optimum on {optimal / len(tiny_graphs):.1%} of the graphs")


@pytest.mark.parametrize("method", ["expansion", "swap"])
def test_every_accepted_move_cut_plus_constant_is_its_energy(tiny_graphs, method):
    moves = []
    for unary, edges, weights in tiny_graphs[:150]:
        moves.clear()
        result = mrf.solve(unary, edges, weights, method, callback=moves.append)
        previous = result.history[0]
        for move in moves:
            value = mrf.energy(move.labels, unary, edges, weights)
            assert move.cut + move.constant == pytest.approx(value, abs=1e-9)
            assert value < previous  # only improving moves are accepted
            previous = value
        assert result.energy == pytest.approx(previous)


@pytest.mark.parametrize("weight_scale", [0.0, 0.1, 1.0, 5.0])
def test_expansion_move_is_the_best_expansion(make_graph, weight_scale):
    # oracle: enumerate every subset of nodes that switches to alpha; small weights force
    # most nodes before the max-flow (0: all of them), large ones leave them free
    rng = np.random.default_rng(7)
    forced = free = 0
    for _ in range(40):
        unary, edges, weights = make_graph(rng, int(rng.integers(2, 8)), 3,
                                           weight_scale=weight_scale)
        labels = rng.integers(0, 3, unary.shape[0])
        alpha = int(rng.integers(0, 3))
        moves = ExpansionMoves(unary, edges, weights)
        proposal, cut, constant = moves(labels, alpha)
        forced += int(((moves.state >= 0) & (labels != alpha)).sum())
        free += int((moves.state < 0).sum())
        switch = _all_labelings(unary.shape[0], 2).astype(bool)
        best = min(mrf.energy(np.where(s, alpha, labels), unary, edges, weights) for s in switch)
        assert set(np.unique(proposal[proposal != labels])) <= {alpha}
        assert mrf.energy(proposal, unary, edges, weights) == pytest.approx(best)
        assert cut + constant == pytest.approx(best)
    assert forced > 0 if weight_scale <= 1 else free > 0
    assert free == 0 if weight_scale == 0 else free > 0


def test_swap_move_is_the_best_swap(make_graph):
    rng = np.random.default_rng(8)
    for _ in range(40):
        unary, edges, weights = make_graph(rng, int(rng.integers(2, 8)), 3)
        labels = rng.integers(0, 3, unary.shape[0])
        alpha, beta = 0, 2
        proposal, cut, constant = swap_move(unary, edges, weights, labels, alpha, beta)
        active = np.flatnonzero((labels == alpha) | (labels == beta))
        best = np.inf
        for choice in _all_labelings(active.size, 2):
            candidate = labels.copy()
            candidate[active] = np.where(choice == 1, beta, alpha)
            best = min(best, mrf.energy(candidate, unary, edges, weights))
        assert np.array_equal(proposal[labels == 1], labels[labels == 1])
        assert mrf.energy(proposal, unary, edges, weights) == pytest.approx(best)
        assert cut + constant == pytest.approx(best)

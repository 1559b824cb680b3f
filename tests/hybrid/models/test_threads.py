"""The CPU ops' kernel threads: every part runs once, on the pool and the caller, and the
threaded ops give exactly what one thread and the brute-force definitions give."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

from hybrid.models import ops
from hybrid.models.ops import _threads
from tests.hybrid.models.test_ops import bf_ball, bf_fps, bf_knn, cloud


@pytest.fixture(params=[2, 3])
def threads(request):
    before = torch.get_num_threads()
    torch.set_num_threads(request.param)
    yield request.param
    torch.set_num_threads(before)


def test_run_parts_runs_each_part_once_on_its_own_thread(threads):
    edges = [0, 3, 5, 9][:threads + 1]
    seen: dict[int, tuple[int, int, int]] = {}
    barrier = threading.Barrier(threads, timeout=30)  # deadlocks unless concurrent

    def part(i: int, a: int, b: int) -> None:
        barrier.wait()
        seen[i] = (a, b, threading.get_ident())

    _threads.run_parts(part, edges)
    assert sorted(seen) == list(range(threads))
    assert [seen[i][:2] for i in range(threads)] == list(zip(edges[:-1], edges[1:], strict=True))
    assert len({ident for *_, ident in seen.values()}) == threads
    assert seen[0][2] == threading.get_ident()  # the caller runs the first part


@pytest.mark.parametrize("n_items", [0, 1, 2, 5])
def test_for_each_item_covers_every_item_once(threads, n_items):
    calls: list[int] = []
    lock = threading.Lock()

    def item(i: int) -> None:
        with lock:
            calls.append(i)

    _threads.for_each_item(n_items, item)
    assert sorted(calls) == list(range(n_items))


def test_a_failing_part_raises_in_the_caller(threads):
    def part(i: int, a: int, b: int) -> None:
        if i == 1:
            raise RuntimeError("part 1 failed")

    with pytest.raises(RuntimeError, match="part 1 failed"):
        _threads.run_parts(part, [0, 1, 2])


def test_threaded_cpu_ops_match_brute_force(threads):
    xyz = cloud(5, 40, seed=7)  # 5 clouds: the threads get unequal shares
    centers = cloud(5, 9, seed=8)
    fps = ops.farthest_point_sample(xyz, 12, start="random",
                                    generator=torch.Generator().manual_seed(2), backend="cpu")
    balls = ops.ball_query(xyz, centers, 0.3, 6, backend="cpu")
    near = ops.knn(xyz, centers, 3, backend="cpu")
    for b in range(5):
        points, middle = xyz[b].numpy(), centers[b].double().numpy()
        np.testing.assert_array_equal(fps[b].numpy(), bf_fps(points, 12, int(fps[b, 0])))
        np.testing.assert_array_equal(balls[b].numpy(), bf_ball(points, middle, 0.3, 6))
        np.testing.assert_array_equal(near[b].numpy(), bf_knn(points, middle, 3))
    assert len(set(fps[:, 0].tolist())) > 1  # the random starts differ between clouds

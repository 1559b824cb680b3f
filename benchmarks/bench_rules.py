"""Speed and memory of `rules`: mining (RuleMiner.fit) and scene correction.

Synthetic per-scene element counts: 15 element classes, 6 scene types, each scene type
with its own presence probabilities (seeded). Prints, per number of labeled scenes,
the fit time, scenes/s, the number of rules, the correction throughput and the peak RSS.

    python benchmarks/bench_rules.py [--sizes 1000 10000 100000] [--max-len 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import peak_rss_mb

from rules import RuleMiner

ELEMENTS = ("wall", "ceiling", "floor", "door", "beam", "board", "window", "bed", "chair",
            "table", "bookshelf", "pillow", "cushion", "sofa", "other")
SCENES = ("bedroom", "conference", "hospital", "office", "restaurant", "parlor")


def scene_counts(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Element point counts (n, 15) and scene labels (n,) of ``n`` random scenes."""
    rng = np.random.default_rng(seed)
    profile = rng.uniform(0.05, 1.0, size=(len(SCENES), len(ELEMENTS)))
    profile[:, :3] = 1.0  # wall, ceiling, floor everywhere
    labels = rng.integers(len(SCENES), size=n)
    present = rng.random((n, len(ELEMENTS))) < profile[labels]
    return present * rng.integers(20, 5000, size=present.shape), labels




def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--max-len", type=int, default=3)
    parser.add_argument("--corrections", type=int, default=2000)
    args = parser.parse_args()
    print(f"{'scenes':>8} {'fit s':>8} {'scenes/s':>10} {'rules':>6} "
          f"{'corrections/s':>14} {'peak RSS MiB':>13}")
    for n in args.sizes:
        counts, labels = scene_counts(n)
        start = time.perf_counter()
        miner = RuleMiner(min_support=0.02, min_confidence=0.3, max_len=args.max_len).fit(
            counts, labels, ELEMENTS, SCENES)
        fit_s = time.perf_counter() - start
        rng = np.random.default_rng(1)
        probs = rng.dirichlet(np.full(len(SCENES), 0.5), size=args.corrections)
        present = [miner.present_elements(counts[i % n]) for i in range(args.corrections)]
        start = time.perf_counter()
        for p, e in zip(probs, present, strict=True):  # one call per labeled cloud
            miner.correct(p, e, delta=0.2)
        corr_s = time.perf_counter() - start
        print(f"{n:>8} {fit_s:>8.3f} {n / fit_s:>10.0f} {len(miner.rules_):>6} "
              f"{args.corrections / corr_s:>14.0f} {peak_rss_mb():>13.1f}")


if __name__ == "__main__":
    main()

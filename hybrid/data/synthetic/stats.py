"""Measured content of the synthetic rooms: instances per class and point shares.

:func:`room_statistics` generates ``rooms`` rooms of each scene (the rooms of
``write_benchmark(seed=seed)``) and counts, per scene, the instances of every class in
the layouts, how often each class occurs, and the share of points per class in each
capture mode; :func:`statistics_tables` renders them as the Markdown tables of
``docs/synthetic.md`` (``hybrid synth --stats``, ``benchmarks/bench_synthetic.py
--stats``).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from tqdm.auto import tqdm

from hybrid.data.synthetic.benchmark import (
    CAPTURES,
    _check_count,
    _check_seed,
    _generate,
    _layout,
    check_room_params,
    room_seed,
)
from hybrid.data.taxonomy import DEFAULT_TAXONOMY

#: The classes counted as furniture and clutter in the shares.
FURNITURE = ("bed", "chair", "table", "bookshelf", "pillow", "cushion", "sofa", "other")


def room_statistics(rooms: int = 10, seed: int = 0, *, progress: bool = True,
                    **room_kwargs: object) -> dict:
    """Instance counts and point shares of ``rooms`` rooms per scene, in both captures.

    Parameters
    ----------
    rooms : int, default=10
        Rooms per scene (room ``k`` has seed ``room_seed(seed, scene, k)``).
    seed : int, default=0
    progress : bool, default=True
        tqdm bar over the rooms.
    **room_kwargs
        Knobs of :func:`~hybrid.data.synthetic.generate_room` (``capture`` is ignored:
        both modes are measured).

    Returns
    -------
    dict
        Per scene: ``instances`` (mean per room), ``instances_per_class`` (mean count per
        class), ``present`` (share of rooms whose layout has the class), and per capture
        mode ``share`` (mean share of points per class), ``furniture`` and ``ceiling``
        (mean shares) and ``seconds`` (mean generation time per room); plus ``params``.
    """
    rooms, seed = _check_count(rooms, "rooms"), _check_seed(seed)
    params = check_room_params(**room_kwargs)
    classes = DEFAULT_TAXONOMY.classes
    furniture = np.isin(np.arange(len(classes)), [classes.index(c) for c in FURNITURE])
    out: dict = {"params": {"rooms": rooms, "seed": seed, "points": params.points}}
    bar = tqdm(total=len(DEFAULT_TAXONOMY.scenes) * rooms * len(CAPTURES), desc="stats",
               unit="room", disable=not progress or None)
    with bar:
        for s, scene in enumerate(DEFAULT_TAXONOMY.scenes):
            counts = np.zeros((rooms, len(classes)))
            shares = {c: np.zeros((rooms, len(classes))) for c in CAPTURES}
            seconds = {c: 0.0 for c in CAPTURES}
            for k in range(1, rooms + 1):
                seed_k = room_seed(seed, s, k)
                labels = _layout(s, seed_k, params).instance_labels
                counts[k - 1] = np.bincount(labels, minlength=len(classes))
                for capture in CAPTURES:
                    started = time.perf_counter()
                    cloud = _generate(s, seed_k, k, replace(params, capture=capture))
                    seconds[capture] += time.perf_counter() - started
                    shares[capture][k - 1] = np.bincount(cloud.labels, minlength=len(classes))
                    shares[capture][k - 1] /= len(cloud)
                    bar.update()
            entry = {"instances": float(counts.sum(1).mean()),
                     "instances_per_class": dict(zip(classes, counts.mean(0).tolist(), strict=True)),
                     "present": dict(zip(classes, (counts > 0).mean(0).tolist(), strict=True))}
            for capture in CAPTURES:
                share = shares[capture]
                entry[capture] = {
                    "share": dict(zip(classes, share.mean(0).tolist(), strict=True)),
                    "furniture": float(share[:, furniture].sum(1).mean()),
                    "ceiling": float(share[:, classes.index("ceiling")].mean()),
                    "seconds": seconds[capture] / rooms}
            out[scene] = entry
    return out


def statistics_tables(stats: dict) -> str:
    """Markdown tables of :func:`room_statistics`: a summary, instances per class, and
    the share of points per class in each capture mode."""
    classes = DEFAULT_TAXONOMY.classes
    scenes = [s for s in DEFAULT_TAXONOMY.scenes if s in stats]
    p = stats["params"]
    lines = [f"{p['rooms']} rooms per scene (seed {p['seed']}), {p['points']:,} points per room.",
             "", "| scene | instances | furniture+clutter scanner | rgbd | ceiling scanner "
             "| rgbd | s/room scanner | rgbd |", "|---|---|---|---|---|---|---|---|"]
    for scene in scenes:
        e = stats[scene]
        lines.append(f"| {scene} | {e['instances']:.1f} | {e['scanner']['furniture']:.0%} | "
                     f"{e['rgbd']['furniture']:.0%} | {e['scanner']['ceiling']:.0%} | "
                     f"{e['rgbd']['ceiling']:.0%} | {e['scanner']['seconds']:.2f} | "
                     f"{e['rgbd']['seconds']:.2f} |")
    header = "| scene | " + " | ".join(classes) + " |"
    rule = "|---|" + "---|" * len(classes)
    lines += ["", "Instances per room (mean) and, in brackets, the share of rooms with the "
              "class:", "", header, rule]
    for scene in scenes:
        e = stats[scene]
        cells = [f"{e['instances_per_class'][c]:.1f} ({e['present'][c]:.0%})"
                 if e["present"][c] else "–" for c in classes]
        lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    for capture in CAPTURES:
        lines += ["", f"Share of points per class, {capture}:", "", header, rule]
        for scene in scenes:
            share = stats[scene][capture]["share"]
            cells = [f"{100 * share[c]:.1f}" if share[c] else "–" for c in classes]
            lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"

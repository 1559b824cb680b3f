"""Speed of the ScanNet loader: parsing a scene, a cold npz cache (parse + write) and the
warm cache.

For each size a synthetic scene in ScanNet's layout is written: a binary PLY mesh of
``n`` vertices and ``2n`` triangles (``x y z red green blue alpha``), one over-segment per
50 vertices, one object per 1000 vertices (20 over-segments each) and a ``<scene>.txt``
with a scene type and an axis alignment. Peak RSS is the process maximum so far, so it
only grows down the table.

Usage: ``python benchmarks/bench_scannet.py [--sizes 50000 200000 1000000]``
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from bench_io import peak_rss_mib, timed
from plyfile import PlyData, PlyElement

from hybrid.data.loaders import read_scannet_scene


def write_scene(folder: Path, n: int, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    name = "scene0000_00"
    scene = folder / name
    scene.mkdir(parents=True)
    vertex = np.zeros(n, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"),
                                ("green", "u1"), ("blue", "u1"), ("alpha", "u1")])
    for axis in "xyz":
        vertex[axis] = rng.uniform(0, 6, n)
    for channel in ("red", "green", "blue"):
        vertex[channel] = rng.integers(0, 256, n)
    faces = np.zeros(2 * n, dtype=[("vertex_indices", "i4", (3,))])
    faces["vertex_indices"] = rng.integers(0, n, (2 * n, 3))
    PlyData([PlyElement.describe(vertex, "vertex"), PlyElement.describe(faces, "face")]
            ).write(str(scene / f"{name}_vh_clean_2.ply"))
    segments = rng.integers(0, max(n // 50, 1), n)
    (scene / f"{name}_vh_clean_2.0.010000.segs.json").write_text(
        json.dumps({"segIndices": segments.tolist()}))
    groups = [{"objectId": k, "label": "chair", "segments": list(range(20 * k, 20 * k + 20))}
              for k in range(max(n // 1000, 1))]
    (scene / f"{name}.aggregation.json").write_text(json.dumps({"segGroups": groups}))
    (scene / f"{name}.txt").write_text(
        "axisAlignment = 0 -1 0 1 1 0 0 2 0 0 1 0 0 0 0 1\nsceneType = Office\n")
    return scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[50_000, 200_000, 1_000_000])
    args = parser.parse_args()
    print(f"{'what':<22} {'vertices':>9} {'seconds':>8} {'Mvert/s':>8} {'peak MiB':>9}")
    for n in args.sizes:
        folder = Path(tempfile.mkdtemp(prefix="bench_scannet_"))
        try:
            scene = write_scene(folder, n)
            cache = folder / "cache"
            for what, cache_dir in (("parse", None), ("parse + cache write", cache),
                                    ("warm cache", cache)):
                seconds, _ = timed(read_scannet_scene, scene, cache_dir=cache_dir)
                print(f"{what:<22} {n:>9} {seconds:8.3f} {n / seconds / 1e6:8.2f} "
                      f"{peak_rss_mib():9.0f}", flush=True)
        finally:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()

"""Speed of point-cloud I/O and of the S3DIS writer/reader (text parse and npz cache).

For each size a random labeled cloud (xyz, rgb, normals, labels, instances and an int
``segment`` extra) is written and read back in every format (PCD also LZF-compressed,
PLY also 1e7 m from zero, i.e. float64 coordinates and a local frame; E57 is written by
pye57 and read with colour and intensity); then it is written as an
S3DIS room (about 60 annotation files) and read back three ways: parsing the text, from
a cold npz cache (parse + cache write) and from the warm cache. ``np.savetxt`` +
``pd.read_csv`` of the same rows is the reference for the text path. Peak RSS is the
process maximum so far (``resource.getrusage``), so it only grows down the table.

Usage: ``python benchmarks/bench_io.py [--sizes 10000 100000 1000000]``
"""

from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from hybrid.data import LabeledCloud, read_cloud, write_cloud
from hybrid.data.io import format_rows
from hybrid.data.loaders import read_s3dis_room, write_s3dis_room

FORMATS = ((".ply", "bin"), (".ply", "ascii"), (".ply", "far"), (".pcd", "bin"),
           (".pcd", "ascii"), (".pcd", "lzf"), (".txt", "ascii"), (".npy", "bin"),
           (".npz", "bin"), (".las", "bin"), (".laz", "bin"))
FAR = np.array([1e7, 1e7, 0.0])  # a survey frame: float32 alone would keep 0.5 m steps


def write_e57(path: Path, cloud: LabeledCloud) -> None:
    import pye57

    e57 = pye57.E57(str(path), mode="w")
    data = {f"cartesian{c}": cloud.xyz[:, i].astype(np.float64) for i, c in enumerate("XYZ")}
    data.update({c: cloud.rgb[:, i] for i, c in enumerate(("colorRed", "colorGreen",
                                                           "colorBlue"))})
    data["intensity"] = np.linspace(0, 1, len(cloud))
    e57.write_scan_raw(data)
    e57.close()


def make_cloud(n: int, seed: int = 0) -> LabeledCloud:
    rng = np.random.default_rng(seed)
    return LabeledCloud(
        xyz=rng.uniform(0, 8, (n, 3)), rgb=rng.integers(0, 256, (n, 3)),
        normals=rng.normal(size=(n, 3)), labels=rng.integers(0, 15, n),
        instances=rng.integers(0, 4, n), scene=3,
    )


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(func, *args, **kwargs) -> tuple[float, object]:
    start = time.perf_counter()
    result = func(*args, **kwargs)
    return time.perf_counter() - start, result


def report(what: str, n: int, seconds: float, path: Path | None = None) -> None:
    size = f"{sum(p.stat().st_size for p in path.rglob('*') if p.is_file()) / 2**20:8.1f}" \
        if path is not None and path.is_dir() else (
            f"{path.stat().st_size / 2**20:8.1f}" if path is not None else "       -")
    print(f"{what:<28} {n:>9} {seconds:8.3f} {n / seconds / 1e6:8.2f} {size} "
          f"{peak_rss_mib():9.0f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    args = parser.parse_args()
    format_rows(np.zeros((1, 6)), [3, 3, 3, 0, 0, 0])  # compile the numba kernels first
    print(f"{'operation':<28} {'points':>9} {'seconds':>8} {'Mpts/s':>8} {'MiB':>8} "
          f"{'peakRSS':>9}")
    work = Path(tempfile.mkdtemp(prefix="bench_io_"))
    try:
        for n in args.sizes:
            cloud = make_cloud(n)
            extra = {"segment": np.arange(n) // 50}
            far = LabeledCloud(cloud.xyz.astype(np.float64) + FAR, rgb=cloud.rgb,
                               normals=cloud.normals, labels=cloud.labels)
            for ext, kind in FORMATS:
                path = work / f"c{ext}"
                seconds, _ = timed(write_cloud, path, far if kind == "far" else cloud,
                                   extra=None if ext in (".txt", ".npy") else extra,
                                   binary=kind != "ascii", compress=kind == "lzf")
                report(f"write {ext} {kind}", n, seconds, path)
                seconds, _ = timed(read_cloud, path)
                report(f"read  {ext} {kind}", n, seconds, path)
                path.unlink()
            path = work / "c.e57"
            seconds, _ = timed(write_e57, path, cloud)
            report("write .e57 (pye57)", n, seconds, path)
            seconds, _ = timed(read_cloud, path)
            report("read  .e57", n, seconds, path)
            path.unlink()
            room = work / "Area_1" / "office_1"
            seconds, _ = timed(write_s3dis_room, room, cloud)
            report("write_s3dis_room", n, seconds, room)
            seconds, _ = timed(read_s3dis_room, room)
            report("read_s3dis_room (text)", n, seconds)
            cache = work / "cache"
            seconds, _ = timed(read_s3dis_room, room, cache_dir=cache)
            report("read_s3dis_room (cold)", n, seconds)
            seconds, _ = timed(read_s3dis_room, room, cache_dir=cache)
            report("read_s3dis_room (cached)", n, seconds)
            rows = np.column_stack([cloud.xyz, cloud.rgb])
            seconds, _ = timed(np.savetxt, work / "ref.txt", rows, fmt="%.3f %.3f %.3f %d %d %d")
            report("reference np.savetxt", n, seconds, work / "ref.txt")
            shutil.rmtree(work / "Area_1")
            shutil.rmtree(cache)
    finally:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()

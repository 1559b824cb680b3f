"""Does a finer or coarser oversegmentation let the segment MRF help? (docs/pipeline.md)

For the first LIMIT val rooms of each data set: one inference with the bundled model and
its calibration's class temperature (no class biases), then, per region-growing variant,
the segments' majority-label ceiling, the segment argmax and the segment MRF over a grid
of lambda x eta x edge weighting x unary scaling, pooled mIoU over the rooms. Prints one
line per variant and writes the whole grid as JSON.

    python scripts/segment_granularity.py --data out/synth0 out/synth1_rgbd --limit 30 \\
        --out out/segment_granularity.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

import mrf
import segmentation
from hybrid.calibration import apply_temperature
from hybrid.engine.dataset import load_split
from hybrid.metrics import confusion_matrix, segmentation_scores
from hybrid.pipeline import HybridLabeler
from hybrid.pipeline.labeler import segment_unary, segment_weights

#: Region-growing overrides of the pipeline's preset, by name.
VARIANTS = {
    "default": {},
    "min_size 10": {"min_size": 10},
    "theta 4": {"theta_deg": 4.0},
    "colour 15": {"color_threshold": 15.0},
    "no colour merging": {"merge_color_threshold": 0.0},
    "all four": {"theta_deg": 4.0, "color_threshold": 15.0, "min_size": 10,
                 "merge_color_threshold": 0.0},
    "coarse": {"theta_deg": 10.0, "min_size": 60},
}
KEY_NAMES = ("unary_scale", "edge_weights", "eta", "lam")
LAMS = (0.0, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
GRID = [key for key in itertools.product(("mean", "size"), ("uniform", "contrast"), (0.0, 0.8),
                                         LAMS)
        if key[3] > 0 or key[:3] == ("mean", "uniform", 0.0)]   # one lambda = 0 entry


def score_variant(rooms, probs, base: dict, overrides: dict, floor: float) -> dict:
    n = rooms[0].taxonomy.n_classes
    confusion = {key: np.zeros((n, n), np.int64) for key in GRID}
    ceiling = np.zeros((n, n), np.int64)
    segments = []
    for room, room_probs in zip(rooms, probs, strict=True):
        params = dict(base, **overrides)
        params["use_color"] = params["use_color"] and room.has_colors
        seg = segmentation.RegionGrowing(**params).fit(
            room.xyz, room.rgb if params["use_color"] else None).segmentation_
        segments.append(seg.n_segments)
        ids = seg.point_segment
        inside = ids >= 0
        argmax = room_probs.argmax(axis=1)
        labeled = inside & (room.labels >= 0)
        hist = np.bincount(ids[labeled] * n + room.labels[labeled],
                           minlength=seg.n_segments * n).reshape(seg.n_segments, n)
        majority = np.where(inside, hist.argmax(axis=1)[np.maximum(ids, 0)], argmax)
        ceiling += confusion_matrix(room.labels, majority, n)
        unaries = {u: segment_unary(room_probs, seg, floor, u) for u in ("mean", "size")}
        for key in GRID:
            scale, weights, eta, lam = key
            node = mrf.solve(unaries[scale], seg.edges, segment_weights(seg, lam, eta, weights),
                             "expansion").labels
            labels = np.where(inside, node[np.maximum(ids, 0)], argmax)
            confusion[key] += confusion_matrix(room.labels, labels, n)
    miou = {key: segmentation_scores(m).miou for key, m in confusion.items()}
    best_mrf = max((key for key in GRID if key[3] > 0), key=miou.get)
    return {"segments_per_room": float(np.mean(segments)),
            "ceiling_miou": segmentation_scores(ceiling).miou,
            "segment_argmax_miou": miou[GRID[0]], "best_mrf_miou": miou[best_mrf],
            "best_mrf": dict(zip(KEY_NAMES, best_mrf, strict=True)),
            "grid": [dict(zip(KEY_NAMES, key, strict=True), miou=m) for key, m in miou.items()]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", nargs="+", required=True, help="data set roots")
    parser.add_argument("--split", default="val")
    parser.add_argument("--limit", type=int, default=30, help="rooms per data set")
    parser.add_argument("--out", type=Path, help="JSON with every grid point")
    args = parser.parse_args()
    labeler = HybridLabeler.from_files()
    cal = labeler.config.calibration
    # temperatures only: the study is about the segmentation and the pairwise term
    labeler.config = replace(labeler.config, calibration=replace(
        cal, segment_class_bias=None, point_class_bias=None))
    rooms = [room for root in args.data for room in load_split(root, args.split)[:args.limit]]
    probs = [apply_temperature(labeler.prepare(room).point_probs, cal.class_temperature)
             for room in rooms]
    base = labeler.config.region_growing_params()
    results = {}
    for name, overrides in VARIANTS.items():
        r = results[name] = score_variant(rooms, probs, base, overrides, labeler.config.mrf.floor)
        print(f"{name:>18}: {r['segments_per_room']:5.0f} segments, ceiling "
              f"{r['ceiling_miou']:.4f}, segment argmax {r['segment_argmax_miou']:.4f}, best "
              f"MRF {r['best_mrf_miou']:.4f} ({r['best_mrf']})", flush=True)
    if args.out:
        args.out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()

"""`hybrid demo`: label a synthetic room with the bundled model and rules."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hybrid.cli.pipeline_options import add_pipeline_options, pipeline_config
from hybrid.cli.progress import StageBar
from hybrid.data.taxonomy import DEFAULT_TAXONOMY

#: What the demo's progress line shows, in order.
DEMO_STAGES = ("generating", "inference", "segmentation", "labeling", "writing")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo", help="label a synthetic room with the bundled model (the README's main job)",
        description="Generate a synthetic room of a scene type, label it with the bundled "
        "model and rules, print the predicted and corrected scene and the per-class IoU "
        "against the generator's truth, and write every output (labeled PLY, JSON report, "
        "PNG views, HTML report) to --out.")
    parser.add_argument("--scene", choices=DEFAULT_TAXONOMY.scenes, default="office",
                        help="scene type of the room (default office)")
    parser.add_argument("--seed", type=int, default=7, help="room seed (default 7)")
    parser.add_argument("--points", type=int, default=200_000,
                        help="points in the room (default 200000)")
    parser.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    add_pipeline_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybrid.data.io import write_cloud
    from hybrid.data.synthetic import generate_room
    from hybrid.fileio import check_output_dir
    from hybrid.pipeline import HybridLabeler
    from hybrid.report.outputs import write_outputs

    check_output_dir(args.out)  # a file, or a path under one, is refused before any work
    config = pipeline_config(args)
    labeler = HybridLabeler.from_files(args.model, args.rules, config=config)
    print(f"generating a synthetic {args.scene} (seed {args.seed}, {args.points} points)...")
    out = Path(args.out)
    with StageBar(f"{args.scene} {args.seed}", DEMO_STAGES) as stage:
        cloud = generate_room(args.scene, args.seed, index=args.seed, points=args.points)
        result = labeler.label(cloud, on_stage=stage)
        stage("writing")
        input_path = out / f"{cloud.name}.input.ply"
        paths = write_outputs(out, cloud, result, source=input_path, html=True)
        paths["input"] = write_cloud(input_path, cloud)
    report = result.to_report(cloud, str(input_path))
    scene = report["scene"]
    print(f"true scene: {cloud.scene_name}")
    print(f"model scene: {scene['predicted']}  (p = {scene['probabilities'][scene['predicted']]:.3f})")
    print(f"final scene: {scene['corrected']}  {'(changed by rules)' if scene['changed'] else ''}")
    print(f"  {scene['explanation']}")
    m = report["metrics"]
    print(f"point labels ({config.mode}): oAcc {m['oacc']:.3f}  mAcc {m['macc']:.3f}  "
          f"mIoU {m['miou']:.3f}")
    present = np.bincount(cloud.labels[cloud.labels >= 0], minlength=len(m["class_names"])) > 0
    for name, is_present in zip(m["class_names"], present, strict=True):
        if is_present:
            print(f"  {name:<10} IoU {m['iou'][name]:.3f}")
    print(f"segments: {report['segments']['count']}, MRF energy "
          f"{report['mrf']['initial_energy']:.1f} -> {report['mrf']['final_energy']:.1f}"
          if report["mrf"] else f"segments: {report['segments']['count']}")
    print(f"time: {report['timings']['total']:.1f} s")
    print(f"outputs in {out}/: " + ", ".join(sorted(p.name for p in paths.values())))
    return 0

"""`hybrid segment`: region-growing oversegmentation of a point-cloud file ([DetSMRF],
Algorithm 1; the `segmentation` package).

Writes the cloud with a ``segment`` field (-1 = removed by the sparse filter) and a
colour per segment, and prints the segment count, the stage timings and, when the input
has labels, the achievable segmentation accuracy (ASA).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

from hybrid.data.formats import SUPPORTED_EXTENSIONS
from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_file
from hybrid.report.colors import segment_colors

#: (auto, paper) value of every parameter, spelled out so that `hybrid --help` need not
#: import numba; tests/segmentation/test_cli.py checks them against segmentation.PRESETS.
PRESET_VALUES = {
    "k": (15, 30), "theta_deg": (7.0, 7.0), "color_threshold": (30.0, 30.0),
    "curvature_threshold": (0.05, 0.05), "min_size": (30, 30),
    "merge_color_threshold": (10.0, 10.0), "merge_theta_deg": (15.0, None),
    "sparse_k": (4, 40), "sparse_radius": (None, 0.01), "voxel_size": (None, 0.0),
}


def _shown(name: str, value: float | None) -> str:
    if value is None:
        return {"sparse_radius": "from the point spacing",
                "voxel_size": "thins clouds over 1.5M points"}.get(name, "off")
    return "off" if name == "voxel_size" and value == 0 else f"{value:g}"


def _default(name: str) -> str:
    auto, paper = (_shown(name, value) for value in PRESET_VALUES[name])
    return auto if auto == paper else f"auto: {auto}, paper: {paper}"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "segment", help="oversegment a point cloud by region growing",
        description="Oversegment IN by normal- and colour-based region growing ([DetSMRF], "
        "Algorithm 1): sparse-point filter, normals and curvature, curvature-ordered growing, "
        "colour and small-region merging. Writes OUT with a 'segment' field and one colour "
        "per segment; prints segment count, stage timings and, if IN has labels, the ASA. "
        "Unset parameters come from --preset: 'auto' (density-aware sparse filter) or "
        "'paper' (40 neighbours within 1 cm, for dense RGB-D fusion only).",
        epilog="example: hybrid segment room.ply --out room_segments.ply --theta 10")
    parser.add_argument("input", type=Path, metavar="IN",
                        help=f"point cloud ({' '.join(SUPPORTED_EXTENSIONS)})")
    parser.add_argument("--out", required=True, type=Path, metavar="OUT",
                        help="output cloud; the format follows the extension (e.g. .ply)")
    parser.add_argument("--preset", choices=("auto", "paper"), default="auto",
                        help="source of unset parameters (default: auto)")
    parser.add_argument("--k", type=int,
                        help=f"neighbours per point, itself included ({_default('k')})")
    parser.add_argument("--theta", type=float, dest="theta_deg", metavar="DEG",
                        help="normal-angle threshold in degrees, sign ignored "
                        f"({_default('theta_deg')})")
    parser.add_argument("--color-threshold", type=float, metavar="D",
                        help="RGB 0-255 distance to the current seed "
                        f"({_default('color_threshold')})")
    parser.add_argument("--curvature-threshold", type=float, metavar="C",
                        help="joined points below this curvature become seeds "
                        f"({_default('curvature_threshold')})")
    parser.add_argument("--min-size", type=int, metavar="Q",
                        help="smaller regions merge into their closest neighbour "
                        f"({_default('min_size')})")
    parser.add_argument("--merge-color-threshold", type=float, metavar="D",
                        help="adjacent regions with closer mean colours merge "
                        f"({_default('merge_color_threshold')})")
    parser.add_argument("--merge-theta", type=float, dest="merge_theta_deg", metavar="DEG",
                        help="colour merging also needs mean normals within DEG "
                        f"({_default('merge_theta_deg')})")
    parser.add_argument("--sparse-k", type=int, metavar="N",
                        help="remove points with fewer neighbours within --sparse-radius "
                        f"({_default('sparse_k')}; 0 keeps all)")
    parser.add_argument("--sparse-radius", type=float, metavar="R",
                        help=f"sparse-filter radius in metres ({_default('sparse_radius')})")
    parser.add_argument("--voxel-size", type=float, metavar="V",
                        help="segment one point per grid cell of V metres, every point taking "
                        f"its cell's segment ({_default('voxel_size')}; 0 turns it off)")
    parser.add_argument("--no-color", action="store_true",
                        help="grow on normals only (needed when IN has no colours)")
    parser.add_argument("--file-normals", action="store_true",
                        help="use the normals stored in IN instead of estimating them")
    parser.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    parser.set_defaults(func=_run)


class _StageBar(logging.Handler):
    """Advance a progress bar on every stage record of the region-growing logger."""

    def __init__(self, bar: tqdm) -> None:
        super().__init__(logging.INFO)
        self.bar = bar

    def emit(self, record: logging.LogRecord) -> None:
        self.bar.set_postfix_str(record.getMessage().split(":")[0])
        self.bar.update()


@contextmanager
def _stage_progress(bar: tqdm) -> Iterator[None]:
    # RegionGrowing logs one INFO record per stage; show them as bar steps, and print
    # them as log lines only when --verbose asked for INFO logs
    logger = logging.getLogger("segmentation.region_growing")
    saved = logger.level, logger.propagate
    handler = _StageBar(bar)
    logger.addHandler(handler)
    if logging.getLogger().getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)
        logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.level, logger.propagate = saved


def _run(args: argparse.Namespace) -> int:
    from hybrid.data.cloud import LabeledCloud
    from hybrid.data.io import read_cloud, write_cloud
    from segmentation import RegionGrowing, achievable_segmentation_accuracy

    check_input_file(args.input, "input cloud")
    check_output_file(args.out, [args.input], overwrite=args.overwrite)
    estimator = RegionGrowing(preset=args.preset, use_color=not args.no_color,
                              **{name: getattr(args, name) for name in PRESET_VALUES})
    with tqdm(total=8, desc=f"segment {args.input.name}", unit="stage", disable=None) as bar:
        bar.set_postfix_str("read")
        cloud = read_cloud(args.input)
        bar.update()
        reason = cloud.degeneracy()
        if reason:
            logging.getLogger(__name__).warning("%s: %s", args.input, reason)
        if not args.no_color and cloud.rgb is None:
            raise InputError(f"{args.input} has no colours; pass --no-color to grow on "
                             "normals only")
        if args.file_normals and cloud.normals is None:
            raise InputError(f"{args.input} has no normals; drop --file-normals to "
                             "estimate them")
        with _stage_progress(bar):
            estimator.fit(cloud.xyz, cloud.rgb, cloud.normals if args.file_normals else None)
        seg = estimator.segmentation_
        bar.set_postfix_str("write")
        out = LabeledCloud(cloud.xyz, rgb=segment_colors(seg.point_segment), name=cloud.name,
                           origin=cloud.origin)
        write_cloud(args.out, out, extra={"segment": seg.point_segment}, template=args.input)
        bar.update()

    removed = int((~seg.assigned).sum())
    params = estimator.params_
    sparse = (f"fewer than {params['sparse_k']} neighbours within "
              f"{params['sparse_radius']:.4g} m" if params["sparse_k"] else "filter off")
    thinned = (f"; thinned on a {params['voxel_size']:.4g} m grid" if params["voxel_size"]
               else "")
    print(f"{cloud.name}: {len(cloud)} points -> {seg.n_segments} segments, "
          f"{len(seg.edges)} adjacencies; {removed} points removed as sparse ({sparse}; "
          f"preset {args.preset}{thinned})")
    print("timings: " + ", ".join(f"{stage} {sec:.2f} s"
                                  for stage, sec in estimator.timings_.items()))
    if cloud.has_labels:
        asa = achievable_segmentation_accuracy(seg.point_segment, cloud.labels)
        print(f"ASA {asa:.4f} (labelled points in a segment)")
    print(f"wrote {args.out}")
    return 0

"""`hybrid label`: label point-cloud files with the hybrid pipeline."""

from __future__ import annotations

import argparse
import glob
import logging
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from hybrid.cli.pipeline_options import add_pipeline_options, check_pipeline_files, pipeline_config
from hybrid.cli.progress import StageBar
from hybrid.data.formats import SUPPORTED_EXTENSIONS
from hybrid.errors import HybridError, InputError, first_line
from hybrid.fileio import check_output_dir
from hybrid.pipeline import PipelineConfig
from hybrid.report.outputs import (  # light: the writers load on use
    CLOUD_FORMATS,
    is_labeled_output,
    output_names,
    output_stem,
    unique_stems,
)

if TYPE_CHECKING:  # the labeler loads torch; `hybrid --help` should not
    from hybrid.data.cloud import LabeledCloud
    from hybrid.pipeline import HybridLabeler, RegionGrowingJob

logger = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "label", help="label point clouds (class per point + scene)",
        description="Label indoor point clouds: for each input write a labeled cloud "
        "(label, segment, class colour), a JSON report, PNG views and (with --html) an "
        "HTML report into --out. Inputs carrying ground-truth labels get accuracy figures. "
        "Folders and globs skip the labeled clouds this command writes (*.labeled.*); "
        "inputs of the same name get numbered outputs (room, room-2, ...); an output that "
        "would replace an input is refused before any work.")
    parser.add_argument("inputs", nargs="+", metavar="IN",
                        help="files, folders (their point-cloud files) or glob patterns; "
                             f"formats {', '.join(SUPPORTED_EXTENSIONS)}")
    parser.add_argument("--out", default="out/label", help="output folder (default out/label)")
    parser.add_argument("--format", choices=CLOUD_FORMATS, default="ply",
                        help="labeled cloud format (default ply)")
    parser.add_argument("--html", action="store_true", help="also write a self-contained HTML report")
    parser.add_argument("--no-png", action="store_true", help="skip the PNG views")
    parser.add_argument("--jobs", type=int, default=1,
                        help="label files in this many parallel processes (default 1)")
    add_pipeline_options(parser)
    parser.set_defaults(func=run)


def expand_inputs(patterns: list[str]) -> list[Path]:
    """Files named, point-cloud files inside folders named, and glob matches, in order
    and without repeats; a pattern that matches nothing is an error. Folders and globs
    leave out the labeled clouds `hybrid label` writes, so labeling a folder into
    itself does not read its earlier outputs."""
    found: list[Path] = []
    for pattern in patterns:
        path = Path(pattern)
        if path.is_dir():
            matches = sorted(p for p in path.iterdir()
                             if p.is_file() and "".join(p.suffixes[-1:]).lower() in SUPPORTED_EXTENSIONS)
        elif path.exists():
            matches = [path]
        else:
            matches = [Path(p) for p in sorted(glob.glob(pattern, recursive=True))]
        if not path.is_file():
            matches = [m for m in matches if not is_labeled_output(m)]
        if not matches:
            raise InputError(f"no input matches {pattern!r} (a file, a folder of "
                             f"{'/'.join(SUPPORTED_EXTENSIONS)} files, or a glob)")
        found += [m for m in matches if m not in found]
    return found


#: What a file's progress bar shows, in order.
FILE_STAGES = ("reading", "inference", "segmentation", "labeling", "writing")


@dataclass
class ReadInput:
    """One input read, and with a config its region growing started (a thread).

    ``error`` holds what reading raised, so that an input read before the model loads
    is reported when its turn comes.
    """

    cloud: LabeledCloud | None = None
    read_seconds: float = 0.0
    region_growing: RegionGrowingJob | None = None
    error: Exception | None = None

    @classmethod
    def read(cls, path: Path, config: PipelineConfig | None = None) -> ReadInput:
        """Read ``path``; with ``config``, also start its region growing under it."""
        from hybrid.data.io import read_cloud
        from hybrid.pipeline import RegionGrowingJob

        clock = time.perf_counter()
        try:
            cloud = read_cloud(path)
        except (HybridError, ValueError, OSError) as exc:
            return cls(error=exc)
        seconds = time.perf_counter() - clock
        return cls(cloud, seconds, None if config is None else RegionGrowingJob(cloud, config))


def label_file(labeler: HybridLabeler, path: Path, out_dir: Path, cloud_format: str,
               png: bool, html: bool, stem: str | None = None,
               head_start: ReadInput | None = None) -> dict:
    """Read, label and write one input (outputs named ``stem.*``); returns its report,
    whose timings add ``read`` and ``write`` seconds to the pipeline's stages. A
    progress bar (on a terminal) names the stage under way. ``head_start``: the input
    read earlier, its regions perhaps being grown (:meth:`ReadInput.read`)."""
    from hybrid.report.outputs import write_outputs

    with StageBar(path.name, FILE_STAGES) as stage:
        stage("reading")
        read = head_start or ReadInput.read(path)
        if read.error is not None:
            raise read.error
        cloud = read.cloud
        reason = cloud.degeneracy()
        if reason:
            logger.warning("%s: %s; the labels will be meaningless", path, reason)
        result = labeler.label(cloud, on_stage=stage, region_growing=read.region_growing)
        report = result.to_report(cloud, os.fspath(path))
        report["timings"]["read"] = read.read_seconds
        stage("writing")
        write_outputs(out_dir, cloud, result, source=path, cloud_format=cloud_format, png=png,
                      html=html, report=report, stem=stem)
    return report


def plan_outputs(inputs: list[Path], out_dir: Path, cloud_format: str, png: bool,
                 html: bool) -> list[str]:
    """One distinct output stem per input; refuses (before any work) outputs that would
    replace an input, and says which inputs got a numbered stem."""
    stems = unique_stems(inputs)
    sources = {p.resolve(): p for p in inputs}
    for path, stem in zip(inputs, stems, strict=True):
        for name in output_names(stem, cloud_format, png, html):
            clash = sources.get((out_dir / name).resolve())
            if clash is not None:
                raise InputError(f"{clash}: labeling {path} into {out_dir} would replace this "
                                 "input with its output; choose another --out")
        if stem != output_stem(path):
            tqdm.write(f"note: outputs of {path} are named {stem}.* (another input has "
                       "the same name)")
    return stems


def summary_line(path: Path, report: dict) -> str:
    scene = report["scene"]
    text = f"{path.name}: {report['input']['points']} points"
    if scene:
        text += f", scene {scene['predicted']}"
        if scene["changed"]:
            text += f" -> {scene['corrected']} (rules)"
    if report["metrics"]:
        m = report["metrics"]
        text += f", oAcc {m['oacc']:.3f} mIoU {m['miou']:.3f}"
    return text


_WORKER: HybridLabeler | None = None


def _init_worker(model: str | None, rules: str | None, config: PipelineConfig) -> None:
    global _WORKER
    import torch

    from hybrid.pipeline import HybridLabeler

    torch.set_num_threads(1)  # one core per process
    os.environ["TQDM_DISABLE"] = "1"  # the parent's bar counts the files; no bars per worker
    _WORKER = HybridLabeler.from_files(model, rules, config=config)


def _work(path: Path, stem: str, out_dir: Path, cloud_format: str, png: bool,
          html: bool) -> dict:
    return label_file(_WORKER, path, out_dir, cloud_format, png, html, stem)


def run(args: argparse.Namespace) -> int:
    from hybrid.pipeline import HybridLabeler

    # everything that can be wrong with the command is refused before the model loads
    config = pipeline_config(args)
    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    check_pipeline_files(args, config)
    inputs = expand_inputs(args.inputs)
    out_dir = check_output_dir(args.out)
    stems = plan_outputs(inputs, out_dir, args.format, not args.no_png, args.html)
    options = (out_dir, args.format, not args.no_png, args.html)
    failures = 0

    def report_failure(path: Path, exc: Exception) -> None:
        nonlocal failures
        failures += 1
        message = first_line(exc)
        # most messages name the file already
        where = "" if str(path) in message else f"{path}: "
        print(f"hybrid label: error: {where}{message}", file=sys.stderr)

    bar = tqdm(total=len(inputs), desc="labeling", unit="file", disable=None)
    if args.jobs == 1 or len(inputs) == 1:
        # the first input's region growing runs while torch and the model load
        head_start = ReadInput.read(inputs[0], config) if config.concurrent_stages else None
        labeler = HybridLabeler.from_files(args.model, args.rules, config=config)
        for i, (path, stem) in enumerate(zip(inputs, stems, strict=True)):
            try:
                report = label_file(labeler, path, *options, stem,
                                    head_start=head_start if i == 0 else None)
                tqdm.write(summary_line(path, report))
            except (HybridError, ValueError, OSError) as exc:
                report_failure(path, exc)
            bar.update()
    else:
        # load the model once up front so a bad checkpoint fails once, not per worker
        HybridLabeler.from_files(args.model, args.rules, config=config)
        with ProcessPoolExecutor(args.jobs, initializer=_init_worker,
                                 initargs=(args.model, args.rules, config)) as pool:
            futures = {pool.submit(_work, path, stem, *options): path
                       for path, stem in zip(inputs, stems, strict=True)}
            try:
                for future in as_completed(futures):
                    try:
                        tqdm.write(summary_line(futures[future], future.result()))
                    except (HybridError, ValueError, OSError) as exc:
                        report_failure(futures[future], exc)
                    bar.update()
            except KeyboardInterrupt:  # Ctrl-C or SIGTERM: files not started never start
                pool.shutdown(wait=True, cancel_futures=True)
                raise
    bar.close()
    print(f"labeled {len(inputs) - failures} of {len(inputs)} input(s) into {out_dir}")
    return 1 if failures else 0

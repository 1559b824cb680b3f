"""`hybrid study`: [Dual-task]'s comparisons and [DetSMRF]'s Table 2 as runnable studies
(:mod:`hybrid.studies`)."""

from __future__ import annotations

import argparse
from pathlib import Path

_EPILOG = """\
examples:
  hybrid study --list
  hybrid study scene rules --out studies
      two studies on a small generated set with the small budget (cells are shared
      and cached in studies/cells; rerun to resume)
  hybrid study all --out studies_gpu --budget paper
      every study with the paper's setup (4096 points, batch 24, 50 epochs), for a GPU
  hybrid study loss --out s --set epochs=5 --set rooms=4 --data data/synth

Each study writes STUDY.json and STUDY.md into --out: the measured figures beside the
paper's, the budget, the data and the code version. docs/studies.md has the list, the
budgets and their cost.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from hybrid.studies.budget import BUDGETS

    parser = subparsers.add_parser(
        "study", help="reproduce the papers' comparisons as cached, restartable studies",
        description="Train and score the cells of [Dual-task]'s comparisons (dual- vs "
        "single-task models, point- vs scene-based loading, storage strategies, rules on/off, "
        "loss variants, consistent element categories) and [DetSMRF]'s four labelings on "
        "the test split, and write each study's table with the paper's figures beside the "
        "measured ones.", epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="*", metavar="STUDY",
                        help="studies to run (see --list), or all")
    parser.add_argument("--out", type=Path, help="output folder: tables, cells, generated data")
    parser.add_argument("--data", type=Path, metavar="DIR",
                        help="data set with train, val and test splits (S3DIS layout with "
                        "splits.json, ScanNet, ...); default: a synthetic set generated from "
                        "the budget into OUT/data")
    parser.add_argument("--budget", default="small", choices=tuple(BUDGETS),
                        help="named budget (default small: every study in under 2 h on 2 CPU "
                        "cores; paper: the paper's training setup, for a GPU)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a budget field: epochs, n_points, batch_size, rooms, "
                        "points, samples_per_room, votes, data_seed, seed, device "
                        "(repeatable)")
    parser.add_argument("--overwrite", action="store_true",
                        help="retrain and re-evaluate the cells of these studies")
    parser.add_argument("--list", action="store_true", help="list the studies and exit")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from hybrid.errors import InputError
    from hybrid.fileio import check_output_dir
    from hybrid.studies import STUDIES, get_budget, get_studies, run_studies, to_markdown

    if args.list:
        for study in STUDIES.values():
            print(f"{study.name:<14}{study.source:<26}{study.title}")
        return 0
    studies = get_studies(args.studies)  # an unknown name fails before any work
    if args.out is None:
        raise InputError("--out is required: the folder for the tables and the cell cache")
    budget = get_budget(args.budget, args.overrides)
    # refused before the synthetic data set is generated and the first cell trains
    from hybrid.engine.distributed import resolve_device

    check_output_dir(args.out)
    resolve_device(budget.device)
    tables = run_studies([s.name for s in studies], args.out, budget=budget, data=args.data,
                         progress=not args.quiet)
    for name, table in tables.items():
        print(f"{name}: {table['source']} -> {args.out / name}.md")
        # the table itself, measured (paper) in percent
        print("\n".join(line for line in to_markdown(table).splitlines()
                        if line.startswith("|")))
    return 0

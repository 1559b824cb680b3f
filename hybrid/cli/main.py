"""Entry point of the ``hybrid`` command.

Every subcommand lives in its own module of :mod:`hybrid.cli` (listed in ``COMMANDS``).
User errors (bad files, impossible parameters, mismatched checkpoints) end as one line
on stderr and exit status 1; ``--debug`` shows the traceback instead.

The command runs with ``OMP_WAIT_POLICY=PASSIVE`` unless the environment says otherwise
(set in :mod:`hybrid.cli`, which loads first).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import warnings

from hybrid import __version__
from hybrid.errors import HybridError

#: Subcommand modules of hybrid.cli, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "demo",
    "label",
    "ablate",
    "study",
    "synth",
    "segment",
    "mrf",
    "rules",
    "train",
    "evaluate",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybrid",
        description="Label indoor point clouds: dual-task PointNet++ + region growing + "
        "segment MRF (graph cuts) + scene-element rules.",
    )
    parser.add_argument("--version", action="version", version=f"hybrid {__version__}")
    parser.add_argument("--verbose", action="store_true", help="log what each stage does")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    parser.add_argument("--quiet", action="store_true", help="no progress bars or info logs")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"hybrid.cli.{name}").add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    # numba probes an old system TBB and warns before falling back to OpenMP: noise here
    warnings.filterwarnings("ignore", message="The TBB threading layer requires")
    if args.quiet:
        import os

        os.environ["TQDM_DISABLE"] = "1"  # tqdm reads it for every new bar
    try:
        return int(args.func(args) or 0)
    except (HybridError, ValueError, OSError) as exc:
        if args.debug:
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"hybrid {args.command}: error: {message}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"hybrid {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

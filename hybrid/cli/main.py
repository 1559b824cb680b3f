"""Entry point of the ``hybrid`` command.

Every subcommand lives in its own module of :mod:`hybrid.cli` (listed in ``COMMANDS``).
User errors (bad files, impossible parameters, mismatched checkpoints) end as one line
on stderr and exit status 1; ``--debug`` shows the traceback instead. Warnings (a cloud
without colours, a calibration fitted for another checkpoint) are one line each too,
``hybrid COMMAND: warning: ...``; ``--debug`` shows where they were raised. SIGTERM is
handled like Ctrl-C (partial outputs removed; status 143, 130 for Ctrl-C), and a closed
pipe on stdout ends the command quietly (status 141, as a SIGPIPE would).

The command runs with ``OMP_WAIT_POLICY=PASSIVE`` unless the environment says otherwise
(set in :mod:`hybrid.cli`, which loads first).
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import logging
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable

from hybrid import __version__
from hybrid.errors import HybridError, Terminated, first_line

#: Subcommand modules of hybrid.cli, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "demo",
    "label",
    "ablate",
    "study",
    "calibrate",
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
        os.environ["TQDM_DISABLE"] = "1"  # tqdm reads it for every new bar
    previous = _handle_sigterm()
    shown = warnings.showwarning
    if not args.debug:
        warnings.showwarning = _one_line_warning(args.command)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        # the reader went away (`hybrid rules show ... | head`): stop quietly
        _silence_stdout()
        return 141
    except (HybridError, ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"hybrid {args.command}: error: {first_line(exc)}", file=sys.stderr)
        return 1
    except Terminated:
        print(f"hybrid {args.command}: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"hybrid {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = shown
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _one_line_warning(command: str) -> Callable[..., None]:
    # the user needs the message, not the source line of the library that raised it;
    # warnings.warn hands a Warning instance even when given a string
    def show(message: Warning, category: type[Warning], filename: str, lineno: int,
             file: object = None, line: str | None = None) -> None:
        print(f"hybrid {command}: warning: {first_line(message)}", file=file or sys.stderr)

    return show


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def _handle_sigterm() -> signal.Handlers | None:
    # SIGTERM unwinds like Ctrl-C, so outputs in progress are removed; signal handlers
    # can only be set from the main thread (returns None elsewhere)
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _silence_stdout() -> None:
    # Python would report the broken pipe again when it flushes stdout at exit
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass


def run() -> None:
    """The ``hybrid`` console script: :func:`main`, then a fast exit.

    When :func:`main` returns, every output is complete (written and renamed into
    place). What the interpreter would still do is tear down the modules of torch,
    numba and scikit-learn one by one, about 0.8 s that change nothing on disk; so the
    streams are flushed, the ``atexit`` handlers run (coverage, logging, temporary
    files) and the process ends. Called from Python, :func:`main` returns as usual.
    """
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing left to say
            pass
    atexit._run_exitfuncs()
    os._exit(code)


if __name__ == "__main__":
    run()

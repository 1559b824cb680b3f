"""Errors the command line turns into one clear line (no traceback)."""


class HybridError(Exception):
    """Base class of the toolkit's own user-facing errors."""


class InputError(HybridError, ValueError):
    """Bad user input: a missing, corrupt or empty file, NaNs, impossible parameters."""


class CheckpointError(HybridError, ValueError):
    """A checkpoint that cannot be used: corrupt, or not matching the model/taxonomy."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so that every ``finally`` runs and
    temporary files and staging folders are removed before the command exits."""


def first_line(exc: BaseException) -> str:
    """An error's message as one line (its type name when it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__

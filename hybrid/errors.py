"""Errors the command line turns into one clear line (no traceback)."""


class HybridError(Exception):
    """Base class of the toolkit's own user-facing errors."""


class InputError(HybridError, ValueError):
    """Bad user input: a missing, corrupt or empty file, NaNs, impossible parameters."""


class CheckpointError(HybridError, ValueError):
    """A checkpoint that cannot be used: corrupt, or not matching the model/taxonomy."""

"""A progress line for work of a few long stages (reading, inference, ..., writing)."""

from __future__ import annotations

from collections.abc import Sequence

from tqdm import tqdm


class StageBar:
    """``NAME: STAGE (k/n stages done, elapsed)`` on a terminal, updated as each stage
    starts; nothing elsewhere (tqdm's ``disable=None``) and nothing left behind.

    Parameters
    ----------
    name : str
        What the stages work on (a file name).
    stages : sequence of str
        Every stage, in the order they run.

    Examples
    --------
    >>> with StageBar("room.ply", ("reading", "writing")) as bar:
    ...     bar("reading")
    ...     bar("writing")
    """

    def __init__(self, name: str, stages: Sequence[str]) -> None:
        self.name, self.stages = name, tuple(stages)
        self._bar = tqdm(total=len(self.stages), desc=f"{name}: {self.stages[0]}", leave=False,
                         disable=None, bar_format="{desc} ({n}/{total} stages done, {elapsed})")

    def __call__(self, stage: str) -> None:
        """Show that ``stage`` (one of ``stages``) starts now."""
        self._bar.set_description_str(f"{self.name}: {stage}", refresh=False)
        self._bar.update(self.stages.index(stage) - self._bar.n)
        self._bar.refresh()  # each stage shows as it starts: they are few and long

    def __enter__(self) -> StageBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.update(len(self.stages) - self._bar.n)
        self._bar.close()

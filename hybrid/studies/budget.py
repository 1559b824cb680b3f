"""Budgets of the studies: how much data and training every cell gets.

A :class:`Budget` fixes the generated data set (rooms per scene, points per room, its
seed) and the training of every cell (epochs, sample size, batch, samples per room,
seed, device) plus the inference votes on the test rooms. Budgets are picked by name
(:data:`BUDGETS`) and overridden with ``key=value`` strings:

>>> get_budget("small", ["epochs=2", "rooms=3"]).epochs
2
>>> get_budget("paper").n_points, get_budget("paper").batch_size, get_budget("paper").epochs
(4096, 24, 50)
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from hybrid.config import config_to_dict, load_config
from hybrid.errors import InputError


@dataclass
class Budget:
    """Data and training of every cell of a study.

    Parameters
    ----------
    epochs : int, default=24
        Training epochs of every cell.
    n_points : int, default=2048
        Points per training sample, and per inference chunk on the test rooms.
    batch_size : int, default=8
        Training and inference batch size.
    rooms : int, default=6
        Rooms per scene of the generated data set (>= 3, so that the train, val and
        test splits each get a room of every scene); unused with ``--data``.
    points : int, default=20000
        Points per generated room; unused with ``--data``.
    samples_per_room : int, default=1
        Training samples drawn from every room per epoch.
    votes : int, default=1
        Inference votes per test room (:func:`hybrid.infer.predict`).
    data_seed : int, default=0
        Seed of the generated data set.
    seed : int, default=0
        Training seed of every cell (initial weights, sampling, augmentation).
    device : str, default="auto"
        Training and inference device (``"auto"``, ``"cpu"``, ``"cuda"``, ``"cuda:K"``).
    """

    epochs: int = 24
    n_points: int = 2048
    batch_size: int = 8
    rooms: int = 6
    points: int = 20_000
    samples_per_room: int = 1
    votes: int = 1
    data_seed: int = 0
    seed: int = 0
    device: str = "auto"

    def __post_init__(self) -> None:
        for name in ("epochs", "n_points", "batch_size", "points", "samples_per_room", "votes"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"budget {name} must be >= 1, got {getattr(self, name)}")
        if int(self.rooms) < 3:
            raise ValueError(f"budget rooms must be >= 3 (a train, a val and a test room of "
                             f"every scene), got {self.rooms}")
        for name in ("data_seed", "seed"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"budget {name} must be >= 0, got {getattr(self, name)}")

    def train_overrides(self) -> dict:
        """The :class:`~hybrid.engine.config.TrainConfig` fields this budget sets."""
        return {"epochs": self.epochs, "n_points": self.n_points,
                "batch_size": self.batch_size, "samples_per_room": self.samples_per_room,
                "seed": self.seed, "device": self.device}


#: Named budgets. ``small`` runs every study in under 2 h on 2 CPU cores (estimate in
#: docs/studies.md); ``paper`` is [Dual-task]'s training setup (4096 points, batch 24,
#: 50 epochs) on about its number of training rooms (63), for a GPU.
BUDGETS: dict[str, Budget] = {
    "small": Budget(),
    "paper": Budget(epochs=50, n_points=4096, batch_size=24, rooms=17, points=200_000,
                    votes=3),
}


def get_budget(name: str = "small", overrides: Iterable[str] = ()) -> Budget:
    """A named budget with ``key=value`` overrides (``epochs=2``, ``device=cpu``).

    Raises
    ------
    InputError
        Unknown budget name, unknown field, or a value out of range.
    """
    if name not in BUDGETS:
        raise InputError(f"unknown budget {name!r}; available: {', '.join(BUDGETS)}")
    return load_config(Budget, None, overrides, base=config_to_dict(BUDGETS[name]))

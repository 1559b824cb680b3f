"""Run by test_distributed.py under ``torchrun --nproc_per_node=2``: trains the tiny model
with DDP (gloo, CPU) with the sampling given (``room`` or ``two_scale``) and writes this
rank's final state dict to OUT/rank<R>.pt."""

import os
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
import _tiny  # noqa: E402

from hybrid.engine.config import TrainConfig  # noqa: E402
from hybrid.engine.trainer import Trainer  # noqa: E402


def main(out: str, sampling: str) -> None:
    _tiny.register()
    cfg = TrainConfig(model=_tiny.TINY, n_points=64, batch_size=2, epochs=1,
                      save_every=0, device="cpu", sampling=sampling, columns_per_room=2)
    trainer = Trainer(cfg, Path(out) / "run", train_rooms=_tiny.make_rooms(4),
                      val_rooms=_tiny.make_rooms(1, seed=9)).fit()
    state = {k: v.detach().clone() for k, v in trainer.model_.state_dict().items()}
    steps = len(trainer.history_)
    torch.save({"state": state, "epochs": steps, "world": int(os.environ["WORLD_SIZE"])},
               Path(out) / f"rank{os.environ['RANK']}.pt")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

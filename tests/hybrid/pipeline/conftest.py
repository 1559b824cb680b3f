"""Fixtures for the pipeline tests: an untrained small dual-task checkpoint, rules mined
from tiny synthetic rooms, and small synthetic rooms written to disk."""

from __future__ import annotations

import numpy as np
import pytest

import rules
from hybrid.data.io import write_cloud
from hybrid.data.synthetic import generate_room
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.engine.checkpoint import save_checkpoint
from hybrid.engine.dataset import InputSpec
from hybrid.models.registry import build_model
from hybrid.pipeline import HybridLabeler, PipelineConfig


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory):
    import torch

    torch.manual_seed(0)
    spec = InputSpec()
    model = build_model({"type": "dual_task_pointnet2", "n_classes": 15, "n_scenes": 6,
                         "in_channels": spec.n_channels})
    path = tmp_path_factory.mktemp("model") / "model.pt"
    save_checkpoint(path, model, taxonomy=DEFAULT_TAXONOMY, input_spec=spec)
    return path


@pytest.fixture(scope="session")
def rules_file(tmp_path_factory):
    rooms = [generate_room(s, i, points=4000) for s in DEFAULT_TAXONOMY.scenes for i in range(3)]
    counts = np.stack([np.bincount(r.labels, minlength=15) for r in rooms])
    miner = rules.RuleMiner().fit(counts, [r.scene for r in rooms], DEFAULT_TAXONOMY.classes,
                                  DEFAULT_TAXONOMY.scenes)
    return miner.to_file(tmp_path_factory.mktemp("rules") / "rules.json")


def small_config(**changes) -> PipelineConfig:
    """A fast config: one vote of 1024-point samples."""
    config = PipelineConfig(**changes)
    config.inference.votes = 1
    config.inference.n_points = 1024
    return config


@pytest.fixture(scope="session")
def labeler(checkpoint, rules_file):
    return HybridLabeler.from_files(checkpoint, rules_file, config=small_config())


@pytest.fixture(scope="session")
def room():
    return generate_room("office", 3, points=6000)


@pytest.fixture
def room_file(tmp_path, room):
    return write_cloud(tmp_path / "office_3.ply", room)

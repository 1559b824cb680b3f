import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import _tiny  # noqa: E402


@pytest.fixture(autouse=True)
def _tiny_model():
    # registered only while a test of this folder runs, so registry-wide tests elsewhere
    # never see it
    from hybrid.models.registry import MODELS

    added = _tiny.register()
    yield
    if added:
        MODELS.pop(_tiny.TINY)


@pytest.fixture(scope="session")
def rooms():
    return _tiny.make_rooms(3)


@pytest.fixture(scope="session")
def val_rooms():
    return _tiny.make_rooms(2, seed=7)


@pytest.fixture
def tiny_config():
    from hybrid.engine.config import TrainConfig

    return TrainConfig(model={"type": _tiny.TINY}, n_points=128, batch_size=4, epochs=2,
                       save_every=2, device="cpu")

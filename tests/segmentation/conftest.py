"""Fixtures of the segmentation tests; scene builders live in seg_scenes.py."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # for `import seg_scenes`

from seg_scenes import make_room  # noqa: E402


@pytest.fixture(scope="session")
def room():
    """A 20 000-point room: (xyz, rgb, labels)."""
    return make_room()

"""Synthetic indoor benchmark: the toolkit's embedded default data set.

Six scene types with the 15 element classes, laid out from per-scene element
distributions (:mod:`.scenes`, sampled by :mod:`.layouts` with the rules of
:mod:`.placers`), built as triangle meshes (:mod:`.shapes`, :mod:`.furniture`,
:mod:`.fixtures`, :mod:`.clutter`, :mod:`.meshes`), captured by terrestrial scanners
(:mod:`.scanner`) or a hand-held RGB-D camera (:mod:`.rgbd`), and written in the S3DIS
layout with train/val/test splits (:mod:`.benchmark`). See ``docs/synthetic.md``.

>>> from hybrid.data.synthetic import generate_room
>>> generate_room("parlor", seed=0, points=2000).scene_name
'parlor'
"""

from hybrid.data.synthetic.benchmark import (
    CAPTURES,
    RoomParams,
    check_room_params,
    generate_room,
    room_seed,
    rotate_room,
    split_rooms,
    write_benchmark,
)
from hybrid.data.synthetic.layouts import (
    SCENES,
    Element,
    RoomLayout,
    SceneSpec,
    element_table,
    empty_room,
    sample_layout,
)
from hybrid.data.synthetic.rgbd import capture_rgbd
from hybrid.data.synthetic.scanner import place_scanners, scan_layout

__all__ = [
    "CAPTURES", "SCENES", "Element", "RoomLayout", "RoomParams", "SceneSpec",
    "capture_rgbd", "check_room_params", "element_table", "empty_room", "generate_room",
    "place_scanners", "room_seed", "rotate_room", "sample_layout", "scan_layout",
    "split_rooms", "write_benchmark",
]

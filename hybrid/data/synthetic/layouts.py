"""The layout sampler of the synthetic rooms: one room of a scene type from its element
distribution.

:func:`sample_layout` draws a rectangular room (4 walls, floor, ceiling) from
:data:`hybrid.data.synthetic.scenes.SCENES`, then every element in list order, each
placed by its rule (:mod:`.placers`) without overlapping what is already there (an
element that finds no room is skipped). :func:`empty_room` gives a bare room to
furnish by hand.
"""

from __future__ import annotations

import logging

import numpy as np

from hybrid.data.synthetic.placers import PLACERS
from hybrid.data.synthetic.room import Room, RoomLayout, structure
from hybrid.data.synthetic.scenes import PLACEMENTS, SCENES, Element, SceneSpec, element_table
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.errors import InputError

__all__ = ["PLACEMENTS", "SCENES", "Element", "RoomLayout", "SceneSpec", "check_room_size",
           "check_scene", "element_table", "empty_room", "sample_layout"]

log = logging.getLogger(__name__)


def check_scene(scene: str | int) -> int:
    """Scene index of a scene name or index; raises ``InputError`` listing the valid ones."""
    names = DEFAULT_TAXONOMY.scenes
    if isinstance(scene, (bool, np.bool_)) or not isinstance(scene, (str, int, np.integer)):
        raise InputError(f"scene must be a name or an index, got {scene!r}; "
                         f"expected one of {', '.join(names)}")
    if isinstance(scene, str):
        if scene not in names:
            raise InputError(f"unknown scene {scene!r}; expected one of {', '.join(names)}")
        return names.index(scene)
    if not 0 <= int(scene) < len(names):
        raise InputError(f"scene index {scene} out of range; expected 0-{len(names) - 1} "
                         f"({', '.join(names)})")
    return int(scene)


def check_room_size(room_size: tuple[float, ...] | None) -> tuple[float, ...] | None:
    """Validate ``(width, depth)`` or ``(width, depth, height)`` in metres (None passes)."""
    if room_size is None:
        return None
    try:
        values = tuple(float(v) for v in room_size)
    except (TypeError, ValueError):
        raise InputError(f"room_size must be (width, depth[, height]) in metres, "
                         f"got {room_size!r}") from None
    if len(values) not in (2, 3) or not all(np.isfinite(values)):
        raise InputError(f"room_size must be 2 or 3 finite numbers (width, depth[, height]) "
                         f"in metres, got {room_size!r}")
    if not all(2.5 <= v <= 40.0 for v in values[:2]) or (
            len(values) == 3 and not 2.2 <= values[2] <= 8.0):
        raise InputError(f"room_size {values} is outside the supported range: width and depth "
                         "2.5-40 m, height 2.2-8 m")
    return values


def sample_layout(scene: str | int, rng: np.random.Generator,
                  room_size: tuple[float, ...] | None = None) -> RoomLayout:
    """Draw one room of ``scene`` from :data:`SCENES`.

    Parameters
    ----------
    scene : str or int
        Scene name (``DEFAULT_TAXONOMY.scenes``) or index.
    rng : numpy.random.Generator
        Source of every random choice; the same generator state gives the same room.
    room_size : (width, depth) or (width, depth, height), optional
        Metres; None draws them from the scene's ranges (the draw happens either way, so
        the rest of the room does not depend on whether a size is forced).

    Returns
    -------
    RoomLayout

    Examples
    --------
    >>> import numpy as np
    >>> layout = sample_layout("bedroom", np.random.default_rng(0))
    >>> layout.instance_names[:6]
    ['wall', 'wall', 'wall', 'wall', 'floor', 'ceiling']
    >>> "bed" in layout.instance_names
    True
    """
    return _sample_layout(check_scene(scene), rng, check_room_size(room_size))


def _sample_layout(scene: int, rng: np.random.Generator,
                   room_size: tuple[float, ...] | None) -> RoomLayout:
    spec = SCENES[DEFAULT_TAXONOMY.scenes[scene]]
    drawn = [rng.uniform(*r) for r in (spec.width, spec.depth, spec.height)]
    if room_size is not None:
        drawn[:len(room_size)] = room_size
    room = Room(scene, (drawn[0], drawn[1], drawn[2]), rng)
    structure(room)
    placed: dict[str, list] = {}
    for el in spec.elements:
        for parent in placed.get(el.parent, []) if el.parent else [None]:
            if rng.random() >= el.probability:
                continue
            count = None if el.count is None else int(rng.integers(el.count[0], el.count[1] + 1))
            made = PLACERS[el.placement](room, el, count, parent)
            if count is not None and len(made) < count:
                log.debug("%s: placed %d of %d %s", DEFAULT_TAXONOMY.scenes[scene], len(made),
                          count, el.name)
            placed.setdefault(el.name, []).extend(made)
    return room.finish()


def empty_room(width: float, depth: float, height: float) -> RoomLayout:
    """A bare room (4 walls, floor, ceiling; grey, evenly lit) to furnish by hand.

    Examples
    --------
    >>> room = empty_room(4.0, 3.0, 2.5)
    >>> room.add_box((2.0, 1.5, 0.5), (1.0, 1.0, 1.0), "other")
    6
    """
    w, d, h = check_room_size((width, depth, height))
    room = Room(-1, (w, d, h), np.random.default_rng(0))
    structure(room)
    grey = np.full(3, 160.0)
    room.layout.parts = [part._replace(color=grey) for part in room.layout.parts]
    room.wall_colors = [grey] * 4
    layout = room.finish()
    layout.gain, layout.tint, layout.ambient, layout.sky = 1.0, np.ones(3), 1.0, 0.0
    return layout

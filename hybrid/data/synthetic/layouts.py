"""Per-scene element distributions and the layout sampler of the synthetic rooms.

:data:`SCENES` writes down, for each of the six scene types, the room size range and a
list of :class:`Element` entries: what is placed (a furniture kind and its class), with
what probability, how many, how big and where. :func:`sample_layout` draws one room
from it: a rectangular room (4 walls, floor, ceiling) with doors and windows as openings
in the walls, then every element in list order, each placed by its rule without
overlapping what is already there (an element that finds no room is skipped).
:func:`element_table` renders the table that ``docs/synthetic.md`` shows.

Design (seed 000 §3.3 and Fig. 7): every room has wall, floor, ceiling, door and other
(ceiling lights); each scene has typical elements with occurrence probability > 0.85
(the rule miner's threshold); parlor elements (sofa, cushion, small table, window) also
occur in offices, but offices have board and bookshelf, which parlors never have;
bedroom and hospital share beds and pillows and differ in counts and arrangement.
Furniture of one kind is one model per room (same size and colour, per-instance jitter).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hybrid.data.synthetic.furniture import BUILDERS, DOUBLE_DOOR, MATERIALS, Built, Surface
from hybrid.data.synthetic.meshes import Part, wall_cells
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.errors import InputError

log = logging.getLogger(__name__)

Range = tuple[float, float]

#: What each placement rule does (the "placement" column of the docs table).
PLACEMENTS: dict[str, str] = {
    "opening": "hole in a random wall (>= 0.15 m from corners and other openings), "
               "bottom at the given height; doors keep their swing area free, windows "
               "allow only furniture lower than the sill in front",
    "wall_mount": "on a wall, clear of openings, bottom at the given height; nothing "
                  "taller than its bottom edge stands in front",
    "ceiling": "beams span the short side, evenly spaced along the long side; lights "
               "anywhere on the ceiling clear of beams",
    "wall": "back against a random wall, facing the room",
    "row": "in a row along one long wall, headboards to the wall, 0.7-1.3 m apart "
           "(count capped by the wall length)",
    "center": "room centre (±0.3 m), long side along the room's long side; a long table "
              "is shortened to leave 1.1 m all round",
    "grid": "regular grid over the floor, pitch = size + 1.1-1.6 m (count capped by "
            "the grid)",
    "free": "anywhere on free floor, random orientation",
    "on": "on the parent's top/seat/pillow area, side by side",
    "beside": "next to the parent's head end, left or right",
    "seat": "in front of the parent, facing it, pulled out 0-0.3 m",
    "front": "0.35-0.6 m in front of the parent",
    "around": "around the parent table, facing it (count = per table)",
    "near": "0.3-0.9 m from the parent, facing it",
}


@dataclass(frozen=True)
class Element:
    """One line of a scene's element distribution.

    Parameters
    ----------
    name : str
        Unique within the scene; children refer to their parent by it.
    kind : str
        Builder in :data:`hybrid.data.synthetic.furniture.BUILDERS`.
    label : str
        Element class of every primitive of the object.
    probability : float
        Chance that the element occurs in a room (per parent instance for children).
    count : (int, int) or None
        Inclusive range of the number of instances when it occurs; None = "fill" (as
        many as the placement rule fits, e.g. chairs along a meeting table).
    size : ((float, float), (float, float), (float, float))
        Ranges of width, depth and height in metres (depth is unused by wall elements).
    placement : str
        A key of :data:`PLACEMENTS`.
    parent : str, optional
        Name of an earlier element that this one is placed relative to.
    elevation : (float, float), default=(0, 0)
        Height of the bottom above the floor (windows, wall-mounted objects).
    same_model : bool, default=True
        All instances in a room share one size, style and base colour.
    """

    name: str
    kind: str
    label: str
    probability: float
    count: tuple[int, int] | None
    size: tuple[Range, Range, Range]
    placement: str
    parent: str | None = None
    elevation: Range = (0.0, 0.0)
    same_model: bool = True


@dataclass(frozen=True)
class SceneSpec:
    """Room size ranges (metres) and the element list of one scene type."""

    width: Range
    depth: Range
    height: Range
    elements: tuple[Element, ...]


def _door(width: Range = (0.8, 1.0), count: tuple[int, int] = (1, 2)) -> Element:
    return Element("door", "door", "door", 1.0, count, (width, (0, 0), (2.0, 2.15)), "opening",
                   same_model=False)


def _window(probability: float, count: tuple[int, int]) -> Element:
    return Element("window", "window", "window", probability, count,
                   ((0.8, 2.0), (0, 0), (1.0, 1.6)), "opening", elevation=(0.8, 1.0))


def _beam(probability: float, count: tuple[int, int]) -> Element:
    return Element("beam", "beam", "beam", probability, count,
                   ((0.25, 0.45), (0, 0), (0.3, 0.6)), "ceiling")


def _lights(count: tuple[int, int]) -> Element:
    return Element("ceiling light", "light", "other", 1.0, count,
                   ((0.6, 1.2), (0.3, 0.6), (0.04, 0.06)), "ceiling")


def _board(probability: float, count: tuple[int, int] = (1, 1)) -> Element:
    return Element("board", "board", "board", probability, count,
                   ((1.2, 3.0), (0, 0), (0.9, 1.2)), "wall_mount", elevation=(0.8, 1.0))


def _tv(probability: float) -> Element:
    return Element("tv", "tv", "other", probability, (1, 1),
                   ((0.8, 1.5), (0, 0), (0.5, 0.85)), "wall_mount", elevation=(1.0, 1.4))


def _free(name: str, kind: str, probability: float, count: tuple[int, int],
          size: tuple[Range, Range, Range], label: str = "other") -> Element:
    return Element(name, kind, label, probability, count, size, "free",
                   same_model=kind in ("chair", "armchair", "cart", "iv_stand", "lamp"))


_CHAIR = ((0.42, 0.52), (0.42, 0.52), (0.8, 1.0))
_SOFA = ((1.6, 2.6), (0.8, 1.0), (0.75, 0.95))
_CUSHION = ((0.35, 0.5), (0.12, 0.18), (0.35, 0.5))
_PILLOW = ((0.5, 0.7), (0.32, 0.45), (0.1, 0.16))
_DESK = ((1.2, 1.6), (0.6, 0.8), (0.72, 0.76))
_NIGHTSTAND = ((0.4, 0.55), (0.35, 0.45), (0.5, 0.65))
_BOOKSHELF = ((0.8, 2.0), (0.3, 0.4), (1.0, 2.2))
_CABINET = ((0.4, 1.2), (0.4, 0.6), (0.7, 1.3))
_ITEM = ((0.1, 0.35), (0.1, 0.3), (0.08, 0.25))
_BIN = ((0.25, 0.35), (0.25, 0.35), (0.3, 0.45))
_PLANT = ((0.35, 0.7), (0.35, 0.7), (0.5, 1.5))
_CARTON = ((0.3, 0.6), (0.3, 0.6), (0.25, 0.5))
_LAMP = ((0.3, 0.45), (0.3, 0.45), (1.4, 1.75))

#: The element distribution of each scene type (the table of docs/synthetic.md).
SCENES: dict[str, SceneSpec] = {
    "bedroom": SceneSpec((3.2, 5.0), (3.2, 5.5), (2.5, 3.0), (
        _door(count=(1, 1)), _window(0.9, (1, 2)), _beam(0.15, (1, 2)), _lights((1, 2)),
        _tv(0.25),
        Element("bed", "bed", "bed", 1.0, (1, 1), ((1.2, 1.8), (1.95, 2.15), (0.45, 0.6)), "wall"),
        Element("pillow", "pillow", "pillow", 1.0, (1, 3), _PILLOW, "on", parent="bed"),
        Element("nightstand", "nightstand", "table", 0.8, (1, 2), _NIGHTSTAND, "beside",
                parent="bed"),
        Element("wardrobe", "cabinet", "other", 0.7, (1, 1), ((0.8, 1.6), (0.55, 0.65), (1.9, 2.2)),
                "wall"),
        Element("desk", "desk", "table", 0.45, (1, 1), _DESK, "wall"),
        Element("desk chair", "chair", "chair", 0.9, (1, 1), _CHAIR, "seat", parent="desk"),
        _free("chair", "chair", 0.25, (1, 1), _CHAIR, label="chair"),
        Element("bookshelf", "bookshelf", "bookshelf", 0.2, (1, 1), _BOOKSHELF, "wall"),
        Element("sofa", "sofa", "sofa", 0.1, (1, 1), ((1.4, 2.0), (0.8, 0.95), (0.75, 0.9)), "wall"),
        Element("cushion", "cushion", "cushion", 0.8, (1, 2), _CUSHION, "on", parent="sofa"),
        _free("lamp", "lamp", 0.3, (1, 1), _LAMP), _free("plant", "plant", 0.3, (1, 2), _PLANT),
        _free("bin", "bin", 0.3, (1, 1), _BIN), _free("carton", "carton", 0.3, (1, 2), _CARTON),
    )),
    "hospital": SceneSpec((5.0, 9.0), (4.5, 7.0), (2.7, 3.2), (
        _door((0.9, 1.4)), _window(0.95, (1, 3)), _beam(0.3, (1, 3)), _lights((2, 4)),
        _board(0.1), _tv(0.3),
        Element("hospital bed", "hospital_bed", "bed", 1.0, (2, 6),
                ((0.9, 1.05), (2.0, 2.2), (0.55, 0.7)), "row"),
        Element("pillow", "pillow", "pillow", 0.95, (1, 1), _PILLOW, "on", parent="hospital bed"),
        Element("bedside table", "nightstand", "table", 0.7, (1, 1), _NIGHTSTAND, "beside",
                parent="hospital bed"),
        Element("visitor chair", "chair", "chair", 0.65, (1, 1), _CHAIR, "near",
                parent="hospital bed"),
        Element("cabinet", "cabinet", "other", 0.5, (1, 2), _CABINET, "wall"),
        _free("cart", "cart", 0.6, (1, 2), ((0.5, 0.8), (0.4, 0.55), (0.8, 1.0))),
        _free("drip stand", "iv_stand", 0.5, (1, 3), ((0.5, 0.6), (0.5, 0.6), (1.7, 1.9))),
        _free("bin", "bin", 0.5, (1, 2), _BIN),
    )),
    "conference": SceneSpec((5.0, 10.0), (4.0, 7.5), (2.6, 3.2), (
        _door((0.8, 1.8)), _window(0.6, (1, 3)), _beam(0.35, (1, 3)), _lights((2, 4)),
        _board(0.95, (1, 2)), _tv(0.4),
        Element("meeting table", "conference_table", "table", 1.0, (1, 1),
                ((2.4, 6.0), (1.0, 1.6), (0.72, 0.76)), "center"),
        Element("chair", "chair", "chair", 1.0, None, _CHAIR, "around", parent="meeting table"),
        Element("items", "item", "other", 0.5, (1, 4), _ITEM, "on", parent="meeting table",
                same_model=False),
        Element("wall chair", "chair", "chair", 0.3, (2, 5), _CHAIR, "wall"),
        Element("cabinet", "cabinet", "other", 0.4, (1, 2), _CABINET, "wall"),
        Element("bookshelf", "bookshelf", "bookshelf", 0.15, (1, 1), _BOOKSHELF, "wall"),
        _free("plant", "plant", 0.4, (1, 2), _PLANT), _free("bin", "bin", 0.4, (1, 1), _BIN),
    )),
    "office": SceneSpec((4.0, 9.0), (3.5, 7.0), (2.6, 3.1), (
        _door(), _window(0.85, (1, 3)), _beam(0.3, (1, 3)), _lights((1, 4)), _board(0.6),
        Element("desk", "desk", "table", 1.0, (2, 5), _DESK, "wall"),
        Element("desk chair", "chair", "chair", 0.95, (1, 1), _CHAIR, "seat", parent="desk"),
        Element("monitor", "monitor", "other", 0.8, (1, 2), ((0.5, 0.7), (0.03, 0.04), (0.3, 0.4)),
                "on", parent="desk"),
        Element("bookshelf", "bookshelf", "bookshelf", 0.92, (1, 3), _BOOKSHELF, "wall"),
        Element("sofa", "sofa", "sofa", 0.45, (1, 1), _SOFA, "wall"),
        Element("cushion", "cushion", "cushion", 0.9, (1, 3), _CUSHION, "on", parent="sofa"),
        Element("coffee table", "table", "table", 0.7, (1, 1),
                ((0.8, 1.2), (0.5, 0.7), (0.38, 0.5)), "front", parent="sofa"),
        _free("visitor chair", "chair", 0.3, (1, 2), _CHAIR, label="chair"),
        Element("cabinet", "cabinet", "other", 0.6, (1, 3), _CABINET, "wall"),
        _free("plant", "plant", 0.4, (1, 2), _PLANT), _free("bin", "bin", 0.4, (1, 2), _BIN),
        _free("carton", "carton", 0.4, (1, 3), _CARTON),
    )),
    "restaurant": SceneSpec((6.0, 12.0), (5.0, 10.0), (2.7, 3.4), (
        _door((0.8, 1.8)), _window(0.9, (2, 4)), _beam(0.4, (1, 3)), _lights((3, 6)),
        _board(0.25), _tv(0.2),
        Element("counter", "counter", "other", 0.7, (1, 1), ((2.0, 4.0), (0.6, 0.8), (1.0, 1.15)),
                "wall"),
        Element("dining table", "table", "table", 1.0, (4, 12),
                ((0.7, 0.95), (0.7, 0.95), (0.72, 0.76)), "grid"),
        Element("chair", "chair", "chair", 1.0, (2, 4), _CHAIR, "around", parent="dining table"),
        Element("items", "item", "other", 0.3, (1, 3), _ITEM, "on", parent="dining table",
                same_model=False),
        Element("booth sofa", "sofa", "sofa", 0.15, (1, 2), _SOFA, "wall"),
        Element("cushion", "cushion", "cushion", 0.3, (1, 2), _CUSHION, "on", parent="booth sofa"),
        _free("plant", "plant", 0.5, (1, 3), _PLANT), _free("bin", "bin", 0.3, (1, 1), _BIN),
    )),
    "parlor": SceneSpec((4.0, 7.5), (4.0, 7.0), (2.5, 3.0), (
        _door(), _window(0.9, (1, 3)), _beam(0.25, (1, 2)), _lights((1, 3)), _tv(0.6),
        Element("coffee table", "table", "table", 0.95, (1, 1),
                ((0.8, 1.3), (0.5, 0.8), (0.38, 0.5)), "center"),
        Element("sofa", "sofa", "sofa", 1.0, (1, 3), _SOFA, "wall"),
        Element("cushion", "cushion", "cushion", 0.95, (1, 4), _CUSHION, "on", parent="sofa"),
        Element("side table", "nightstand", "table", 0.3, (1, 1), _NIGHTSTAND, "beside",
                parent="sofa"),
        Element("armchair", "armchair", "chair", 0.4, (1, 2),
                ((0.7, 0.95), (0.7, 0.9), (0.75, 0.95)), "near", parent="coffee table"),
        Element("tv stand", "cabinet", "other", 0.5, (1, 1), ((1.2, 1.8), (0.4, 0.5), (0.45, 0.6)),
                "wall"),
        _free("chair", "chair", 0.2, (1, 2), _CHAIR, label="chair"),
        _free("lamp", "lamp", 0.5, (1, 2), _LAMP), _free("plant", "plant", 0.6, (1, 3), _PLANT),
        _free("carton", "carton", 0.2, (1, 1), _CARTON),
    )),
}


@dataclass
class RoomLayout:
    """One sampled room: its primitives, instances and lighting.

    Attributes
    ----------
    scene : int
        Scene index into ``DEFAULT_TAXONOMY.scenes`` (-1 for a hand-made room).
    size : (float, float, float)
        Width (x), depth (y) and height (z) in metres; the room spans
        ``[0, w] x [0, d] x [0, h]``.
    parts : list of Part
        Every primitive (wall cells, floor, ceiling, furniture parts).
    instance_labels : list of int
        Class index of each instance id.
    instance_names : list of str
        Element name of each instance id ("wall", "floor", "desk chair", ...).
    obstacles : ndarray of shape (n, 4)
        Floor rectangles ``(x0, y0, x1, y1)`` a scanner must not stand in.
    lights : ndarray of shape (n_lights, 3)
        Light positions (metres) used for shading.
    gain : float
        Overall brightness of the room's lighting.
    tint : ndarray of shape (3,)
        RGB colour-temperature factors of the lighting.
    ambient : float
        Share of the light that does not depend on surface orientation.
    """

    scene: int
    size: tuple[float, float, float]
    parts: list[Part] = field(default_factory=list)
    instance_labels: list[int] = field(default_factory=list)
    instance_names: list[str] = field(default_factory=list)
    obstacles: np.ndarray = field(default_factory=lambda: np.empty((0, 4)))
    lights: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    gain: float = 1.0
    tint: np.ndarray = field(default_factory=lambda: np.ones(3))
    ambient: float = 0.5

    def add_box(self, center: tuple[float, float, float], size: tuple[float, float, float],
                label: str, *, yaw: float = 0.0,
                color: tuple[float, float, float] = (128.0, 128.0, 128.0)) -> int:
        """Add a box as a new instance (for hand-made test rooms); returns its instance id.

        Parameters
        ----------
        center, size : (float, float, float)
            Centre and extents in metres.
        label : str
            Element class name (``DEFAULT_TAXONOMY.classes``).
        yaw : float, default=0.0
            Rotation about z, radians.
        color : (float, float, float), default=(128, 128, 128)
            Base colour 0-255.

        The box's footprint becomes an obstacle for scanner placement.
        """
        instance = self._new_instance(DEFAULT_TAXONOMY.class_index(label), label)
        center_a, size_a = np.asarray(center, float), np.asarray(size, float)
        self.parts.append(Part("box", center_a, size_a, yaw, self.instance_labels[-1],
                               instance, np.asarray(color, float)))
        rect = _footprint((center_a[0], center_a[1], 0.0, yaw), size_a)
        self.obstacles = np.vstack([self.obstacles, rect])
        return instance

    def _new_instance(self, label: int, name: str) -> int:
        self.instance_labels.append(label)
        self.instance_names.append(name)
        return len(self.instance_labels) - 1


class _Placed(NamedTuple):
    """An object placed in the room: pose, size, support surface and floor rectangle."""

    x: float
    y: float
    z: float
    yaw: float
    size: np.ndarray
    surface: Surface | None
    rect_index: int | None

    def to_world(self, lx: float, ly: float) -> tuple[float, float]:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return self.x + c * lx - s * ly, self.y + s * lx + c * ly


Pose = tuple[float, float, float, float]  # x, y, z (bottom), yaw
Rect = tuple[float, float, float, float]  # x0, y0, x1, y1


def _half_extents(w: float, d: float, yaw: float) -> tuple[float, float]:
    c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
    return c * w / 2 + s * d / 2, s * w / 2 + c * d / 2


def _local_rect(pose: Pose, lx0: float, lx1: float, ly0: float, ly1: float) -> Rect:
    """World bounding box of a rectangle given in the frame of an object at ``pose``."""
    x, y, _, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    lx, ly = np.array([lx0, lx1, lx0, lx1]), np.array([ly0, ly0, ly1, ly1])
    wx, wy = x + c * lx - s * ly, y + s * lx + c * ly
    return float(wx.min()), float(wy.min()), float(wx.max()), float(wy.max())


def _footprint(pose: Pose, size: np.ndarray) -> Rect:
    ex, ey = _half_extents(size[0], size[1], pose[3])
    return pose[0] - ex, pose[1] - ey, pose[0] + ex, pose[1] + ey


class _Room:
    """Placement state while sampling one room (inputs validated by the caller).

    Walls: wall ``s`` runs from ``start[s]`` along ``direction[s]`` (coordinate ``u``);
    ``normal[s]`` points into the room, and an object with yaw ``wall_yaw[s]`` has its
    front (+y) facing the room and its x along the wall.
    """

    def __init__(self, scene: int, size: tuple[float, float, float],
                 rng: np.random.Generator) -> None:
        self.layout = RoomLayout(scene, size)
        self.rng = rng
        self.width, self.depth, self.height = size
        w, d = self.width, self.depth
        self.start = np.array([[0, 0], [w, 0], [w, d], [0, d]], float)
        self.direction = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], float)
        self.normal = np.array([[0, 1], [-1, 0], [0, -1], [1, 0]], float)
        self.length = np.array([w, d, w, d], float)
        self.wall_yaw = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
        self.wall_colors: list[np.ndarray] = []
        # (u0, u1, v0, v1) of the doors/windows (holes) and wall-mounted objects per wall
        self.openings: list[list[tuple[float, float, float, float]]] = [[] for _ in range(4)]
        self.mounted: list[list[tuple[float, float, float, float]]] = [[] for _ in range(4)]
        # floor rectangles: x0 y0 x1 y1, tallest thing allowed over it, height of what is there
        self.rects: list[tuple[float, ...]] = []
        self.ceiling_rects: list[Rect] = []
        self.lights: list[tuple[float, float, float]] = []
        self.style: dict[tuple[str, str], np.ndarray] = {}
        self.models: dict[str, tuple[np.ndarray, int]] = {}

    # --- appearance ------------------------------------------------------------------

    def _base_color(self, material: str) -> np.ndarray:
        if material == "book":
            return self.rng.uniform(30, 220, 3)
        palette = MATERIALS[material]
        return np.asarray(palette[self.rng.integers(len(palette))], float)

    def painter(self, el_name: str, same_model: bool) -> Callable[[str], np.ndarray]:
        """``paint(material)`` for one instance: the room's model colour plus jitter."""
        own: dict[str, np.ndarray] = {}

        def paint(material: str) -> np.ndarray:
            if material not in own:
                if same_model and material != "book":
                    base = self.style.setdefault((el_name, material), self._base_color(material))
                else:
                    base = self._base_color(material)
                own[material] = base + self.rng.normal(0, 6, 3)
            return np.clip(own[material] + self.rng.normal(0, 2, 3), 0, 255)

        return paint

    # --- bookkeeping -------------------------------------------------------------------

    def model(self, el: Element) -> tuple[np.ndarray, int]:
        """Size and style seed of the next instance of ``el`` (shared when same_model)."""
        if el.same_model and el.name in self.models:
            return self.models[el.name]
        made = (np.array([self.rng.uniform(*r) for r in el.size]), int(self.rng.integers(2**32)))
        if el.same_model:
            self.models[el.name] = made
        return made

    def overlaps(self, rect: Rect) -> tuple[np.ndarray, np.ndarray]:
        """Mask of the reserved rectangles overlapping ``rect``, and the (n, 6) table."""
        r = np.asarray(self.rects, float).reshape(-1, 6)
        x0, y0, x1, y1 = rect
        return (r[:, 0] < x1) & (r[:, 2] > x0) & (r[:, 1] < y1) & (r[:, 3] > y0), r

    def fits(self, pose: Pose, size: np.ndarray, ignore: int | None = None) -> bool:
        """True when the footprint is inside the room and nothing there forbids its height."""
        rect = _footprint(pose, size)
        if rect[0] < 0 or rect[1] < 0 or rect[2] > self.width or rect[3] > self.depth:
            return False
        hit, r = self.overlaps(rect)
        clash = hit & (size[2] > r[:, 4])
        if ignore is not None:
            clash[ignore] = False
        return not clash.any()

    def reserve(self, rect: Rect, allowed: float, top: float) -> int:
        """Reserve a floor rectangle: only things lower than ``allowed`` may stand over
        it, and what stands there reaches height ``top``."""
        self.rects.append((*rect, allowed, top))
        return len(self.rects) - 1

    def emit(self, el: Element, built: Built, pose: Pose) -> None:
        """Add an object's primitives at ``pose`` as a new instance."""
        label = DEFAULT_TAXONOMY.class_index(el.label)
        instance = self.layout._new_instance(label, el.name)
        x, y, z, yaw = pose
        c, s = np.cos(yaw), np.sin(yaw)
        for prim in built.prims:
            px, py, pz = prim.center
            center = np.array([x + c * px - s * py, y + s * px + c * py, z + pz])
            self.layout.parts.append(Part(prim.shape, center, np.asarray(prim.size, float),
                                          yaw + prim.yaw, label, instance, prim.color))

    def make(self, el: Element, size: np.ndarray, seed: int) -> Built:
        return BUILDERS[el.kind](np.random.default_rng(seed), tuple(float(v) for v in size),
                                 self.painter(el.name, el.same_model))

    def build(self, el: Element, size: np.ndarray, seed: int, pose: Pose,
              floor: bool) -> _Placed:
        """Build and emit an object; a floor object reserves its footprint."""
        built = self.make(el, size, seed)
        self.emit(el, built, pose)
        rect = self.reserve(_footprint(pose, size), 0.0, pose[2] + size[2]) if floor else None
        return _Placed(*pose, size, built.surface, rect)

    def try_place(self, el: Element, size: np.ndarray, seed: int,
                  propose: Callable[[], Pose | None], tries: int = 40,
                  ignore: int | None = None) -> _Placed | None:
        """Build at the first proposed pose that fits (None after ``tries``)."""
        for _ in range(tries):
            pose = propose()
            if pose is not None and self.fits(pose, size, ignore):
                return self.build(el, size, seed, pose, floor=True)
        return None

    def wall_pose(self, side: int, u: float, off: float, z: float = 0.0) -> Pose:
        """Pose at ``u`` along wall ``side``, ``off`` metres into the room, facing it."""
        p = self.start[side] + u * self.direction[side] + off * self.normal[side]
        return float(p[0]), float(p[1]), z, float(self.wall_yaw[side])

    def wall_spot(self, width: float, margin: float) -> tuple[int, float] | None:
        """A random wall and a position ``u`` that leave ``margin`` to the corners."""
        side = int(self.rng.integers(4))
        span = self.length[side] - width - 2 * margin
        if span <= 0:
            return None
        return side, float(self.rng.uniform(0, span)) + width / 2 + margin

    def wall_free(self, side: int, u0: float, u1: float, v0: float, v1: float,
                  margin: float) -> bool:
        """No opening or mounted object of wall ``side`` within ``margin`` of the rectangle."""
        return not any(a0 - margin < u1 and a1 + margin > u0 and b0 - margin < v1
                       and b1 + margin > v0
                       for a0, a1, b0, b1 in self.openings[side] + self.mounted[side])

    # --- finishing -----------------------------------------------------------------

    def finish(self) -> RoomLayout:
        """Turn the walls (with their openings) into quads and draw the lighting."""
        layout, rng = self.layout, self.rng
        wall_label = DEFAULT_TAXONOMY.class_index("wall")
        for side in range(4):
            for u0, u1, v0, v1 in wall_cells(self.length[side], self.height, self.openings[side]):
                x, y, _, yaw = self.wall_pose(side, (u0 + u1) / 2, 0.0)
                layout.parts.append(Part("quad", np.array([x, y, (v0 + v1) / 2]),
                                         np.array([u1 - u0, 0.0, v1 - v0]), yaw, wall_label,
                                         side, self.wall_colors[side]))
        layout.obstacles = np.asarray(self.rects, float).reshape(-1, 6)[:, :4].copy()
        layout.lights = np.asarray(self.lights, float).reshape(-1, 3)
        layout.gain = float(rng.uniform(0.75, 1.15))
        layout.tint = 1.0 + rng.uniform(-1, 1) * np.array([0.06, 0.0, -0.08])  # warm..cool
        layout.ambient = float(rng.uniform(0.4, 0.6))
        return layout


def _structure(room: _Room) -> None:
    """Instances 0-3 = walls, 4 = floor, 5 = ceiling (wall quads are added by finish)."""
    rng = room.rng
    base = room.painter("wall", True)("wall")
    room.wall_colors = [np.clip(base + rng.normal(0, 2, 3), 0, 255) for _ in range(4)]
    if rng.random() < 0.15:  # an accent wall
        room.wall_colors[int(rng.integers(4))] = room.painter("accent wall", False)("wall")
    wall = DEFAULT_TAXONOMY.class_index("wall")
    for _ in range(4):
        room.layout._new_instance(wall, "wall")
    w, d, h = room.width, room.depth, room.height
    for name, z in (("floor", 0.0), ("ceiling", h)):
        label = DEFAULT_TAXONOMY.class_index(name)
        instance = room.layout._new_instance(label, name)
        room.layout.parts.append(Part("quad", np.array([w / 2, d / 2, z]), np.array([w, d, 0.0]),
                                      0.0, label, instance, room.painter(name, True)(name)))


# --- placement rules: (room, element, count, parent) -> list of _Placed ---------------


def _place_opening(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """Doors and windows: a hole in a wall plus the frame/panel/pane object."""
    out = []
    is_door = el.kind == "door"
    for _ in range(count):
        size, seed = room.model(el)
        w = size[0]
        z0 = room.rng.uniform(*el.elevation)
        h = min(size[2], room.height - z0 - (0.3 if is_door else 0.25))
        for _ in range(40):
            spot = room.wall_spot(w, 0.15)
            if spot is None or not room.wall_free(spot[0], spot[1] - w / 2, spot[1] + w / 2,
                                                  z0, z0 + h, 0.15):
                continue
            side, u = spot
            pose = room.wall_pose(side, u, 0.0, z0)
            if is_door:  # keep the swing area (one leaf deep) free of everything
                leaf = w / 2 if w > DOUBLE_DOOR else w
                swing = _local_rect(pose, -w / 2 - 0.1, w / 2 + 0.1, 0.0, leaf + 0.1)
                if room.overlaps(swing)[0].any():
                    continue
                room.reserve(swing, 0.0, 2.0)
            else:  # only furniture lower than the sill in front of a window
                room.reserve(_local_rect(pose, -w / 2, w / 2, 0.0, 0.3), z0, 0.0)
            room.openings[side].append((u - w / 2, u + w / 2, z0, z0 + h))
            room.emit(el, room.make(el, np.array([w, 0.0, h]), seed), pose)
            out.append(_Placed(*pose, np.array([w, 0.0, h]), None, None))
            break
    return out


def _place_wall_mount(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """Boards and screens on a wall, where nothing taller than their bottom stands."""
    out = []
    for _ in range(count):
        size, seed = room.model(el)
        w = size[0]
        z0 = room.rng.uniform(*el.elevation)
        h = min(size[2], room.height - z0 - 0.2)
        for _ in range(40):
            spot = room.wall_spot(w, 0.2)
            if spot is None or not room.wall_free(spot[0], spot[1] - w / 2, spot[1] + w / 2,
                                                  z0, z0 + h, 0.1):
                continue
            side, u = spot
            pose = room.wall_pose(side, u, 0.0, z0)
            strip = _local_rect(pose, -w / 2, w / 2, 0.0, 0.4)
            hit, r = room.overlaps(strip)
            if (hit & (r[:, 5] > z0)).any():
                continue
            room.reserve(strip, z0, 0.0)
            room.mounted[side].append((u - w / 2, u + w / 2, z0, z0 + h))
            room.emit(el, room.make(el, np.array([w, 0.0, h]), seed), pose)
            out.append(_Placed(*pose, np.array([w, 0.0, h]), None, None))
            break
    return out


def _place_ceiling(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """Beams across the short side, evenly spaced; lights clear of beams and each other."""
    size, seed = room.model(el)
    w, d, h = room.width, room.depth, room.height
    out = []
    if el.kind == "beam":
        along_y = w >= d
        pitch = max(w, d) / (count + 1)
        for i in range(count):
            t = pitch * (i + 1 + room.rng.uniform(-0.15, 0.15))
            pose = (t, d / 2, h, 0.0) if along_y else (w / 2, t, h, np.pi / 2)
            beam_size = np.array([size[0], d if along_y else w, size[2]])
            room.emit(el, room.make(el, beam_size, seed), pose)
            room.ceiling_rects.append(_footprint(pose, beam_size))
            out.append(_Placed(*pose, beam_size, None, None))
        return out
    for _ in range(count):
        for _ in range(40):
            yaw = float(room.rng.integers(2)) * np.pi / 2
            ex, ey = _half_extents(size[0], size[1], yaw)
            if 2 * ex + 0.6 > w or 2 * ey + 0.6 > d:
                break
            x = room.rng.uniform(ex + 0.3, w - ex - 0.3)
            y = room.rng.uniform(ey + 0.3, d - ey - 0.3)
            rect = (x - ex - 0.2, y - ey - 0.2, x + ex + 0.2, y + ey + 0.2)
            if any(a0 < rect[2] and a2 > rect[0] and a1 < rect[3] and a3 > rect[1]
                   for a0, a1, a2, a3 in room.ceiling_rects):
                continue
            room.emit(el, room.make(el, size, seed), (x, y, h, yaw))
            room.ceiling_rects.append(rect)
            room.lights.append((x, y, h - 0.1))
            out.append(_Placed(x, y, h, yaw, size, None, None))
            break
    return out


def _place_wall(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    out = []
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose | None:
            spot = room.wall_spot(size[0], 0.02)
            if spot is None:
                return None
            return room.wall_pose(spot[0], spot[1], size[1] / 2 + room.rng.uniform(0.01, 0.05))

        placed = room.try_place(el, size, seed, propose)
        if placed is not None:
            out.append(placed)
    return out


def _place_row(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """The arrangement (wall, spacing, offset) that fits the most of ``count`` objects."""
    size, seed = room.model(el)
    w, d = size[0], size[1]
    best: list[Pose] = []
    for _ in range(20):
        side = int(room.rng.integers(4))
        if room.length[side] < room.length[(side + 1) % 4]:
            side = (side + 1) % 4  # a long wall
        gap = room.rng.uniform(0.7, 1.3)
        m = min(count, int((room.length[side] - 0.2 + gap) // (w + gap)))
        if m < 1:
            continue
        span = m * w + (m - 1) * gap
        u0 = room.rng.uniform(0.1, room.length[side] - 0.1 - span) + w / 2
        poses = [room.wall_pose(side, u0 + i * (w + gap), d / 2 + 0.03) for i in range(m)]
        fitting = [p for p in poses if room.fits(p, size)]
        if len(fitting) > len(best):
            best = fitting
        if len(best) == count:
            break
    return [room.build(el, size, seed, pose, floor=True) for pose in best]


def _place_center(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """Room centre; the object shrinks (to 60 %) when it does not fit."""
    size, seed = room.model(el)
    size = size.copy()
    long_side, short_side = max(room.width, room.depth), min(room.width, room.depth)
    size[0] = min(size[0], max(long_side - 2.2, 0.8))
    size[1] = min(size[1], max(short_side - 2.2, 0.5))
    yaw = 0.0 if room.width >= room.depth else np.pi / 2
    for scale in np.linspace(1.0, 0.6, 5):
        shrunk = size * np.array([scale, np.sqrt(scale), 1.0])

        def propose() -> Pose:
            return (room.width / 2 + room.rng.uniform(-0.3, 0.3),
                    room.depth / 2 + room.rng.uniform(-0.3, 0.3), 0.0, yaw)

        placed = room.try_place(el, shrunk, seed, propose, tries=8)
        if placed is not None:
            return [placed]
    return []


def _place_grid(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    size, seed = room.model(el)
    pitch = size[:2] + room.rng.uniform(1.1, 1.6, 2)
    n = np.maximum(1, ((np.array([room.width, room.depth]) - 0.6) // pitch).astype(int))
    xs = room.width / 2 + (np.arange(n[0]) - (n[0] - 1) / 2) * pitch[0]
    ys = room.depth / 2 + (np.arange(n[1]) - (n[1] - 1) / 2) * pitch[1]
    cells = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    out = []
    for x, y in cells[room.rng.permutation(len(cells))]:
        if len(out) == count:
            break
        pose = (x + room.rng.uniform(-0.1, 0.1), y + room.rng.uniform(-0.1, 0.1), 0.0,
                room.rng.uniform(-0.05, 0.05))
        if room.fits(pose, size):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_free(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    out = []
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose | None:
            yaw = room.rng.uniform(-np.pi, np.pi)
            ex, ey = _half_extents(size[0], size[1], yaw)
            if 2 * ex >= room.width or 2 * ey >= room.depth:
                return None
            return (room.rng.uniform(ex, room.width - ex), room.rng.uniform(ey, room.depth - ey),
                    0.0, yaw)

        placed = room.try_place(el, size, seed, propose)
        if placed is not None:
            out.append(placed)
    return out


def _facing(x: float, y: float, tx: float, ty: float) -> float:
    """Yaw that turns an object's front (+y) at (x, y) towards (tx, ty)."""
    return float(np.arctan2(-(tx - x), ty - y))


def _place_on(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    """Side by side on the parent's support surface (no floor footprint)."""
    if parent.surface is None:
        return []
    x0, x1, y0, y1, z = parent.surface
    size, seed = room.model(el)
    slot = (x1 - x0) / count
    w, d = min(size[0], slot - 0.02), min(size[1], y1 - y0)
    if w <= 0.05:
        return []
    out = []
    for i in range(count):
        lx = x0 + (i + 0.5) * slot + room.rng.uniform(-0.25, 0.25) * (slot - w)
        ly = y0 + d / 2 + room.rng.uniform(0, y1 - y0 - d)
        wx, wy = parent.to_world(lx, ly)
        pose = (wx, wy, parent.z + z, parent.yaw + room.rng.uniform(-0.2, 0.2))
        out.append(room.build(el, np.array([w, d, size[2]]), seed, pose, floor=False))
    return out


def _place_beside(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    size, seed = room.model(el)
    pw, pd = parent.size[0], parent.size[1]
    out = []
    for side in room.rng.permutation([-1, 1])[:count]:
        x, y = parent.to_world(side * (pw / 2 + 0.05 + size[0] / 2), -pd / 2 + size[1] / 2 + 0.02)
        pose = (x, y, 0.0, parent.yaw)
        if room.fits(pose, size):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_seat(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    size, seed = room.model(el)

    def propose() -> Pose:
        x, y = parent.to_world(room.rng.uniform(-0.15, 0.15),
                               parent.size[1] / 2 + size[1] / 2 - 0.2 + room.rng.uniform(0, 0.3))
        return x, y, 0.0, parent.yaw + np.pi + room.rng.uniform(-0.4, 0.4)

    placed = room.try_place(el, size, seed, propose, tries=10, ignore=parent.rect_index)
    return [placed] if placed is not None else []


def _place_front(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    size, seed = room.model(el)

    def propose() -> Pose:
        x, y = parent.to_world(room.rng.uniform(-0.1, 0.1),
                               parent.size[1] / 2 + size[1] / 2 + room.rng.uniform(0.35, 0.6))
        return x, y, 0.0, parent.yaw

    placed = room.try_place(el, size, seed, propose, tries=10)
    return [placed] if placed is not None else []


def _place_around(room: _Room, el: Element, count: int | None, parent: _Placed | None) -> list:
    """Chairs at the table's edges, facing it; ``count`` None fills the long sides."""
    size, seed = room.model(el)
    pw, pd = parent.size[0], parent.size[1]
    if count is None:
        pitch = size[0] + room.rng.uniform(0.2, 0.35)
        m = max(1, int((pw - 0.1) // pitch))
        xs = (np.arange(m) - (m - 1) / 2) * pitch
        slots = [(x, sy * pd / 2) for x in xs for sy in (-1, 1) if room.rng.random() < 0.9]
        slots += [(sx * pw / 2, 0.0) for sx in (-1, 1) if room.rng.random() < 0.6]
    else:
        sides = [(0.0, -pd / 2), (0.0, pd / 2), (-pw / 2, 0.0), (pw / 2, 0.0)]
        slots = [sides[i] for i in room.rng.permutation(4)[:count]]
    out = []
    for sx, sy in slots:
        off = size[1] / 2 - room.rng.uniform(-0.05, 0.2)  # pushed in up to 0.2 m
        if sy:  # along a long side: face the table's axis at the same x
            (x, y), target = parent.to_world(sx, sy + np.sign(sy) * off), parent.to_world(sx, 0.0)
        else:  # at an end: face the centre
            (x, y), target = parent.to_world(sx + np.sign(sx) * off, 0.0), (parent.x, parent.y)
        pose = (x, y, 0.0, _facing(x, y, *target) + room.rng.uniform(-0.15, 0.15))
        if room.fits(pose, size, ignore=parent.rect_index):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_near(room: _Room, el: Element, count: int, parent: _Placed | None) -> list:
    out = []
    reach = max(parent.size[0], parent.size[1]) / 2
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose:
            angle = room.rng.uniform(-np.pi, np.pi)
            dist = reach + room.rng.uniform(0.3, 0.9) + size[1] / 2
            x, y = parent.x + dist * np.cos(angle), parent.y + dist * np.sin(angle)
            return x, y, 0.0, _facing(x, y, parent.x, parent.y)

        placed = room.try_place(el, size, seed, propose, tries=30)
        if placed is not None:
            out.append(placed)
    return out


_PLACERS = {
    "opening": _place_opening, "wall_mount": _place_wall_mount, "ceiling": _place_ceiling,
    "wall": _place_wall, "row": _place_row, "center": _place_center, "grid": _place_grid,
    "free": _place_free, "on": _place_on, "beside": _place_beside, "seat": _place_seat,
    "front": _place_front, "around": _place_around, "near": _place_near,
}


# --- public API ----------------------------------------------------------------------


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
    room = _Room(scene, (drawn[0], drawn[1], drawn[2]), rng)
    _structure(room)
    placed: dict[str, list] = {}
    for el in spec.elements:
        for parent in placed.get(el.parent, []) if el.parent else [None]:
            if rng.random() >= el.probability:
                continue
            count = None if el.count is None else int(rng.integers(el.count[0], el.count[1] + 1))
            made = _PLACERS[el.placement](room, el, count, parent)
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
    room = _Room(-1, (w, d, h), np.random.default_rng(0))
    _structure(room)
    grey = np.full(3, 160.0)
    room.layout.parts = [part._replace(color=grey) for part in room.layout.parts]
    room.wall_colors = [grey] * 4
    layout = room.finish()
    layout.gain, layout.tint, layout.ambient = 1.0, np.ones(3), 1.0
    return layout


def element_table(scenes: dict[str, SceneSpec] = SCENES) -> str:
    """The element distributions as a Markdown table (one block per scene).

    Every room also has 4 walls, a floor and a ceiling.
    """
    lines = []
    for name, spec in scenes.items():
        lines += [f"### {name}", "",
                  f"Room {spec.width[0]:g}-{spec.width[1]:g} × {spec.depth[0]:g}-"
                  f"{spec.depth[1]:g} m, height {spec.height[0]:g}-{spec.height[1]:g} m.", "",
                  "| element | class | p | count | size w × d × h (m) | placement |",
                  "|---|---|---|---|---|---|"]
        for el in spec.elements:
            count = "fill" if el.count is None else (
                f"{el.count[0]}" if el.count[0] == el.count[1] else f"{el.count[0]}-{el.count[1]}")
            if el.parent:
                count += f" per {el.parent}"
            dims = [f"{lo:g}-{hi:g}" if lo != hi else f"{lo:g}" for lo, hi in el.size]
            if el.placement in ("opening", "wall_mount"):
                dims[1] = "–"
            elif el.kind == "beam":
                dims[1] = "room"
            where = el.placement
            if el.elevation != (0.0, 0.0):
                where += f", bottom at {el.elevation[0]:g}-{el.elevation[1]:g} m"
            lines.append(f"| {el.name} | {el.label} | {el.probability:g} | {count} | "
                         f"{' × '.join(dims)} | {where} |")
        lines.append("")
    return "\n".join(lines)

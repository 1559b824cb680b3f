"""The label space: 15 element classes and 6 scene types ([Dual-task]), with fixed colours.

Maps from dataset vocabularies (S3DIS classes and room types, Matterport3D mpcat40
categories and region codes, ScanNet raw categories, NYU40 classes and scene types) are
plain dictionaries that a user can edit or replace.
Names that a map does not cover are reported by :func:`map_names`, never silently
dropped.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

ELEMENT_CLASSES: tuple[str, ...] = (
    "wall", "ceiling", "floor", "door", "beam", "board", "window", "bed",
    "chair", "table", "bookshelf", "pillow", "cushion", "sofa", "other",
)
SCENE_TYPES: tuple[str, ...] = (
    "bedroom", "conference", "hospital", "office", "restaurant", "parlor",
)
# One fixed RGB colour per element class (0-255), chosen to be distinguishable.
CLASS_COLORS: tuple[tuple[int, int, int], ...] = (
    (174, 199, 232),  # wall
    (152, 223, 138),  # ceiling
    (140, 86, 75),    # floor
    (214, 39, 40),    # door
    (255, 187, 120),  # beam
    (148, 103, 189),  # board
    (23, 190, 207),   # window
    (255, 127, 14),   # bed
    (44, 160, 44),    # chair
    (31, 119, 180),   # table
    (188, 189, 34),   # bookshelf
    (247, 182, 210),  # pillow
    (227, 119, 194),  # cushion
    (140, 140, 20),   # sofa
    (127, 127, 127),  # other
)


@dataclass(frozen=True)
class Taxonomy:
    """Names of the element classes and scene types, and a colour per class.

    Parameters
    ----------
    classes : tuple of str
        Element class names; a point label is an index into this tuple (-1 = unlabeled).
    scenes : tuple of str
        Scene type names; a scene label is an index into this tuple.
    colors : tuple of (r, g, b)
        One 0-255 colour per class, used for class-coloured outputs.
    """

    classes: tuple[str, ...] = ELEMENT_CLASSES
    scenes: tuple[str, ...] = SCENE_TYPES
    colors: tuple[tuple[int, int, int], ...] = field(default=CLASS_COLORS)

    def __post_init__(self) -> None:
        if len(set(self.classes)) != len(self.classes) or not self.classes:
            raise ValueError(f"class names must be unique and non-empty, got {self.classes}")
        if len(set(self.scenes)) != len(self.scenes) or not self.scenes:
            raise ValueError(f"scene names must be unique and non-empty, got {self.scenes}")
        if len(self.colors) != len(self.classes):
            raise ValueError(
                f"taxonomy has {len(self.classes)} classes but {len(self.colors)} colours"
            )

    @property
    def n_classes(self) -> int:
        return len(self.classes)

    @property
    def n_scenes(self) -> int:
        return len(self.scenes)

    def class_index(self, name: str) -> int:
        """Index of an element class; raises ``ValueError`` listing the valid names."""
        try:
            return self.classes.index(name)
        except ValueError:
            raise ValueError(
                f"unknown element class {name!r}; expected one of {', '.join(self.classes)}"
            ) from None

    def scene_index(self, name: str) -> int:
        """Index of a scene type; raises ``ValueError`` listing the valid names."""
        try:
            return self.scenes.index(name)
        except ValueError:
            raise ValueError(
                f"unknown scene type {name!r}; expected one of {', '.join(self.scenes)}"
            ) from None

    def color_table(self) -> np.ndarray:
        """Class colours as an array of shape (n_classes, 3), uint8."""
        return np.asarray(self.colors, dtype=np.uint8)

    def to_dict(self) -> dict:
        return {"classes": list(self.classes), "scenes": list(self.scenes),
                "colors": [list(c) for c in self.colors]}

    @classmethod
    def from_dict(cls, data: Mapping) -> Taxonomy:
        try:
            return cls(tuple(data["classes"]), tuple(data["scenes"]),
                       tuple(tuple(int(v) for v in c) for c in data["colors"]))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed taxonomy {dict(data)!r}: {exc}") from None

    def same_labels(self, other: Taxonomy) -> bool:
        """True when both taxonomies name the same classes and scenes in the same order."""
        return self.classes == other.classes and self.scenes == other.scenes


DEFAULT_TAXONOMY = Taxonomy()

# --- dataset vocabularies -> this taxonomy (edit freely; None = unlabeled) -------------

_IDENTITY_CLASSES = {name: name for name in ELEMENT_CLASSES}
_IDENTITY_SCENES = {name: name for name in SCENE_TYPES}

#: S3DIS's 13 classes (Annotations/<class>_<k>.txt). Our own names map to themselves so
#: the synthetic benchmark, written in the S3DIS layout, reads through the same map.
S3DIS_CLASS_MAP: dict[str, str | None] = {
    **_IDENTITY_CLASSES,
    "bookcase": "bookshelf",
    "clutter": "other",
    "column": "other",   # no pillar class in the 15; a column is structure, not furniture
    "stairs": "other",
}
#: S3DIS room types (folder name before the last '_'). Types with no counterpart among
#: the six scenes map to None and are reported by the loader.
S3DIS_SCENE_MAP: dict[str, str | None] = {
    **_IDENTITY_SCENES,
    "office": "office",
    "conferenceRoom": "conference",
    "lounge": "parlor",
    "pantry": "restaurant",
    "hallway": None, "auditorium": None, "lobby": None, "copyRoom": None,
    "storage": None, "WC": None, "openspace": None,
}
#: Matterport3D mpcat40 names -> element classes.
MPCAT40_CLASS_MAP: dict[str, str | None] = {
    "void": None, "unlabeled": None,
    "wall": "wall", "floor": "floor", "chair": "chair", "door": "door", "table": "table",
    "picture": "other", "cabinet": "other", "cushion": "cushion", "window": "window",
    "sofa": "sofa", "bed": "bed", "curtain": "window", "chest_of_drawers": "other",
    "plant": "other", "sink": "other", "stairs": "other", "ceiling": "ceiling",
    "toilet": "other", "stool": "chair", "towel": "other", "mirror": "other",
    "tv_monitor": "other", "shower": "other", "column": "other", "bathtub": "other",
    "counter": "table", "fireplace": "other", "lighting": "other", "beam": "beam",
    "railing": "other", "shelving": "bookshelf", "blinds": "window",
    "gym_equipment": "other", "seating": "sofa", "board_panel": "board",
    "furniture": "other", "appliances": "other", "clothes": "other", "objects": "other",
    "misc": "other", "pillow": "pillow",
}
#: Matterport3D region label codes (.house 'R' lines) -> scene types.
MATTERPORT_REGION_MAP: dict[str, str | None] = {
    "b": "bedroom", "o": "office", "m": "conference", "l": "parlor", "f": "parlor",
    "n": "parlor", "d": "restaurant", "D": "restaurant", "B": "restaurant",
    "a": None, "c": None, "e": None, "g": None, "h": None, "i": None, "j": None,
    "k": None, "p": None, "r": None, "s": None, "t": None, "u": None, "v": None,
    "w": None, "x": None, "y": None, "z": None, "C": None, "S": None, "Z": None, "-": None,
}

#: NYU40 classes (the ``nyu40class`` column of ScanNet's ``scannetv2-labels.combined.tsv``,
#: spelled as there) -> element classes. NYU40 has no cushion class (cushions are
#: "pillow" there) and no beam or board beyond "whiteboard"; storage furniture is "other"
#: as in S3DIS's clutter. People are not part of the room: unlabelled.
NYU40_CLASS_MAP: dict[str, str | None] = {
    "wall": "wall", "floor": "floor", "cabinet": "other", "bed": "bed", "chair": "chair",
    "sofa": "sofa", "table": "table", "door": "door", "window": "window",
    "bookshelf": "bookshelf", "picture": "other", "counter": "table", "blinds": "window",
    "desk": "table", "shelves": "bookshelf", "curtain": "window", "dresser": "other",
    "pillow": "pillow", "mirror": "other",
    "floor mat": "floor",  # lies in the floor plane; no geometry tells it apart
    "clothes": "other", "ceiling": "ceiling", "books": "other", "refridgerator": "other",
    "television": "other", "paper": "other", "towel": "other", "shower curtain": "other",
    "box": "other", "whiteboard": "board", "person": None, "night stand": "other",
    "toilet": "other", "sink": "other", "lamp": "other", "bathtub": "other", "bag": "other",
    "otherstructure": "other", "otherfurniture": "other", "otherprop": "other",
}
#: ScanNet raw categories (an aggregation's ``label``) -> element classes, for the common
#: categories, used when no ``scannetv2-labels.combined.tsv`` is given. Unlike the NYU40
#: route it keeps cushions and boards apart; names it lacks are reported and unlabelled.
SCANNET_RAW_CLASS_MAP: dict[str, str | None] = {
    # structure
    "wall": "wall", "floor": "floor", "ceiling": "ceiling", "door": "door", "doorframe": "door",
    "closet door": "door", "bathroom stall door": "door", "window": "window",
    "windowsill": "window", "curtain": "window", "blinds": "window", "beam": "beam",
    "column": "other", "pillar": "other", "stairs": "other", "shower wall": "wall",
    "closet wall": "wall", "rug": "floor", "mat": "floor", "person": None,
    # the 15 classes' furniture
    "bed": "bed", "mattress": "bed", "bunk bed": "bed", "chair": "chair",
    "office chair": "chair", "armchair": "chair", "stool": "chair", "folded chair": "chair",
    "seat": "chair", "bench": "chair", "table": "table", "desk": "table",
    "coffee table": "table", "end table": "table", "dining table": "table",
    "kitchen counter": "table", "counter": "table", "bathroom counter": "table",
    "bookshelf": "bookshelf", "bookshelves": "bookshelf",
    "shelf": "bookshelf", "shelves": "bookshelf", "pillow": "pillow", "cushion": "cushion",
    "couch cushions": "cushion", "couch": "sofa", "sofa": "sofa", "sofa chair": "sofa",
    "loveseat": "sofa", "ottoman": "sofa", "whiteboard": "board", "board": "board",
    "blackboard": "board", "bulletin board": "board", "projector screen": "board",
    # everything else is "other"
    **{name: "other" for name in (
        "nightstand", "cabinet", "kitchen cabinet", "kitchen cabinets", "file cabinet", "bathroom cabinet",
        "dresser", "wardrobe", "closet", "picture", "poster", "mirror", "sink", "toilet",
        "bathtub", "shower", "shower curtain", "towel", "monitor", "computer tower",
        "keyboard", "laptop", "tv", "tv stand", "printer", "copier", "telephone", "lamp",
        "light", "ceiling light", "refrigerator", "mini fridge", "microwave", "stove",
        "oven", "dishwasher", "washing machine", "clothes dryer", "radiator", "fan",
        "heater", "box", "boxes", "bag", "backpack", "suitcase", "luggage", "basket",
        "laundry basket", "trash can", "trash bin", "recycling bin", "bin", "bucket",
        "container", "storage bin", "storage container", "plant", "potted plant", "book",
        "books", "paper", "clothes", "jacket", "shoe", "shoes", "blanket", "bottle", "cup",
        "clock", "piano", "guitar", "bicycle", "ladder", "rack", "coat rack", "stand",
        "cart", "machine", "fireplace", "rail", "stair rail", "pipe", "vent", "sign",
        "decoration", "object", "structure", "furniture", "toilet paper",
        "paper towel dispenser", "soap dispenser", "fire extinguisher", "projector",
        "speaker", "water cooler", "range hood", "divider", "bathroom vanity",
        "toilet paper holder", "dish rack", "tray", "ironing board", "mailbox",
        "bathroom stall", "power outlet", "light switch",
    )},
}
#: ScanNet ``sceneType`` values (``<scene>.txt``) -> scene types. A bookstore or library
#: is a room of bookshelves and reading tables, closest to an office; a classroom faces
#: a board with tables and chairs, as a conference room does. Homes' kitchens, bathrooms
#: and the rest have no counterpart among the six scenes: no scene label.
SCANNET_SCENE_MAP: dict[str, str | None] = {
    "Bedroom / Hotel": "bedroom", "Conference Room": "conference", "Office": "office",
    "ComputerCluster": "office", "Bookstore / Library": "office", "Classroom": "conference",
    "Dining Room": "restaurant", "Living room / Lounge": "parlor",
    "Apartment": None, "Bathroom": None, "Closet": None, "Copy/Mail Room": None,
    "Game room": None, "Gym": None, "Hallway": None, "Kitchen": None, "Laundry Room": None,
    "Lobby": None, "Misc.": None, "Stairs": None, "Storage/Basement/Garage": None,
}


def map_names(
    names: Iterable[str], mapping: Mapping[str, str | None], vocabulary: tuple[str, ...]
) -> tuple[np.ndarray, set[str]]:
    """Map dataset names to indices of ``vocabulary``.

    Returns
    -------
    indices : ndarray of shape (n,), int64
        Index into ``vocabulary``; -1 where the name maps to None or is not in the map.
    unmapped : set of str
        Names absent from ``mapping`` (mapped-to-None names are deliberate, not listed).
    """
    names = list(names)
    lookup = {v: i for i, v in enumerate(vocabulary)}
    indices = np.full(len(names), -1, dtype=np.int64)
    unmapped: set[str] = set()
    for i, name in enumerate(names):  # one entry per file/category, not per point
        if name not in mapping:
            unmapped.add(name)
            continue
        target = mapping[name]
        if target is None:
            continue
        if target not in lookup:
            raise ValueError(f"map sends {name!r} to {target!r}, which is not in {vocabulary}")
        indices[i] = lookup[target]
    return indices, unmapped

"""hybrid.data.taxonomy: the 15 classes / 6 scenes of [Dual-task] and the dataset maps."""

import numpy as np
import pytest

from hybrid.data.taxonomy import (
    DEFAULT_TAXONOMY,
    MATTERPORT_REGION_MAP,
    MPCAT40_CLASS_MAP,
    NYU40_CLASS_MAP,
    S3DIS_CLASS_MAP,
    S3DIS_SCENE_MAP,
    SCANNET_RAW_CLASS_MAP,
    SCANNET_SCENE_MAP,
    Taxonomy,
    map_names,
)

PAPER_CLASSES = ("wall", "ceiling", "floor", "door", "beam", "board", "window", "bed", "chair",
                "table", "bookshelf", "pillow", "cushion", "sofa", "other")
PAPER_SCENES = ("bedroom", "conference", "hospital", "office", "restaurant", "parlor")
S3DIS_CLASSES = ("ceiling", "floor", "wall", "beam", "column", "window", "door", "table",
                 "chair", "sofa", "bookcase", "board", "clutter")
S3DIS_ROOM_TYPES = ("office", "conferenceRoom", "hallway", "auditorium", "lobby", "lounge",
                    "pantry", "copyRoom", "storage", "WC", "openspace")
# mpcat40.tsv (index 0..41) and the region codes of Matterport3D's data_organization.md
MPCAT40 = ("void", "wall", "floor", "chair", "door", "table", "picture", "cabinet", "cushion",
           "window", "sofa", "bed", "curtain", "chest_of_drawers", "plant", "sink", "stairs",
           "ceiling", "toilet", "stool", "towel", "mirror", "tv_monitor", "shower", "column",
           "bathtub", "counter", "fireplace", "lighting", "beam", "railing", "shelving",
           "blinds", "gym_equipment", "seating", "board_panel", "furniture", "appliances",
           "clothes", "objects", "misc", "unlabeled")
REGION_CODES = tuple("abcdefghijklmnoprstuvwxyz") + ("B", "C", "D", "S", "Z", "-")
# the nyu40class column of scannetv2-labels.combined.tsv (ids 1..40) and ScanNet's
# sceneType values
NYU40 = ("wall", "floor", "cabinet", "bed", "chair", "sofa", "table", "door", "window",
         "bookshelf", "picture", "counter", "blinds", "desk", "shelves", "curtain", "dresser",
         "pillow", "mirror", "floor mat", "clothes", "ceiling", "books", "refridgerator",
         "television", "paper", "towel", "shower curtain", "box", "whiteboard", "person",
         "night stand", "toilet", "sink", "lamp", "bathtub", "bag", "otherstructure",
         "otherfurniture", "otherprop")
SCANNET_SCENES = ("Apartment", "Bathroom", "Bedroom / Hotel", "Bookstore / Library",
                  "Classroom", "Closet", "ComputerCluster", "Conference Room", "Copy/Mail Room",
                  "Dining Room", "Game room", "Gym", "Hallway", "Kitchen", "Laundry Room",
                  "Living room / Lounge", "Lobby", "Misc.", "Office", "Stairs",
                  "Storage/Basement/Garage")
# the most frequent raw categories of ScanNet's aggregations
SCANNET_RAW = ("wall", "chair", "floor", "table", "door", "couch", "cabinet", "shelf", "desk",
               "office chair", "bed", "pillow", "sink", "picture", "window", "toilet",
               "bookshelf", "monitor", "curtain", "book", "armchair", "coffee table", "box",
               "refrigerator", "lamp", "kitchen cabinet", "towel", "clothes", "tv", "nightstand",
               "counter", "dresser", "stool", "cushion", "plant", "ceiling", "bathtub",
               "whiteboard", "ottoman", "board", "person")


def test_default_taxonomy_is_the_papers():
    t = DEFAULT_TAXONOMY
    assert t.classes == PAPER_CLASSES and t.n_classes == 15
    assert t.scenes == PAPER_SCENES and t.n_scenes == 6
    table = t.color_table()
    assert table.shape == (15, 3) and table.dtype == np.uint8
    assert len({tuple(c) for c in table.tolist()}) == 15  # distinguishable


def test_indices_and_their_errors():
    t = DEFAULT_TAXONOMY
    assert t.class_index("sofa") == 13
    assert t.scene_index("parlor") == 5
    with pytest.raises(ValueError, match="unknown element class 'couch'; expected one of wall"):
        t.class_index("couch")
    with pytest.raises(ValueError, match="unknown scene type 'saloon'; expected one of bedroom"):
        t.scene_index("saloon")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"classes": ("a", "a"), "colors": ((0, 0, 0), (1, 1, 1))}, "class names must be unique"),
        ({"classes": (), "colors": ()}, "class names must be unique and non-empty"),
        ({"scenes": ("x", "x")}, "scene names must be unique"),
        ({"scenes": ()}, "scene names must be unique and non-empty"),
        ({"classes": ("a", "b")}, "taxonomy has 2 classes but 15 colours"),
    ],
)
def test_invalid_taxonomies(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Taxonomy(**kwargs)


def test_dict_round_trip_and_same_labels():
    custom = Taxonomy(classes=("floor", "thing"), scenes=("room",), colors=((1, 2, 3), (4, 5, 6)))
    back = Taxonomy.from_dict(custom.to_dict())
    assert back == custom
    assert back.same_labels(custom)
    assert not custom.same_labels(DEFAULT_TAXONOMY)
    recoloured = Taxonomy(colors=tuple((0, 0, i) for i in range(15)))
    assert recoloured.same_labels(DEFAULT_TAXONOMY) and recoloured != DEFAULT_TAXONOMY


@pytest.mark.parametrize("data", [{"classes": ["a"]}, {"classes": 1, "scenes": [], "colors": []}])
def test_from_dict_rejects_malformed(data):
    with pytest.raises(ValueError, match="malformed taxonomy"):
        Taxonomy.from_dict(data)


@pytest.mark.parametrize(
    ("mapping", "names", "vocabulary"),
    [
        (S3DIS_CLASS_MAP, S3DIS_CLASSES + PAPER_CLASSES, PAPER_CLASSES),
        (S3DIS_SCENE_MAP, S3DIS_ROOM_TYPES + PAPER_SCENES, PAPER_SCENES),
        (MPCAT40_CLASS_MAP, MPCAT40, PAPER_CLASSES),
        (MATTERPORT_REGION_MAP, REGION_CODES, PAPER_SCENES),
        (NYU40_CLASS_MAP, NYU40, PAPER_CLASSES),
        (SCANNET_RAW_CLASS_MAP, SCANNET_RAW, PAPER_CLASSES),
        (SCANNET_SCENE_MAP, SCANNET_SCENES, PAPER_SCENES),
    ],
)
def test_maps_cover_their_dataset_and_target_the_taxonomy(mapping, names, vocabulary):
    assert set(names) <= set(mapping), f"unmapped: {set(names) - set(mapping)}"
    assert {v for v in mapping.values() if v is not None} <= set(vocabulary)
    indices, unmapped = map_names(names, mapping, vocabulary)
    assert unmapped == set()
    assert indices.min() >= -1 and indices.max() < len(vocabulary)


def test_known_correspondences():
    assert S3DIS_CLASS_MAP["bookcase"] == "bookshelf"
    assert S3DIS_CLASS_MAP["clutter"] == "other"
    assert S3DIS_SCENE_MAP["conferenceRoom"] == "conference"
    assert S3DIS_SCENE_MAP["hallway"] is None
    assert MPCAT40_CLASS_MAP["void"] is None
    assert MATTERPORT_REGION_MAP["b"] == "bedroom"
    assert MATTERPORT_REGION_MAP["m"] == "conference"
    assert MATTERPORT_REGION_MAP["l"] == "parlor"
    assert MATTERPORT_REGION_MAP["d"] == "restaurant"


def test_map_names_by_hand():
    mapping = {"bookcase": "bookshelf", "hallway": None, "wall": "wall"}
    indices, unmapped = map_names(["wall", "robot", "hallway", "bookcase", "robot"],
                                  mapping, PAPER_CLASSES)
    np.testing.assert_array_equal(indices, [0, -1, -1, 10, -1])
    assert indices.dtype == np.int64
    assert unmapped == {"robot"}  # None targets are deliberate and not reported
    empty, none = map_names([], mapping, PAPER_CLASSES)
    assert empty.shape == (0,) and none == set()


def test_map_names_rejects_targets_outside_the_vocabulary():
    with pytest.raises(ValueError, match="map sends 'lamp' to 'light', which is not in"):
        map_names(["lamp"], {"lamp": "light"}, PAPER_CLASSES)
    assert NYU40_CLASS_MAP["whiteboard"] == "board" and NYU40_CLASS_MAP["person"] is None
    assert SCANNET_RAW_CLASS_MAP["couch"] == "sofa"
    assert SCANNET_RAW_CLASS_MAP["cushion"] == "cushion"
    assert SCANNET_SCENE_MAP["Living room / Lounge"] == "parlor"
    assert SCANNET_SCENE_MAP["Kitchen"] is None
    assert set(SCANNET_SCENE_MAP) == set(SCANNET_SCENES)

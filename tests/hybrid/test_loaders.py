"""Dataset loaders: S3DIS (writer, reader, defects, cache, dataset), Matterport3D regions,
folders of labeled PLY files. Every test writes tiny files in the datasets' own formats."""

import json
import logging
import os

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from hybrid.data import LabeledCloud, write_cloud
from hybrid.data.loaders import (
    HouseInfo,
    MatterportDataset,
    PlyFolderDataset,
    S3DISDataset,
    read_house_file,
    read_matterport_region,
    read_s3dis_room,
    write_s3dis_room,
)
from hybrid.data.loaders import matterport as matterport_module
from hybrid.data.loaders import s3dis as s3dis_module
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, S3DIS_CLASS_MAP
from hybrid.errors import InputError

T = DEFAULT_TAXONOMY


def random_room(n, seed=0, scene=3, with_unlabeled=False):
    rng = np.random.default_rng(seed)
    low = -1 if with_unlabeled else 0
    return LabeledCloud(
        xyz=np.round(rng.uniform(-5, 5, (n, 3)), 3), rgb=rng.integers(0, 256, (n, 3)),
        labels=rng.integers(low, 15, n), instances=rng.integers(0, 4, n), scene=scene,
        name="r",
    )


def rows_sorted(xyz, rgb, *ids):
    table = np.column_stack([np.round(xyz.astype(np.float64), 3), rgb, *ids])
    return table[np.lexsort(table.T[::-1])]


def write_annotation(room_dir, name, text):
    ann = room_dir / "Annotations"
    ann.mkdir(parents=True, exist_ok=True)
    (ann / name).write_bytes(text if isinstance(text, bytes) else text.encode())


# --- S3DIS writer + reader --------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 31, 333])
def test_s3dis_round_trip(tmp_path, n):
    cloud = random_room(n, seed=n)
    room = write_s3dis_room(tmp_path / "Area_1" / "office_3", cloud)
    assert room == tmp_path / "Area_1" / "office_3"
    back = read_s3dis_room(room)
    assert back.name == "Area_1/office_3" and back.scene_name == "office"
    assert len(back) == n
    np.testing.assert_array_equal(rows_sorted(back.xyz, back.rgb, back.labels),
                                  rows_sorted(cloud.xyz, cloud.rgb, cloud.labels))
    # the (label, instance) partition survives: one file per original instance
    pairs_in = {(int(a), int(b)) for a, b in zip(cloud.labels, cloud.instances, strict=True)}
    pairs_out = {(int(a), int(b)) for a, b in zip(back.labels, back.instances, strict=True)}
    assert len(pairs_out) == len(pairs_in) == len(set(back.instances.tolist()))


def test_s3dis_writer_layout_and_numbering(tmp_path):
    cloud = LabeledCloud(
        xyz=[[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0], [5.5, -1.25, 0.0004]],
        rgb=[[1, 2, 3]] * 6, labels=[8, 8, 0, 8, -1, 13], instances=[7, 2, 5, 7, 0, 9],
    )
    room = write_s3dis_room(tmp_path / "Area_2" / "parlor_1", cloud)
    ann = sorted(p.name for p in (room / "Annotations").iterdir())
    # chair instances 2 and 7 become chair_1 and chair_2 (k in increasing instance id)
    assert ann == ["chair_1.txt", "chair_2.txt", "sofa_1.txt", "wall_1.txt"]
    assert (room / "Annotations" / "chair_1.txt").read_text() == "1.000 0.000 0.000 1 2 3\n"
    assert (room / "Annotations" / "chair_2.txt").read_text() == (
        "0.000 0.000 0.000 1 2 3\n3.000 0.000 0.000 1 2 3\n")
    assert (room / "Annotations" / "sofa_1.txt").read_text() == "5.500 -1.250 0.000 1 2 3\n"
    # the room file holds every point, the unlabeled one too
    room_rows = (room / "parlor_1.txt").read_text().splitlines()
    assert len(room_rows) == 6 and "4.000 0.000 0.000 1 2 3" in room_rows
    assert not list(room.rglob(".*"))  # no temporary files left behind


def test_s3dis_writer_defaults_and_rewrite(tmp_path, caplog):
    room = tmp_path / "Area_1" / "bedroom_1"
    cloud = LabeledCloud(np.eye(3), labels=[7, 7, -1])  # no rgb, no instances
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        write_s3dis_room(room, cloud)
    assert "1 unlabeled points written to bedroom_1.txt only" in caplog.text
    assert [p.name for p in (room / "Annotations").iterdir()] == ["bed_1.txt"]
    np.testing.assert_array_equal(read_s3dis_room(room).rgb, 0)
    write_s3dis_room(room, LabeledCloud(np.eye(3), labels=[0, 1, 1]))
    assert sorted(p.name for p in (room / "Annotations").iterdir()) == [
        "ceiling_1.txt", "wall_1.txt"]  # the stale bed_1.txt is gone


@pytest.mark.parametrize(("cloud", "match"), [
    ("nope", "write_s3dis_room needs a LabeledCloud, got str"),
    (LabeledCloud(np.zeros((2, 3))), "has no labels; S3DIS stores points per labeled instance"),
])
def test_s3dis_writer_rejects(tmp_path, cloud, match):
    with pytest.raises(InputError, match=match):
        write_s3dis_room(tmp_path / "Area_1" / "office_1", cloud)


def test_real_s3dis_names_map_onto_the_taxonomy(tmp_path, caplog):
    room = tmp_path / "Area_3" / "conferenceRoom_1"
    write_annotation(room, "bookcase_1.txt", "0 0 0 1 1 1\n1 0 0 1 1 1\n")
    write_annotation(room, "clutter_10.txt", "0 1 0 2 2 2\n")
    write_annotation(room, "clutter_2.txt", "0 2 0 3 3 3\n")
    write_annotation(room, "robot_1.txt", "0 3 0 4 4 4\n")
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        c = read_s3dis_room(room)
    assert c.scene_name == "conference"
    # natural order: bookcase_1, clutter_2, clutter_10, robot_1
    np.testing.assert_array_equal(c.labels, [10, 10, 14, 14, -1])
    np.testing.assert_array_equal(c.instances, [0, 0, 1, 2, 3])
    np.testing.assert_array_equal(c.rgb[:, 0], [1, 1, 3, 2, 4])
    assert "robot (1 pts)" in caplog.text and "add them to class_map" in caplog.text


def test_room_types_without_a_scene(tmp_path, caplog):
    hallway, gym = tmp_path / "Area_5" / "hallway_6", tmp_path / "Area_5" / "gym_1"
    for room in (hallway, gym):
        write_annotation(room, "floor_1.txt", "0 0 0 1 1 1\n")
    with caplog.at_level(logging.INFO, logger="hybrid.data.loaders.s3dis"):
        assert read_s3dis_room(hallway).scene == -1
        assert read_s3dis_room(gym).scene == -1
    assert "room type 'hallway' maps to no scene" in caplog.text
    assert "room type 'gym' is not in the scene map" in caplog.text


def test_the_known_nul_byte_defect_is_repaired(tmp_path, caplog):
    # Area_5/hallway_6/Annotations/ceiling_1.txt line 180389: '185\x00187' (NUL for a space)
    room = tmp_path / "Area_5" / "hallway_6"
    write_annotation(room, "ceiling_1.txt",
                     b"22.383 6.858 3.050 155 155 165\n"
                     b"22.350 6.692 3.048 185\x00187 182\n"
                     b"22.314 6.638 3.048 170 171 175\n")
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        c = read_s3dis_room(room)
    np.testing.assert_array_equal(c.rgb, [[155, 155, 165], [185, 187, 182], [170, 171, 175]])
    np.testing.assert_allclose(c.xyz[1], [22.350, 6.692, 3.048], rtol=1e-6)
    assert "1 stray control bytes" in caplog.text


def test_other_junk_is_deleted_or_dropped(tmp_path, caplog):
    room = tmp_path / "Area_5" / "office_19"
    write_annotation(room, "ceiling_1.txt",
                     b"1 2 3 103.0\x100000 10 20\n"  # Area_5/office_19 style stray byte
                     b"\n"
                     b"garbage line here\n"
                     b"1 2 3 4 5\n"  # too few numbers
                     b"1 2 3 4 5 6 7\n"  # too many
                     b"4 5 6 7 8 9")  # no final newline
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        c = read_s3dis_room(room)
    np.testing.assert_allclose(c.xyz, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(c.rgb, [[103, 10, 20], [7, 8, 9]])
    assert "dropped 3 malformed lines" in caplog.text


def test_duplicate_and_empty_annotation_files(tmp_path, caplog):
    room = tmp_path / "Area_5" / "office_36"
    write_annotation(room, "wall_3.txt", "0 0 0 1 1 1\n")
    write_annotation(room, "wall_3 (1).txt", "0 0 0 1 1 1\n")  # the real duplicate
    write_annotation(room, "door_1.txt", "")
    (room / "Annotations" / "notes.md").write_text("ignored: not .txt")
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        c = read_s3dis_room(room)
    assert len(c) == 1 and c.labels.tolist() == [0]
    assert "not named <class>_<k>.txt" in caplog.text and "door_1.txt is empty" in caplog.text


def test_s3dis_reader_errors(tmp_path):
    with pytest.raises(InputError, match="has no Annotations folder"):
        read_s3dis_room(tmp_path / "Area_1" / "office_1")
    (tmp_path / "Area_1" / "office_1" / "Annotations").mkdir(parents=True)
    with pytest.raises(InputError, match=r"holds no <class>_<k>\.txt annotation files"):
        read_s3dis_room(tmp_path / "Area_1" / "office_1")
    write_annotation(tmp_path / "Area_1" / "office_1", "wall_1.txt", "\n")
    with pytest.raises(InputError, match="the annotation files hold no points"):
        read_s3dis_room(tmp_path / "Area_1" / "office_1")


def test_custom_maps(tmp_path):
    room = tmp_path / "Area_1" / "lab_1"
    write_annotation(room, "bookcase_1.txt", "0 0 0 1 1 1\n")
    c = read_s3dis_room(room, class_map={"bookcase": "table"}, scene_map={"lab": "hospital"})
    assert c.labels.tolist() == [9] and c.scene_name == "hospital"


# --- S3DIS cache ------------------------------------------------------------------------


def test_cache_is_used_then_invalidated(tmp_path, monkeypatch):
    room = write_s3dis_room(tmp_path / "data" / "Area_1" / "office_1", random_room(50))
    cache = tmp_path / "cache"
    first = read_s3dis_room(room, cache_dir=cache)
    files = list(cache.glob("*.npz"))
    assert len(files) == 1 and files[0].name.startswith("office_1_")

    def no_parsing(path):
        raise AssertionError(f"parsed {path} although the cache is fresh")

    with monkeypatch.context() as m:
        m.setattr(s3dis_module, "_parse_annotation", no_parsing)
        cached = read_s3dis_room(room, cache_dir=cache)
        # the cache holds the parse only; maps still apply on every read
        remapped = read_s3dis_room(room, class_map={**S3DIS_CLASS_MAP, "wall": None},
                                   cache_dir=cache)
    np.testing.assert_array_equal(cached.xyz, first.xyz)
    np.testing.assert_array_equal(cached.labels, first.labels)
    assert (remapped.labels[first.labels == 0] == -1).all()

    target = sorted((room / "Annotations").iterdir(), key=lambda p: p.stat().st_size)[-1]
    old_points = len(target.read_text().splitlines())
    target.write_text("9 9 9 1 2 3\n")
    os.utime(target, ns=(2_000_000_000_000_000_000, 2_000_000_000_000_000_000))
    fresh = read_s3dis_room(room, cache_dir=cache)
    assert [9, 9, 9] in fresh.xyz.tolist() and len(fresh) == len(first) - old_points + 1
    assert len(list(cache.glob("*.npz"))) == 1  # the stale entry was replaced


def test_unreadable_cache_is_rebuilt(tmp_path, caplog):
    room = write_s3dis_room(tmp_path / "Area_1" / "office_1", random_room(10))
    cache = tmp_path / "cache"
    read_s3dis_room(room, cache_dir=cache)
    (entry,) = cache.glob("*.npz")
    entry.write_bytes(b"not a zip")
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.s3dis"):
        c = read_s3dis_room(room, cache_dir=cache)
    assert len(c) == 10 and "ignoring unreadable cache" in caplog.text
    with np.load(next(cache.glob("*.npz"))) as data:
        assert len(data["xyz"]) == 10


# --- S3DISDataset -----------------------------------------------------------------------


@pytest.fixture
def s3dis_root(tmp_path):
    root = tmp_path / "s3dis"
    for i, room in enumerate(["Area_1/office_10", "Area_1/office_2", "Area_2/bedroom_1",
                              "Area_10/parlor_1"]):
        write_s3dis_room(root / room, random_room(5, seed=i))
    (root / "Area_1" / "office_2.zip").write_text("not a room")
    return root


def test_dataset_lists_rooms_in_natural_order(s3dis_root):
    ds = S3DISDataset(s3dis_root)
    assert ds.rooms == ["Area_1/office_2", "Area_1/office_10", "Area_2/bedroom_1",
                        "Area_10/parlor_1"]
    assert len(ds) == 4 and repr(ds) == f"S3DISDataset({str(s3dis_root)!r}, 4 rooms)"
    assert ds[2].name == "Area_2/bedroom_1" and ds[2].scene_name == "bedroom"
    assert ds[-1].name == "Area_10/parlor_1"
    assert ds["Area_1/office_10"].name == "Area_1/office_10"
    assert [c.name for c in ds] == ds.rooms


def test_dataset_areas_and_splits(s3dis_root, tmp_path):
    assert S3DISDataset(s3dis_root, areas=[1]).rooms == ["Area_1/office_2", "Area_1/office_10"]
    assert S3DISDataset(s3dis_root, areas=["Area_2", 10]).rooms == [
        "Area_2/bedroom_1", "Area_10/parlor_1"]
    (s3dis_root / "splits.json").write_text(json.dumps(
        {"train": ["Area_1/office_10", "Area_2/bedroom_1"], "val": ["Area_10/parlor_1"],
         "test": []}))
    assert S3DISDataset(s3dis_root, split="train").rooms == ["Area_1/office_10",
                                                             "Area_2/bedroom_1"]
    assert S3DISDataset(s3dis_root, areas=[2], split="train").rooms == ["Area_2/bedroom_1"]
    assert len(S3DISDataset(s3dis_root, split="test")) == 0
    cache = tmp_path / "cache"
    ds = S3DISDataset(s3dis_root, split="val", cache_dir=cache)
    assert ds[0].scene_name == "parlor" and len(list(cache.glob("*.npz"))) == 1


def test_dataset_errors(s3dis_root, tmp_path):
    with pytest.raises(InputError, match="is not a folder"):
        S3DISDataset(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no rooms under"):
        S3DISDataset(tmp_path / "empty")
    with pytest.raises(InputError, match=r"areas \['Area_7'\] not found; available: Area_1, "
                                         r"Area_2, Area_10"):
        S3DISDataset(s3dis_root, areas=[7])
    with pytest.raises(InputError, match="splits.json does not exist"):
        S3DISDataset(s3dis_root, split="train")
    (s3dis_root / "splits.json").write_text("{not json")
    with pytest.raises(InputError, match="is not valid JSON"):
        S3DISDataset(s3dis_root, split="train")
    (s3dis_root / "splits.json").write_text(json.dumps({"train": ["Area_9/office_1"]}))
    with pytest.raises(InputError, match="split 'val' not in .*; it has: train"):
        S3DISDataset(s3dis_root, split="val")
    with pytest.raises(InputError, match="names 1 rooms not under .* e.g. Area_9/office_1"):
        S3DISDataset(s3dis_root, split="train")
    (s3dis_root / "splits.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="it has: none"):
        S3DISDataset(s3dis_root, split="train")
    with pytest.raises(InputError, match="room 'Area_3/office_1' is not in this dataset"):
        S3DISDataset(s3dis_root)["Area_3/office_1"]


# --- Matterport3D -----------------------------------------------------------------------

HOUSE = """ASCII 1.0
H house1 unknown 0 0 0 0 0 0 3 2 0 1  0 0 0 0 0  0 0 0 1 1 1  0 0 0 0 0
L 0 2 level  0 0 0  0 0 0 1 1 1  0 0 0 0 0
R 0 0 0 0 b  0.5 0.5 0.5  0 0 0 1 1 1  0 0 0 0 0
R 1 0 0 0 q  0.5 0.5 0.5  0 0 0 1 1 1  0 0 0 0 0
C 0 1 wall 1 wall 0 0 0 0 0
C 1 3 arcade game 40 misc 0 0 0 0 0
C 2 7 robot arm 99 robot 0 0 0 0 0
"""


def region_ply(path, n_vertices, faces, category, segment, text=False, with_segment=True):
    v = np.zeros(n_vertices, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("nx", "f4"),
                                    ("ny", "f4"), ("nz", "f4"), ("tx", "f4"), ("ty", "f4"),
                                    ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    v["x"] = np.arange(n_vertices)
    v["nz"] = 1
    v["red"] = np.arange(n_vertices) % 256
    fields = [("vertex_indices", "i4", (3,)), ("material_id", "i4"), ("category_id", "i4")]
    if with_segment:
        fields.insert(2, ("segment_id", "i4"))
    f = np.zeros(len(faces), dtype=fields)
    f["vertex_indices"] = faces
    f["category_id"] = category
    if with_segment:
        f["segment_id"] = segment
    path.parent.mkdir(parents=True, exist_ok=True)
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")],
            text=text).write(str(path))
    return path


def matterport_house(root, name="house1"):
    house = root / name
    (house / "house_segmentations").mkdir(parents=True)
    (house / "house_segmentations" / f"{name}.house").write_text(HOUSE)
    return house


def brute_force_vote(n, faces, face_labels, face_segments, n_classes):
    labels, instances = np.full(n, -1), np.full(n, -1)
    for v in range(n):
        votes = np.zeros(n_classes, int)
        segs = {}
        for f, tri in enumerate(faces):
            if v in tri and face_labels[f] >= 0:
                votes[face_labels[f]] += 1
                segs.setdefault(face_labels[f], []).append(face_segments[f])
        if votes.any():
            labels[v] = votes.argmax()
            instances[v] = min(segs[labels[v]])
    return labels, instances


def test_house_file_parsing(tmp_path):
    house = matterport_house(tmp_path) / "house_segmentations" / "house1.house"
    info = read_house_file(house)
    assert info == HouseInfo(categories={1: "wall", 3: "misc", 7: "robot"},
                             regions={0: "b", 1: "q"})


@pytest.mark.parametrize("text", [False, True])
def test_region_labels_by_face_vote(tmp_path, text, caplog):
    house = matterport_house(tmp_path)
    # faces: wall (cat 1), misc->other (cat 3), unknown id 5, unlabeled -1, robot (unmapped)
    faces = [[0, 1, 2], [1, 2, 3], [2, 3, 4], [4, 5, 6], [5, 6, 7], [0, 1, 3]]
    category = [1, 3, 3, 5, -1, 7]
    segment = [10, 11, 12, 13, 14, 15]
    ply = region_ply(house / "region_segmentations" / "region0.ply", 9, faces, category,
                     segment, text=text)
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.matterport"):
        c = read_matterport_region(ply)
    # vertex 2: wall, other, other -> other; vertex 1: wall, other, (robot=-1) -> tie -> wall
    np.testing.assert_array_equal(c.labels, [0, 0, 14, 14, 14, -1, -1, -1, -1])
    np.testing.assert_array_equal(c.instances, [10, 10, 11, 11, 12, -1, -1, -1, -1])
    assert c.scene_name == "bedroom" and c.name == "house1/region0"
    np.testing.assert_array_equal(c.xyz[:, 0], np.arange(9))
    np.testing.assert_array_equal(c.normals[:, 2], 1)
    np.testing.assert_array_equal(c.rgb[:, 0], np.arange(9))
    assert "face category ids [5] are not in the .house C lines" in caplog.text
    assert "mpcat40 names not in the class map (unlabeled): robot" in caplog.text


def test_face_vote_matches_brute_force(tmp_path):
    rng = np.random.default_rng(7)
    n, f = 40, 90
    faces = np.array([rng.choice(n, 3, replace=False) for _ in range(f)])
    category = rng.choice([1, 3, -1, 0], size=f)
    segment = rng.integers(0, 20, f)
    house = matterport_house(tmp_path)
    ply = region_ply(house / "region_segmentations" / "region0.ply", n, faces, category, segment)
    c = read_matterport_region(ply)
    face_labels = np.select([category == 1, category == 3], [0, 14], -1)
    labels, instances = brute_force_vote(n, faces, face_labels, segment, T.n_classes)
    np.testing.assert_array_equal(c.labels, labels)
    np.testing.assert_array_equal(c.instances, instances)


def test_region_scene_problems(tmp_path, caplog):
    house = matterport_house(tmp_path)
    kwargs = dict(n_vertices=3, faces=[[0, 1, 2]], category=[1], segment=[0])
    unmapped = region_ply(house / "region_segmentations" / "region1.ply", **kwargs)
    missing = region_ply(house / "region_segmentations" / "region7.ply", **kwargs)
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.matterport"):
        assert read_matterport_region(unmapped).scene == -1
        assert read_matterport_region(missing).scene == -1
    assert "region code 'q' is not in the region map" in caplog.text
    assert "region 7 has no R line" in caplog.text


def test_region_without_segment_ids_and_explicit_house(tmp_path):
    ply = region_ply(tmp_path / "loose" / "region0.ply", 3, [[0, 1, 2]], [1], [0],
                     with_segment=False)
    info = HouseInfo(categories={1: "wall"}, regions={0: "o"})
    c = read_matterport_region(ply, house=info)
    assert c.labels.tolist() == [0, 0, 0] and c.instances.tolist() == [-1, -1, -1]
    assert c.scene_name == "office"
    house_file = tmp_path / "h.house"
    house_file.write_text(HOUSE)
    assert read_matterport_region(ply, house=house_file).scene_name == "bedroom"


def test_matterport_errors(tmp_path):
    house = matterport_house(tmp_path)
    regions = house / "region_segmentations"
    with pytest.raises(InputError, match="no such region file"):
        read_matterport_region(regions / "region0.ply")
    bad_name = region_ply(regions / "room0.ply", 3, [[0, 1, 2]], [1], [0])
    with pytest.raises(InputError, match=r"region files are named region<N>\.ply"):
        read_matterport_region(bad_name)
    out_of_range = region_ply(regions / "region0.ply", 3, [[0, 1, 5]], [1], [0])
    with pytest.raises(InputError, match=r"face vertex indices span \[0, 5\] but there are 3"):
        read_matterport_region(out_of_range)
    v = np.zeros(3, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    points_only = regions / "region2.ply"
    PlyData([PlyElement.describe(v, "vertex")]).write(str(points_only))
    with pytest.raises(InputError, match="has no 'face' element; a region file is a mesh"):
        read_matterport_region(points_only)
    f = np.zeros(1, dtype=[("vertex_indices", "i4", (3,))])
    no_category = regions / "region3.ply"
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")]).write(
        str(no_category))
    with pytest.raises(InputError, match="face element lacks category_id"):
        read_matterport_region(no_category)
    quads = regions / "region4.ply"
    q = np.zeros(1, dtype=[("vertex_indices", "i4", (4,)), ("category_id", "i4")])
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(q, "face")],
            text=True).write(str(quads))
    with pytest.raises(InputError, match=r"region4.ply: faces must be triangles, got shape"):
        read_matterport_region(quads)
    garbage = regions / "region5.ply"
    garbage.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nend")
    with pytest.raises(InputError, match="cannot read .*region5.ply"):
        read_matterport_region(garbage)
    loose = region_ply(tmp_path / "nohouse" / "x" / "region0.ply", 3, [[0, 1, 2]], [1], [0])
    with pytest.raises(InputError, match=r"expected one \.house file in .*found 0"):
        read_matterport_region(loose)
    with pytest.raises(InputError, match="no such .house file"):
        read_matterport_region(loose, house=tmp_path / "none.house")


@pytest.mark.parametrize(("line", "match"), [
    ("C 0 1 wall\n", r":1: malformed C line 'C 0 1 wall'"),
    ("R 0 0\n", r":1: malformed R line"),
    ("C 0 x wall 1 wall 0 0 0 0 0\n", "malformed C line"),
])
def test_malformed_house_lines(tmp_path, line, match):
    path = tmp_path / "bad.house"
    path.write_text(line)
    with pytest.raises(InputError, match=match):
        read_house_file(path)


def test_matterport_dataset(tmp_path, monkeypatch):
    root = tmp_path / "scans"
    for name in ("houseB", "houseA"):
        house = matterport_house(root, name)
        for k in (10, 2):
            region_ply(house / "region_segmentations" / f"region{k}.ply", 3, [[0, 1, 2]],
                       [1], [k])
    (root / "houseA" / "region_segmentations" / "region_x.ply").write_text("ignored")
    ds = MatterportDataset(root)
    assert ds.rooms == ["houseA/region2", "houseA/region10", "houseB/region2",
                        "houseB/region10"]
    assert repr(ds) == f"MatterportDataset({str(root)!r}, 4 regions)"
    calls = []
    real = matterport_module.read_house_file
    monkeypatch.setattr(matterport_module, "read_house_file",
                        lambda p: calls.append(p) or real(p))
    clouds = [ds[i] for i in range(len(ds))]
    assert [c.name for c in clouds] == ds.rooms
    assert len(calls) == 2  # each .house parsed once
    assert MatterportDataset(root, houses=["houseB"]).rooms == ["houseB/region2",
                                                                "houseB/region10"]
    with pytest.raises(InputError, match=r"houses \['houseZ'\] not under .*available: houseA"):
        MatterportDataset(root, houses=["houseZ"])
    with pytest.raises(InputError, match="is not a folder"):
        MatterportDataset(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no region PLY files under"):
        MatterportDataset(tmp_path / "empty")


# --- PLY folder -------------------------------------------------------------------------


def test_ply_folder_with_scenes(tmp_path, caplog):
    for i, stem in enumerate(["b_room", "a_room", "c_room"]):
        cloud = random_room(4 + i, seed=i, scene=-1)
        write_cloud(tmp_path / f"{stem}.ply", cloud, extra={"segment": np.arange(4 + i)})
    (tmp_path / "notes.txt").write_text("not a cloud")
    (tmp_path / "scenes.json").write_text(json.dumps(
        {"a_room": "parlor", "b_room": "office", "ghost": "bedroom"}))
    with caplog.at_level(logging.WARNING, logger="hybrid.data.loaders.plyfolder"):
        ds = PlyFolderDataset(tmp_path)
    assert "names rooms with no .ply file: ghost" in caplog.text
    assert ds.rooms == ["a_room", "b_room", "c_room"] and len(ds) == 3
    assert [c.scene_name for c in ds] == ["parlor", "office", None]
    first = ds[0]
    np.testing.assert_array_equal(first.labels, random_room(5, seed=1).labels)
    assert repr(ds) == f"PlyFolderDataset({str(tmp_path)!r}, 3 rooms)"


def test_ply_folder_without_scenes(tmp_path):
    write_cloud(tmp_path / "one.ply", random_room(3))
    ds = PlyFolderDataset(tmp_path)
    assert ds.scenes == {} and ds[0].scene == -1


@pytest.mark.parametrize(("content", "match"), [
    ("{bad", "scenes.json is not valid JSON"),
    ("[1]", r"must be an object .* got list"),
    ('{"one": "kitchen"}', "scenes.json: unknown scene type 'kitchen'; expected one of"),
])
def test_ply_folder_bad_scenes(tmp_path, content, match):
    write_cloud(tmp_path / "one.ply", random_room(3))
    (tmp_path / "scenes.json").write_text(content)
    with pytest.raises(InputError, match=match):
        PlyFolderDataset(tmp_path)


def test_ply_folder_errors(tmp_path):
    with pytest.raises(InputError, match="is not a folder"):
        PlyFolderDataset(tmp_path / "none")
    with pytest.raises(InputError, match=r"no \.ply files in"):
        PlyFolderDataset(tmp_path)

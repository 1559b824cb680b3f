"""The ScanNet loader, on a tiny scene the test writes in ScanNet's layout: labels,
instances, colours, scene type, axis alignment, the NYU40 route, the cache, and
one-line errors on bad files; plus format detection and a 1-step fine-tune of the
bundled model through `hybrid train`."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from hybrid.cli.main import main
from hybrid.data.loaders import (
    DATASET_FORMATS,
    ScanNetDataset,
    detect_format,
    open_dataset,
    read_label_map,
    read_scannet_scene,
)
from hybrid.data.loaders import scannet as scannet_module
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, SCANNET_RAW_CLASS_MAP
from hybrid.errors import InputError

T = DEFAULT_TAXONOMY
SCENE = "scene0007_00"
# (raw label, over-segments, vertices per over-segment) of each object, objectId = index
OBJECTS = [("floor", [0, 1, 2, 3], 30), ("wall", [4, 5, 6], 30), ("office chair", [7, 8], 25),
           ("cushion", [9], 20)]
UNGROUPED = 30  # vertices of over-segment 10, in no object
ROTATION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
SHIFT = np.array([2.0, -1.0, 0.5])
TSV_HEADER = ("id\traw_category\tcategory\tcount\tnyu40id\teigen13id\tnyuClass\tnyu40class\t"
              "eigen13class\n")


def _expected(taxonomy=T):
    """Per-vertex class, objectId and over-segment, in the order the scene writes them."""
    labels, objects, segments = [], [], []
    cls = {"floor": "floor", "wall": "wall", "office chair": "chair", "cushion": "cushion"}
    for k, (raw, segs, per) in enumerate(OBJECTS):
        for s in segs:
            labels += [taxonomy.class_index(cls[raw])] * per
            objects += [k] * per
            segments += [s] * per
    labels += [-1] * UNGROUPED
    objects += [-1] * UNGROUPED
    segments += [10] * UNGROUPED
    return np.array(labels), np.array(objects), np.array(segments)


def write_scene(folder: Path, name: str = SCENE, scene_type: str = "Office",
                seed: int = 0) -> Path:
    """A ScanNet scene folder: mesh, over-segments, aggregation and info file."""
    rng = np.random.default_rng(seed)
    labels, objects, segments = _expected()
    n = len(labels)
    order = rng.permutation(n)  # vertices are not stored grouped by object
    xyz = rng.uniform([0, 0, 0], [4, 3, 2.5], (n, 3)).astype(np.float32)[order]
    rgb = rng.integers(0, 256, (n, 3)).astype(np.uint8)[order]
    scene_dir = folder / name
    scene_dir.mkdir(parents=True)
    vertex = np.zeros(n, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"),
                                ("green", "u1"), ("blue", "u1"), ("alpha", "u1")])
    for i, axis in enumerate("xyz"):
        vertex[axis] = xyz[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        vertex[channel] = rgb[:, i]
    vertex["alpha"] = 255
    faces = np.zeros(n - 2, dtype=[("vertex_indices", "i4", (3,))])
    faces["vertex_indices"] = np.stack([np.arange(n - 2), np.arange(1, n - 1),
                                        np.arange(2, n)], axis=1)
    PlyData([PlyElement.describe(vertex, "vertex"), PlyElement.describe(faces, "face")]
            ).write(str(scene_dir / f"{name}_vh_clean_2.ply"))
    (scene_dir / f"{name}_vh_clean_2.0.010000.segs.json").write_text(json.dumps(
        {"params": {"kThresh": "0.0001"}, "sceneId": name,
         "segIndices": segments[order].tolist()}))
    groups = [{"id": k, "objectId": k, "segments": segs, "label": raw}
              for k, (raw, segs, _) in enumerate(OBJECTS)]
    (scene_dir / f"{name}.aggregation.json").write_text(json.dumps(
        {"sceneId": f"scannet.{name}", "appId": "Aggregator.v2", "segGroups": groups,
         "segmentsFile": f"scannet.{name}_vh_clean_2.0.010000.segs.json"}))
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = ROTATION, SHIFT
    (scene_dir / f"{name}.txt").write_text(
        f"axisAlignment = {' '.join(f'{v:g}' for v in matrix.ravel())}\n"
        "colorHeight = 968\ncolorWidth = 1296\nnumColorFrames = 5578\n"
        f"sceneType = {scene_type}\n")
    np.save(scene_dir / "truth.npy", np.stack([labels[order], objects[order]]))
    np.save(scene_dir / "points.npy", xyz)
    np.save(scene_dir / "colours.npy", rgb)
    return scene_dir


@pytest.fixture
def scene(tmp_path):
    return write_scene(tmp_path / "scans")


def _truth(scene_dir):
    labels, objects = np.load(scene_dir / "truth.npy")
    return labels, objects, np.load(scene_dir / "points.npy"), np.load(scene_dir / "colours.npy")


def test_labels_instances_colours_and_scene(scene):
    cloud = read_scannet_scene(scene, align=False)
    labels, objects, xyz, rgb = _truth(scene)
    np.testing.assert_array_equal(cloud.labels, labels)
    np.testing.assert_array_equal(cloud.instances, objects)
    np.testing.assert_array_equal(cloud.xyz, xyz)
    np.testing.assert_array_equal(cloud.rgb, rgb)
    assert cloud.scene_name == "office" and cloud.name == SCENE
    assert (cloud.labels == T.class_index("cushion")).sum() == 20  # built-in map keeps it
    assert (cloud.labels == -1).sum() == UNGROUPED


def test_axis_alignment_is_applied(scene):
    cloud = read_scannet_scene(scene)
    xyz = _truth(scene)[2].astype(np.float64)
    np.testing.assert_allclose(cloud.xyz, xyz @ ROTATION.T + SHIFT, atol=1e-5)


def test_a_later_object_wins_a_shared_over_segment(scene):
    path = scene / f"{SCENE}.aggregation.json"
    data = json.loads(path.read_text())
    data["segGroups"].append({"objectId": 9, "segments": [8], "label": "table"})
    path.write_text(json.dumps(data))
    cloud = read_scannet_scene(scene, align=False)
    objects = _truth(scene)[1]
    chair = cloud.instances[objects == 2]
    # the chair vertices of over-segment 8 (25 of its 50) now belong to the table
    assert (chair == 9).sum() == 25 and (chair == 2).sum() == 25
    assert (cloud.labels[cloud.instances == 9] == T.class_index("table")).all()


def test_nyu40_route_through_the_label_table(scene, tmp_path, caplog):
    tsv = tmp_path / "scannetv2-labels.combined.tsv"
    tsv.write_text(TSV_HEADER + "1\twall\twall\t8277\t1\t12\tWall\twall\twall\n"
                   "2\tfloor\tfloor\t4003\t2\t5\tFloor\tfloor\tfloor\n"
                   "3\toffice chair\tchair\t595\t5\t4\tChair\tchair\tchair\n"
                   "4\tcushion\tcushion\t127\t18\t7\tPillow\tpillow\tpillow\n")
    assert read_label_map(tsv)["cushion"] == "pillow"
    cloud = read_scannet_scene(scene, tsv, align=False)
    labels, _, _, _ = _truth(scene)
    cushion = labels == T.class_index("cushion")
    assert (cloud.labels[cushion] == T.class_index("pillow")).all()  # NYU40 has no cushion
    np.testing.assert_array_equal(cloud.labels[~cushion], labels[~cushion])
    # a raw category the table lacks is reported and unlabelled
    tsv.write_text(TSV_HEADER + "1\twall\twall\t8277\t1\t12\tWall\twall\twall\n")
    with caplog.at_level(logging.WARNING):
        cloud = read_scannet_scene(scene, tsv, align=False)
    assert "not in the label map (unlabelled): cushion, floor, office chair" in caplog.text
    assert set(np.unique(cloud.labels)) == {-1, T.class_index("wall")}


def test_unmapped_raw_names_are_reported(scene, caplog):
    raw_map = {k: v for k, v in SCANNET_RAW_CLASS_MAP.items() if k != "office chair"}
    with caplog.at_level(logging.WARNING):
        cloud = read_scannet_scene(scene, raw_class_map=raw_map)
    assert "raw categories not in the class map (unlabelled): office chair" in caplog.text
    assert (cloud.labels == -1).sum() == UNGROUPED + 50


@pytest.mark.parametrize(("scene_type", "logged"), [("Kitchen", ""),
                                                    ("Spaceship", "not in the scene map")])
def test_scene_types_without_counterpart_have_no_scene(tmp_path, scene_type, logged, caplog):
    scene_dir = write_scene(tmp_path, scene_type=scene_type)
    with caplog.at_level(logging.WARNING):
        cloud = read_scannet_scene(scene_dir)
    assert cloud.scene == -1 and cloud.scene_name is None
    assert logged in caplog.text
    if not logged:
        assert "scene map" not in caplog.text


def test_the_scene_loss_skips_scenes_without_label(tmp_path):
    import torch

    from hybrid.engine.dataset import RoomSamples
    from hybrid.engine.losses import dual_task_loss

    rooms = [read_scannet_scene(write_scene(tmp_path, f"scene000{i}_00", kind, seed=i))
             for i, kind in enumerate(("Kitchen", "Bedroom / Hotel"))]
    samples = RoomSamples(rooms, n_points=64)
    assert [int(samples[i]["scene"]) for i in range(2)] == [-1, T.scene_index("bedroom")]
    logits = torch.randn(2, T.n_scenes)
    got = dual_task_loss({"scene_logits": logits},
                         scene=torch.tensor([int(samples[i]["scene"]) for i in range(2)]))
    want = torch.nn.functional.cross_entropy(logits[1:], torch.tensor([T.scene_index("bedroom")]))
    assert got["scene"].item() == pytest.approx(want.item(), rel=1e-6)


def test_cache_is_used_and_refreshed(scene, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    first = read_scannet_scene(scene, cache_dir=cache)
    assert len(list(cache.glob("*.npz"))) == 1

    def no_parsing(path):
        raise AssertionError("the cache should have been used")

    monkeypatch.setattr(scannet_module, "_read_mesh_vertices", no_parsing)
    again = read_scannet_scene(scene, cache_dir=cache)
    np.testing.assert_array_equal(again.xyz, first.xyz)
    np.testing.assert_array_equal(again.labels, first.labels)
    np.testing.assert_array_equal(again.rgb, first.rgb)
    assert again.scene == first.scene
    # maps apply on every read: an edited map needs no flush
    edited = {**SCANNET_RAW_CLASS_MAP, "cushion": "pillow"}
    relabelled = read_scannet_scene(scene, raw_class_map=edited, cache_dir=cache)
    cushion = first.labels == T.class_index("cushion")
    assert (relabelled.labels[cushion] == T.class_index("pillow")).all()
    monkeypatch.undo()
    # a changed file is parsed again and replaces the stale cache
    info = scene / f"{SCENE}.txt"
    info.write_text(info.read_text().replace("Office", "Conference Room"))
    os.utime(info, ns=(1, 1))
    assert read_scannet_scene(scene, cache_dir=cache).scene_name == "conference"
    assert len(list(cache.glob("*.npz"))) == 1


def _corrupt_ply(scene_dir):
    path = scene_dir / f"{SCENE}_vh_clean_2.ply"
    path.write_bytes(path.read_bytes()[:400])


def _set(name, text):
    def edit(scene_dir):
        (scene_dir / name.format(scene=SCENE)).write_text(text)
    return edit


@pytest.mark.parametrize(("damage", "match"), [
    (lambda d: (d / f"{SCENE}.aggregation.json").unlink(), "no aggregation file"),
    (lambda d: (d / f"{SCENE}_vh_clean_2.0.010000.segs.json").unlink(),
     "no over-segment file"),
    (_corrupt_ply, "cannot read .*corrupt or truncated PLY"),
    (_set("{scene}_vh_clean_2.0.010000.segs.json", "{nope"), "is not valid JSON"),
    (_set("{scene}_vh_clean_2.0.010000.segs.json", "[1, 2]"), "must hold a JSON object"),
    (_set("{scene}_vh_clean_2.0.010000.segs.json", '{"segIndices": [1, 2, 3]}'),
     "gives 3 over-segment ids for a mesh of 310 vertices"),
    (_set("{scene}_vh_clean_2.0.010000.segs.json", '{"segIndices": ["a"]}'),
     "'segIndices' must be a list of integers"),
    (_set("{scene}_vh_clean_2.0.010000.segs.json", '{"other": 1}'), "has no 'segIndices'"),
    (_set("{scene}.aggregation.json", '{"segGroups": [{"label": "wall"}]}'),
     r"segGroups\[0\] needs 'label' and a list of integer 'segments'"),
    (_set("{scene}.aggregation.json", '{"groups": []}'), "has no 'segGroups' list"),
    (_set("{scene}.txt", "axisAlignment = 1 0 0\nsceneType = Office\n"),
     "axisAlignment must be 16 numbers"),
])
def test_bad_files_are_one_line_errors(scene, damage, match):
    damage(scene)
    with pytest.raises(InputError, match=match) as info:
        read_scannet_scene(scene)
    assert "\n" not in str(info.value)


def test_a_scene_without_info_file_has_no_scene_nor_alignment(scene, caplog):
    (scene / f"{SCENE}.txt").unlink()
    with caplog.at_level(logging.WARNING):
        cloud = read_scannet_scene(scene)
    assert cloud.scene == -1 and "no scene type, no axis alignment" in caplog.text
    np.testing.assert_array_equal(cloud.xyz, _truth(scene)[2])


def test_label_table_without_its_columns(tmp_path):
    bad = tmp_path / "labels.tsv"
    bad.write_text("id\tname\n1\twall\n")
    with pytest.raises(InputError, match="the header lacks nyu40class, raw_category"):
        read_label_map(bad)
    with pytest.raises(InputError, match="no such ScanNet label map"):
        read_label_map(tmp_path / "none.tsv")


def _root(tmp_path, scenes=(("scene0001_00", "Office"), ("scene0002_00", "Bedroom / Hotel"),
                            ("scene0003_00", "Kitchen"))):
    root = tmp_path / "scannet"
    for i, (name, kind) in enumerate(scenes):
        write_scene(root / "scans", name, kind, seed=i)
    return root


def test_dataset_splits_label_table_and_detection(tmp_path):
    root = _root(tmp_path)
    ds = ScanNetDataset(root)
    assert ds.rooms == ["scene0001_00", "scene0002_00", "scene0003_00"]
    assert repr(ds) == f"ScanNetDataset({str(root)!r}, 3 scenes)"
    assert [c.scene for c in ds] == [T.scene_index("office"), T.scene_index("bedroom"), -1]
    # ScanNet's own split lists, then splits.json when present
    (root / "scannetv2_train.txt").write_text("scene0003_00\nscene0001_00\n")
    assert ScanNetDataset(root, split="train").rooms == ["scene0001_00", "scene0003_00"]
    (root / "splits.json").write_text(json.dumps({"train": ["scene0002_00"]}))
    assert ScanNetDataset(root, split="train").rooms == ["scene0002_00"]
    # the label table in the root is found and used
    (root / "scannetv2-labels.combined.tsv").write_text(
        TSV_HEADER + "4\tcushion\tcushion\t127\t18\t7\tPillow\tpillow\tpillow\n")
    cloud = ScanNetDataset(root)[0]
    assert set(np.unique(cloud.labels)) == {-1, T.class_index("pillow")}
    assert ScanNetDataset(root, label_map=None)[0].labels.max() == T.class_index("cushion")
    assert detect_format(root) == "scannet" and detect_format(root / "scans") == "scannet"
    assert open_dataset(root, "train").rooms == ["scene0002_00"]


def test_dataset_errors(tmp_path):
    root = _root(tmp_path, scenes=(("scene0001_00", "Office"),))
    with pytest.raises(InputError, match="split 'val' requested but .*splits.json or "
                                         "scannetv2_val.txt does not exist"):
        ScanNetDataset(root, split="val")
    (root / "scannetv2_val.txt").write_text("scene0999_00\n")
    with pytest.raises(InputError, match="split 'val' names 1 rooms not under .*scene0999_00"):
        ScanNetDataset(root, split="val")
    with pytest.raises(InputError, match="is not a folder"):
        ScanNetDataset(tmp_path / "none")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no ScanNet scenes under"):
        ScanNetDataset(tmp_path / "empty")


def _cloud(seed, n=300):
    from hybrid.data.cloud import LabeledCloud

    rng = np.random.default_rng(seed)
    return LabeledCloud(rng.uniform(0, 3, (n, 3)).astype(np.float32),
                        rgb=rng.integers(0, 256, (n, 3)).astype(np.uint8),
                        labels=rng.integers(0, 15, n), name=f"room{seed}")


def test_format_detection_and_its_errors(tmp_path):
    from hybrid.cli.evaluate import DATASET_FORMATS as CLI_FORMATS
    from hybrid.data.loaders.s3dis import write_s3dis_room

    assert CLI_FORMATS == DATASET_FORMATS
    write_s3dis_room(tmp_path / "s3dis" / "Area_1" / "office_1", _cloud(0))
    assert detect_format(tmp_path / "s3dis") == "s3dis"
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no rooms under .*: it holds no data set layout this toolkit reads .*s3dis: Area_N"):
        detect_format(tmp_path / "empty")
    with pytest.raises(InputError, match="is not a folder"):
        detect_format(tmp_path / "none")
    with pytest.raises(InputError, match="unknown data format 'kitti'; choose auto or one of "
                                         "s3dis, scannet, matterport, plyfolder"):
        open_dataset(tmp_path / "s3dis", data_format="kitti")


def test_ply_folder_split_through_splits_json(tmp_path):
    from hybrid.data.io import write_cloud

    for i in range(3):
        write_cloud(tmp_path / f"room{i}.ply", _cloud(i))
    (tmp_path / "splits.json").write_text(json.dumps({"test": ["room2", "room0"]}))
    assert detect_format(tmp_path) == "plyfolder"
    test = open_dataset(tmp_path, "test")
    assert test.rooms == ["room0", "room2"] and len(test) == 2
    assert len(test[1]) == 300


def test_evaluate_cli_names_a_bad_folder_in_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    code = main(["evaluate", "--checkpoint", "hybrid/assets/demo_model.pt", "--data",
                 str(tmp_path / "empty")])
    err = capsys.readouterr().err.strip()
    assert code != 0 and len(err.splitlines()) == 1 and "no data set layout" in err
    assert "Traceback" not in err


def test_fine_tune_the_bundled_model_in_one_command(tmp_path, capsys):
    root = _root(tmp_path, scenes=(("scene0001_00", "Office"), ("scene0002_00", "Kitchen")))
    (root / "scannetv2_train.txt").write_text("scene0001_00\nscene0002_00\n")
    (root / "scannetv2_val.txt").write_text("scene0001_00\n")
    bundled = Path(__file__).parents[2] / "hybrid" / "assets" / "demo_model.pt"
    run = tmp_path / "ft"
    # two rooms, batch 2: one optimiser step
    assert main(["--quiet", "train", "--data", str(root), "--out", str(run),
                 "--set", f"init_weights={bundled}", "--set", "epochs=1", "--set",
                 "batch_size=2", "--set", "n_points=1024", "--set", "save_every=0",
                 "--set", "device=cpu"]) == 0
    assert "trained 1 epochs into" in capsys.readouterr().out
    history = json.loads((run / "metrics.json").read_text())["history"]
    assert len(history) == 1 and np.isfinite(history[0]["train_loss"])
    import torch

    tuned = torch.load(run / "last.pt", weights_only=True)["model_state"]
    start = torch.load(bundled, weights_only=True)["model_state"]
    changed = [k for k in start if start[k].is_floating_point()
               and not torch.equal(start[k], tuned[k])]
    assert changed  # the step moved the bundled weights


def test_train_and_evaluate_report_bad_scenes_in_one_line(tmp_path, capsys):
    root = _root(tmp_path, scenes=(("scene0001_00", "Office"),))
    (root / "splits.json").write_text(json.dumps({"train": ["scene0001_00"],
                                                  "val": ["scene0001_00"]}))
    segs = root / "scans" / "scene0001_00" / "scene0001_00_vh_clean_2.0.010000.segs.json"
    segs.write_text('{"segIndices": [0, 1]}')
    bundled = Path(__file__).parents[2] / "hybrid" / "assets" / "demo_model.pt"
    mismatch = "gives 2 over-segment ids for a mesh of 310 vertices"
    for argv, message in (
            (["train", "--data", str(root), "--out", str(tmp_path / "run")], mismatch),
            (["evaluate", "--checkpoint", str(bundled), "--data", str(root), "--split", "val"],
             mismatch),
            (["evaluate", "--checkpoint", str(bundled), "--data", str(root / "scans"),
              "--format", "s3dis"], "no rooms under")):
        code = main(["--quiet", *argv])
        err = capsys.readouterr().err
        assert code == 1 and err.count("\n") == 1 and "Traceback" not in err
        assert message in err, err
    assert not (tmp_path / "run" / "last.pt").exists()

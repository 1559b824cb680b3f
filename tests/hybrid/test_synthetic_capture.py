"""Synthetic rooms: how full they are, RGB-D capture, density evening, yaw, knobs, CLI."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hybrid.cli.main import main
from hybrid.data.io import read_cloud
from hybrid.data.loaders.s3dis import read_s3dis_room
from hybrid.data.synthetic import (
    SCENES,
    capture_rgbd,
    empty_room,
    generate_room,
    placers,
    rgbd,
    rotate_room,
    sample_layout,
    scanner,
    write_benchmark,
)
from hybrid.data.synthetic.benchmark import _layout, check_room_params, room_seed
from hybrid.data.synthetic.room import Room, footprint, structure
from hybrid.data.synthetic.scenes import PLACEMENTS
from hybrid.data.synthetic.stats import FURNITURE, room_statistics, statistics_tables
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.errors import InputError

CLASSES = DEFAULT_TAXONOMY.classes
SCENE_NAMES = DEFAULT_TAXONOMY.scenes
C = {name: i for i, name in enumerate(CLASSES)}
FURNITURE_IDS = [C[c] for c in FURNITURE]


# --- how full the rooms are -----------------------------------------------------------


def _layouts(scene: str, n: int) -> list:
    return [sample_layout(scene, np.random.default_rng(seed)) for seed in range(n)]


@pytest.mark.parametrize(("scene", "least"), [
    ("office", 35), ("conference", 35), ("restaurant", 40), ("bedroom", 20),
    ("hospital", 25), ("parlor", 22)])
def test_rooms_hold_dozens_of_instances(scene: str, least: int) -> None:
    counts = [len(layout.instance_labels) for layout in _layouts(scene, 8)]
    assert np.mean(counts) >= least, counts
    assert min(counts) > 15


def test_every_declared_class_occurs_in_a_third_of_the_rooms() -> None:
    for scene, spec in SCENES.items():
        declared = {C[el.label] for el in spec.elements}
        seen = np.zeros(len(CLASSES))
        layouts = _layouts(scene, 30)
        for layout in layouts:
            seen[np.unique(layout.instance_labels)] += 1
        share = seen / len(layouts)
        assert all(share[c] >= 0.3 for c in declared), (scene, dict(zip(CLASSES, share, strict=True)))
        assert all(share[c] == 0 for c in set(range(len(CLASSES))) - declared - {0, 1, 2})


def test_chairs_stand_in_rows_at_tables_and_desks() -> None:
    layout = sample_layout("conference", np.random.default_rng(3))
    names = np.array(layout.instance_names)
    assert (names == "chair").sum() >= 6  # around the meeting table
    desks = chairs = 0
    for office in _layouts("office", 6):  # a desk by a door may lose its chair to the swing
        names = office.instance_names
        desks += names.count("desk") + names.count("desk block")
        chairs += names.count("desk chair") + names.count("block chair")
    assert desks >= 6 * 3 and chairs >= 0.8 * desks
    # clutter stands on the desks: parts of "desk things" above the floor, at desk height
    things = {i for i, n in enumerate(names) if n in ("desk things", "monitor")}
    z = [p.center[2] - p.size[2] / 2 for p in office.parts if p.instance in things]
    assert z and min(z) > 0.6


@pytest.mark.parametrize(("capture", "least"), [("scanner", 0.15), ("rgbd", 0.35)])
def test_furniture_and_clutter_take_a_large_share_of_the_points(capture: str,
                                                                least: float) -> None:
    """Regression guard well below the measured shares (docs/synthetic.md)."""
    shares = [np.isin(generate_room(scene, 3, points=4000, capture=capture, views=24).labels,
                      FURNITURE_IDS).mean() for scene in ("office", "bedroom")]
    assert np.mean(shares) > least, shares


def test_cupboards_line_the_walls_and_hang_on_them() -> None:
    """Tall cupboards stand with their backs near a wall; wall cupboards hang with their
    backs on it, bottom at 1.45-1.7 m, and stay in the room."""
    layouts = _layouts("office", 6)
    hung = 0
    for layout in layouts:
        w, d, _ = layout.size
        for name, low, high in (("cupboard", 0.0, 0.0), ("wall cupboard", 1.45, 1.7)):
            ids = {i for i, n in enumerate(layout.instance_names) if n == name}
            hung += name == "wall cupboard" and len(ids)
            for inst in ids:
                parts = [p for p in layout.parts if p.instance == inst]
                bottom = min(p.center[2] - p.size[2] / 2 for p in parts)
                assert low - 1e-6 <= bottom <= high + 1e-6
                xy = np.array([p.center[:2] for p in parts])
                gap = np.min([xy[:, 0], xy[:, 1], w - xy[:, 0], d - xy[:, 1]], axis=0)
                assert gap.min() < 0.45, (name, gap.min())  # the body's back is at a wall
    assert hung >= 2


def test_wall_run_lines_the_free_walls_side_by_side() -> None:
    room = Room(0, (4.0, 3.0, 2.6), np.random.default_rng(0))
    structure(room)
    cupboard = next(el for el in SCENES["office"].elements if el.name == "cupboard")
    assert len(placers.PLACERS["wall_run"](room, cupboard, 3, None)) == 3
    made = placers.PLACERS["wall_run"](room, cupboard, 100, None)
    widths = np.array([p.size[0] for p in made])
    assert np.all((widths >= 0.5 - 1e-9) & (widths <= 2.0 + 1e-9))
    rects = np.array([footprint((p.x, p.y, 0.0, p.yaw), p.size) for p in made])
    assert (rects[:, :2] >= 0).all() and (rects[:, 2] <= 4.0).all() and (rects[:, 3] <= 3.0).all()
    overlap = ((rects[:, None, 0] < rects[None, :, 2] - 1e-6)
               & (rects[:, None, 2] > rects[None, :, 0] + 1e-6)
               & (rects[:, None, 1] < rects[None, :, 3] - 1e-6)
               & (rects[:, None, 3] > rects[None, :, 1] + 1e-6))
    assert not overlap[~np.eye(len(rects), dtype=bool)].any()
    # the walls are lined all round but for the corners the first cupboards take
    assert widths.sum() + 3 * 2.0 > 14.0 - 4 * 0.64


def test_scanners_stand_among_the_furniture() -> None:
    room = empty_room(8.0, 6.0, 2.7)
    room.add_box((1.0, 3.0, 0.4), (0.8, 2.0, 0.8), "table")
    origins = scanner.place_scanners(room, 2, np.random.default_rng(0), among=0.5)
    gap = scanner.rect_distance(origins[:, :2], room.obstacles)
    assert np.all((gap >= 0.35) & (gap <= 0.85)), gap
    far = scanner.place_scanners(empty_room(8.0, 6.0, 2.7), 2, np.random.default_rng(0))
    assert np.linalg.norm(far[0, :2] - far[1, :2]) > 3.0  # no furniture: the whole floor


def test_rect_distance_is_the_distance_to_the_nearest_rectangle() -> None:
    rects = np.array([[0.0, 0.0, 1.0, 1.0], [3.0, 0.0, 4.0, 2.0]])
    xy = np.array([[0.5, 0.5], [2.0, 0.5], [1.0 + 0.3, 1.0 + 0.4], [5.0, 3.0]])
    np.testing.assert_allclose(scanner.rect_distance(xy, rects),
                               [0.0, 1.0, 0.5, np.hypot(1.0, 1.0)])
    assert np.isinf(scanner.rect_distance(xy, np.empty((0, 4)))).all()


def test_camera_looks_down_at_furniture_groups_from_close_by() -> None:
    layout = sample_layout("office", np.random.default_rng(2))
    centres, targets = rgbd.camera_path(layout, 200, np.random.default_rng(0))
    view = targets - centres
    dist = np.linalg.norm(view, axis=1)
    pitch = np.degrees(np.arcsin(-view[:, 2] / dist))
    held = (centres[:, 2] > 0.9 + 1e-9) & (centres[:, 2] < 1.9 - 1e-9)  # height not clipped
    w, d, _ = layout.size
    moved = ((centres[:, 0] <= 0.3 + 1e-9) | (centres[:, 0] >= w - 0.3 - 1e-9)
             | (centres[:, 1] <= 0.3 + 1e-9) | (centres[:, 1] >= d - 0.3 - 1e-9))
    free = held & ~moved
    assert free.sum() > 50
    # unmoved frames: 0.8-2 m along the line of sight (snapped ones may be anywhere)
    inside = (dist[free] >= 0.8 - 1e-6) & (dist[free] <= 2.0 + 1e-6)
    looking_down = (pitch[free] >= 20 - 1e-6) & (pitch[free] <= 45 + 1e-6)
    assert inside.mean() > 0.8 and looking_down.mean() > 0.8
    objects = layout.objects
    on_furniture = ((targets[:, None, :2] >= objects[None, :, :2] - 1.0)
                    & (targets[:, None, :2] <= objects[None, :, 2:4] + 1.0)).all(2).any(1)
    assert on_furniture.mean() > 0.9


def test_fusion_keeps_well_seen_voxels() -> None:
    """The fused points are drawn by fusion weight: a surface seen by every frame keeps
    a larger share than its share of the voxels."""
    rng = np.random.default_rng(0)
    seen_often = np.repeat(rng.uniform(0, 1, (500, 3)) * [1, 1, 0], 8, axis=0)
    glimpsed = rng.uniform(0, 1, (500, 3)) * [1, 1, 0] + [2.0, 0.0, 0.0]
    xyz = np.concatenate([seen_often, glimpsed]).astype(np.float32)
    instances = np.r_[np.zeros(len(seen_often), np.int64), np.ones(len(glimpsed), np.int64)]
    normals = np.tile(np.float32([0, 0, 1]), (len(xyz), 1))
    _, _, _, part = rgbd._fuse(xyz, normals, np.zeros_like(xyz), instances, instances, 400,
                               np.random.default_rng(1))
    assert len(part) == 400
    assert (part == 0).mean() > 0.7  # uniform over the (about equal) voxels would give 0.5


def test_placers_and_placements_are_the_same_rules() -> None:
    assert set(placers.PLACERS) == set(PLACEMENTS)


def test_statistics_count_what_the_layouts_and_clouds_hold() -> None:
    stats = room_statistics(1, seed=5, points=1500, progress=False)
    office = stats["office"]
    s = SCENE_NAMES.index("office")
    layout_labels = _layout(s, room_seed(5, s, 1), check_room_params(points=1500)).instance_labels
    assert office["instances"] == len(layout_labels)
    assert office["instances_per_class"]["chair"] == layout_labels.count(C["chair"])
    for capture in ("scanner", "rgbd"):
        cloud = generate_room("office", room_seed(5, s, 1), points=1500, capture=capture)
        share = np.bincount(cloud.labels, minlength=len(CLASSES)) / len(cloud)
        assert office[capture]["share"]["ceiling"] == pytest.approx(share[C["ceiling"]])
        assert office[capture]["furniture"] == pytest.approx(share[FURNITURE_IDS].sum())
    text = statistics_tables(stats)
    assert "| office | " in text and "Share of points per class, rgbd:" in text


# --- RGB-D capture ----------------------------------------------------------------------


def test_rgbd_gives_the_asked_points_and_sees_less_ceiling() -> None:
    ceiling = {"scanner": 0.0, "rgbd": 0.0}
    for seed in (0, 1):
        for capture in ceiling:
            cloud = generate_room("office", seed, points=4000, capture=capture, views=24)
            assert len(cloud) == 4000
            assert cloud.labels.min() >= 0 and cloud.labels.max() < len(CLASSES)
            np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-4)
            ceiling[capture] += (cloud.labels == C["ceiling"]).mean()
    assert ceiling["rgbd"] < 0.5 * ceiling["scanner"]


def test_rgbd_fusion_spaces_points_evenly() -> None:
    """Voxel fusion: nearest-neighbour gaps vary far less than a raw scan's."""
    spread = {}
    for capture, even in (("scanner", 0.0), ("rgbd", 0.0)):
        cloud = generate_room("bedroom", 2, points=6000, capture=capture, even=even, views=30)
        gaps = cKDTree(cloud.xyz).query(cloud.xyz, k=2)[0][:, 1]
        spread[capture] = np.percentile(gaps, 90) / np.percentile(gaps, 10)
    assert spread["rgbd"] < 0.6 * spread["scanner"]


def test_rgbd_loses_specular_and_dark_surfaces() -> None:
    seen = {}
    for name, kw in (("matte", {}), ("glass", {"shine": 0.9}),
                     ("dark", {"color": (10.0, 10.0, 10.0)})):
        room = empty_room(5.0, 4.0, 2.7)
        box = room.add_box((2.5, 2.0, 0.2), (1.2, 1.2, 0.4), "other", **kw)
        cloud = capture_rgbd(room, points=3000, views=20, noise=0.0,
                             rng=np.random.default_rng(0))
        seen[name] = (cloud.instances == box).mean()
    assert seen["matte"] > 0.05
    assert seen["glass"] < 0.4 * seen["matte"] and seen["dark"] < 0.4 * seen["matte"]


def test_rgbd_depth_noise() -> None:
    room = empty_room(5.0, 4.0, 2.7)
    quiet = capture_rgbd(room, points=3000, views=20, noise=0.0, rng=np.random.default_rng(1))
    floor = quiet.xyz[quiet.labels == C["floor"]]
    assert len(floor) > 300 and np.abs(floor[:, 2]).max() < 1e-5  # fused means of z = 0
    noisy = capture_rgbd(room, points=3000, views=20, noise=0.01, rng=np.random.default_rng(1))
    floor = noisy.xyz[noisy.labels == C["floor"]]
    assert 1e-3 < floor[:, 2].std() < 0.02


# --- density evening ---------------------------------------------------------------------


def test_even_out_strength_zero_is_uniform_and_one_evens_cells() -> None:
    rng = np.random.default_rng(0)
    dense = rng.uniform(0.0, 0.99, (1000, 3))  # one cell of 1 m
    sparse = np.repeat(np.arange(1, 11), 10)[:, None] + rng.uniform(0.0, 0.99, (100, 3))
    xyz = np.concatenate([dense, sparse])  # and ten cells of 10 points each
    even = scanner.even_out(xyz, 22, 1.0, 1.0, np.random.default_rng(1))
    assert len(np.unique(even)) == 22 and (np.diff(even) > 0).all()
    assert (even < 1000).sum() <= 6  # about 2 of 22 for 11 equally weighted cells
    flat = [scanner.even_out(xyz, 22, 0.0, 1.0, np.random.default_rng(s)) for s in range(20)]
    assert np.mean([(f < 1000).mean() for f in flat]) == pytest.approx(1000 / 1100, abs=0.05)
    assert len(scanner.even_out(xyz, 0, 1.0, 1.0, rng)) == 0


def test_evening_lowers_the_scanner_ceiling_share() -> None:
    shares = [np.mean([(generate_room("parlor", s, points=4000, even=e).labels == C["ceiling"])
                       .mean() for s in (0, 1)]) for e in (0.0, 1.0)]
    assert shares[1] < 0.8 * shares[0]


# --- yaw -------------------------------------------------------------------------------------


def test_yaw_turns_the_room_about_the_vertical() -> None:
    flat = generate_room("office", 4, points=2000)
    layout = sample_layout("office", np.random.default_rng(np.random.SeedSequence([4, 3])
                                                          .spawn(4)[0]))
    w, d, _ = layout.size
    turned = generate_room("office", 4, points=2000, yaw=90)
    np.testing.assert_array_equal(turned.xyz[:, 2], flat.xyz[:, 2])  # the floor stays at 0
    np.testing.assert_allclose(turned.xyz[:, 0], d - flat.xyz[:, 1], atol=1e-4)
    np.testing.assert_allclose(turned.xyz[:, 1], flat.xyz[:, 0], atol=1e-4)
    np.testing.assert_allclose(turned.normals[:, :2], np.column_stack(
        [-flat.normals[:, 1], flat.normals[:, 0]]), atol=1e-5)
    np.testing.assert_array_equal(turned.labels, flat.labels)
    random = generate_room("office", 4, points=2000, yaw="random")
    again = generate_room("office", 4, points=2000, yaw="random")
    np.testing.assert_array_equal(random.xyz, again.xyz)
    radius = np.hypot(*(flat.xyz[:, :2] - [w / 2, d / 2]).T)
    assert not np.allclose(random.xyz, flat.xyz)
    assert random.xyz[:, :2].min() > -0.15
    centre = random.xyz[:, :2].max(0) / 2 + random.xyz[:, :2].min(0) / 2
    np.testing.assert_allclose(np.sort(np.hypot(*(random.xyz[:, :2] - centre).T)),
                               np.sort(radius), atol=0.2)


def test_rotate_room_full_turn_is_identity() -> None:
    cloud = generate_room("parlor", 1, points=500)
    back = rotate_room(cloud, 360.0, (6.0, 5.0, 3.0))
    np.testing.assert_allclose(back.xyz, cloud.xyz, atol=1e-4)


# --- determinism and disk ------------------------------------------------------------------


def test_rgbd_is_deterministic_and_reads_back(tmp_path: Path) -> None:
    kw = {"points": 1500, "capture": "rgbd", "views": 12, "yaw": "random", "progress": False}
    a = write_benchmark(tmp_path / "a", 1, seed=3, **kw)
    b = write_benchmark(tmp_path / "b", 1, seed=3, **kw)
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    match, mismatch, errors = filecmp.cmpfiles(a, b, [str(f) for f in files], shallow=False)
    assert mismatch == [] and errors == [] and len(match) == len(files) > 12
    config = json.loads((a / "synth_config.json").read_text())
    assert config["room_params"]["capture"] == "rgbd" and config["room_params"]["yaw"] == "random"
    record = config["rooms"][0]
    made = generate_room(record["scene"], record["seed"], index=1, points=1500, capture="rgbd",
                         views=12, yaw="random")
    read = read_s3dis_room(a / record["room"])
    assert len(read) == len(made) == 1500
    np.testing.assert_array_equal(np.sort(read.labels), np.sort(made.labels))
    np.testing.assert_allclose(np.sort(read.xyz[:, 2]), np.sort(made.xyz[:, 2]), atol=6e-4)


# --- bad knobs and CLI ------------------------------------------------------------------------


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"capture": "lidar"}, r"capture must be one of scanner, rgbd, got 'lidar'"),
    ({"yaw": "north"}, r"yaw must be an angle in degrees or 'random', got None"),
    ({"yaw": float("nan")}, r"yaw must be an angle in degrees or 'random', got nan"),
    ({"yaw": True}, r"yaw must be an angle in degrees or 'random', got True"),
    ({"views": 0}, r"views must be an integer >= 1 and <= 2000, got 0"),
    ({"views": 2.5}, r"views must be an integer >= 1 and <= 2000, got 2.5"),
    ({"even": 1.5}, r"even must be a number in \[0, 1\], got 1.5"),
    ({"even": "max"}, r"even must be a number in \[0, 1\], got 'max'"),
])
def test_new_knobs_reject_bad_values(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        generate_room("office", 0, points=100, **kwargs)


def test_scan_layout_rejects_a_bad_evening() -> None:
    with pytest.raises(InputError, match=r"even must be a number in \[0, 1\], got -0.5"):
        scanner.scan_layout(empty_room(4.0, 3.0, 2.5), [[2.0, 1.5, 1.5]], points=10, even=-0.5)


def test_cli_rgbd_room_with_yaw_round_trips(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "room.ply"
    rc = main(["synth", "--one", "parlor", "--seed", "2", "--out", str(path), "--points", "1200",
               "--capture", "rgbd", "--views", "10", "--yaw", "30"])
    assert rc == 0 and "wrote parlor_1 (1,200 points" in capsys.readouterr().out
    made = generate_room("parlor", 2, points=1200, capture="rgbd", views=10, yaw=30.0)
    np.testing.assert_array_equal(read_cloud(path).xyz, made.xyz)


def test_cli_data_set_records_the_knobs(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    rc = main(["--quiet", "synth", "--out", str(out), "--rooms", "1", "--points", "600",
               "--yaw", "random", "--even", "0.3"])
    assert rc == 0
    params = json.loads((out / "synth_config.json").read_text())["room_params"]
    assert params["yaw"] == "random" and params["even"] == 0.3 and params["capture"] == "scanner"


def test_cli_stats_prints_and_saves_tables(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "stats.json"
    rc = main(["--quiet", "synth", "--stats", "--rooms", "1", "--points", "800", "--out", str(path)])
    text = capsys.readouterr().out
    assert rc == 0 and "| restaurant |" in text and "Share of points per class, scanner:" in text
    stats = json.loads(path.read_text())
    assert set(SCENE_NAMES) <= set(stats) and stats["params"]["points"] == 800


@pytest.mark.parametrize(("args", "code", "message"), [
    (["--one", "office", "--out", "{tmp}/x.ply", "--yaw", "abc"], 2,
     "expected an angle in degrees or 'random', got 'abc'"),
    (["--one", "office", "--out", "{tmp}/x.ply", "--capture", "sonar"], 2, "invalid choice"),
    (["--one", "office", "--out", "{tmp}/x.ply", "--views", "0", "--capture", "rgbd"], 1,
     "views must be an integer >= 1 and <= 2000, got 0"),
    (["--one", "office", "--out", "{tmp}/x.ply", "--even", "2"], 1,
     "even must be a number in [0, 1], got 2.0"),
    (["--rooms", "1"], 1, "--out is required"),
])
def test_cli_rejects_bad_knobs_in_one_line(args: list[str], code: int, message: str,
                                           tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    try:
        rc = main(["synth", *args])
    except SystemExit as exc:  # argparse
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == code and message in err
    if code == 1:
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.ply").exists()

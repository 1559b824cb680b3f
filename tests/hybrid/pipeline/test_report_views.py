"""Where the model fails, made visible: error colouring, truth beside prediction, the
cut-away of the walls nearest the camera, and one segment colouring for `hybrid segment`
and `hybrid label`."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from dataclasses import replace

import cv2
import numpy as np
import pytest

from hybrid.cli.main import main
from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import read_fields
from hybrid.data.taxonomy import DEFAULT_TAXONOMY as T
from hybrid.report.colors import (
    CORRECT_COLOR,
    ERROR_COLOR,
    UNLABELLED_COLOR,
    class_colors,
    error_colors,
    segment_colors,
)
from hybrid.report.html import render_html
from hybrid.report.outputs import write_outputs
from hybrid.report.views import (
    cutaway_mask,
    paint,
    project,
    render,
    render_panels,
    structure_mask,
)

NODE = shutil.which("node")
WALL, CEILING, FLOOR, CHAIR, WINDOW = (T.class_index(c) for c in
                                       ("wall", "ceiling", "floor", "chair", "window"))


def box_room(n_side: int = 400, seed: int = 0) -> LabeledCloud:
    """A 4 x 3 x 2.5 m room: four walls, floor, ceiling and a chair block in the middle."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(0, 1, (7, n_side, 3))
    parts = [
        (np.c_[np.zeros(n_side), 3 * u[0, :, 1], 2.5 * u[0, :, 2]], WALL),      # x = 0 (near)
        (np.c_[4 * u[1, :, 0], np.zeros(n_side), 2.5 * u[1, :, 2]], WALL),      # y = 0 (near)
        (np.c_[np.full(n_side, 4.0), 3 * u[2, :, 1], 2.5 * u[2, :, 2]], WALL),  # x = 4 (far)
        (np.c_[4 * u[3, :, 0], np.full(n_side, 3.0), 2.5 * u[3, :, 2]], WALL),  # y = 3 (far)
        (np.c_[4 * u[4, :, 0], 3 * u[4, :, 1], np.zeros(n_side)], FLOOR),
        (np.c_[4 * u[5, :, 0], 3 * u[5, :, 1], np.full(n_side, 2.5)], CEILING),
        (np.c_[0.5, 0.4, 0] + u[6] * [0.6, 0.6, 0.9], CHAIR),  # by the near corner
    ]
    xyz = np.concatenate([p for p, _ in parts]).astype(np.float32)
    labels = np.repeat([c for _, c in parts], n_side)
    side = np.repeat(np.arange(len(parts)), n_side)
    return LabeledCloud(xyz, rgb=class_colors(labels, T), labels=labels,
                        instances=side, name="box")


def test_error_colours_exactly_where_prediction_differs():
    rng = np.random.default_rng(1)
    truth = rng.integers(-1, 15, 500)
    predicted = np.where(rng.random(500) < 0.6, truth, rng.integers(0, 15, 500))
    predicted[truth < 0] = 3
    colours = error_colors(predicted, truth)
    wrong = (predicted != truth) & (truth >= 0)
    right = (predicted == truth) & (truth >= 0)
    assert wrong.any() and right.any() and (truth < 0).any()
    assert (colours[wrong] == ERROR_COLOR).all()
    assert (colours[right] == CORRECT_COLOR).all()
    assert (colours[truth < 0] == UNLABELLED_COLOR).all()
    with pytest.raises(ValueError, match="must have the same shape, got"):
        error_colors(predicted[:3], truth)


def test_class_colours_grey_the_unlabelled():
    colours = class_colors(np.array([0, -1, 14]), T)
    np.testing.assert_array_equal(colours, [T.colors[0], UNLABELLED_COLOR, T.colors[14]])


def test_structure_follows_the_truth_where_there_is_one():
    predicted = np.array([WALL, WALL, CHAIR, CEILING, CHAIR])
    truth = np.array([WALL, WINDOW, WALL, -1, -1])
    # a true window predicted as wall stays in view; a true wall predicted as chair goes;
    # unlabelled points fall back on the prediction
    np.testing.assert_array_equal(structure_mask(T, predicted, truth),
                                  [True, False, True, True, False])
    np.testing.assert_array_equal(structure_mask(T, predicted), [True, True, False, True, False])


def test_cutaway_removes_the_near_walls_and_keeps_the_furniture():
    room = box_room()
    structure = structure_mask(T, room.labels, room.labels)
    keep = cutaway_mask(room.xyz, "perspective", structure)
    side = room.instances
    below = room.xyz[:, 2] <= 0.85 * 2.5  # the ceiling cut-away
    assert keep[side == 6].all() and keep[side == 4].all()  # chair and floor stay
    assert not keep[side == 0].any()  # the x = 0 wall, in front of the camera
    # the y = 0 wall goes but for its end by the far corner (x > 2 + 1.5 * 1.1 / 0.9)
    near_y = side == 1
    assert 0.9 < 1 - keep[near_y].mean() < 1
    # every wall point goes exactly where it stands on the camera's side of the vertical
    # plane through the centre (2, 1.5), facing the camera at (-0.9, -1.1) from it
    walls = side < 4
    camera_side = (room.xyz[:, :2] - [2, 1.5]) @ [-0.9, -1.1] > 0
    np.testing.assert_array_equal(keep[walls], (below & ~camera_side)[walls])
    for far in (2, 3):
        assert keep[side == far].sum() > 0.9 * below[side == far].sum()
    assert not keep[side == 5].any()
    # without a structure mask only the ceiling goes; the top view never cuts walls
    np.testing.assert_array_equal(cutaway_mask(room.xyz, "perspective"), below)
    np.testing.assert_array_equal(cutaway_mask(room.xyz, "top", structure), below)
    with pytest.raises(ValueError, match="unknown view 'side'; expected one of top, perspective"):
        cutaway_mask(room.xyz, "side")


def test_cutaway_shows_the_chair_in_the_perspective_view():
    # walls dense enough for the small image's 2x2 splats to be opaque
    room = box_room(n_side=10000)
    colours = class_colors(room.labels, T)
    structure = structure_mask(T, room.labels, room.labels)
    chair = np.array(T.colors[CHAIR], np.uint8)

    def chair_pixels(image):
        return int((image == chair).all(axis=-1).sum())

    size = (200, 150)
    hidden = chair_pixels(render(room.xyz, colours, "perspective", size))
    shown = chair_pixels(render(room.xyz, colours, "perspective", size, structure=structure))
    # the cut also re-frames the view a little (fewer points to fit), far less than this
    assert shown > 2.5 * hidden


def test_panels_share_one_camera():
    room = box_room()
    a, b = class_colors(room.labels, T), error_colors(room.labels, room.labels)
    image = render_panels(room.xyz, [("truth", a), ("errors", b)], size=(320, 240))
    assert image.shape == (240, 640, 3)
    painted_a = (render(room.xyz, a, size=(320, 240)) != 255).any(-1)
    painted_b = (image[:, 320:] != 255).any(-1)
    # the same pixels are painted (the titles aside)
    assert (painted_a[60:] == painted_b[60:]).all()


def test_splat_is_a_z_buffer_of_2x2_splats():
    from hybrid.report.views import _splat

    rng = np.random.default_rng(11)
    n, width, height = 400, 9, 7
    px, py = rng.integers(-2, width + 1, n), rng.integers(-2, height + 1, n)
    depth = rng.integers(0, 6, n).astype(np.float64)  # many equal depths: ties matter
    index = np.sort(rng.choice(10 * n, n, replace=False))
    winner = np.full((height, width), -1, np.int64)
    _splat(px, py, depth, index, winner, np.full((height, width), np.inf))
    for y in range(height):  # brute force: the nearest covering point, the later at a tie
        for x in range(width):
            cover = np.flatnonzero((px <= x) & (x <= px + 1) & (py <= y) & (y <= py + 1))
            if len(cover) == 0:
                assert winner[y, x] == -1
                continue
            nearest = cover[depth[cover] == depth[cover].min()]
            assert winner[y, x] == index[nearest[-1]]


def test_projection_hides_points_behind_others_and_serves_every_colouring():
    rng = np.random.default_rng(5)
    xyz = rng.uniform([0, 0, 0], [4, 3, 2.5], (300, 3))
    xyz[:50, 2] = rng.uniform(0.5, 1.5, 50)  # below the ceiling cut-away
    # a twin 10 cm under each of the first 50 points: same pixels, farther from the top
    # camera, so always overwritten by its twin (other points may cover both)
    xyz = np.vstack([xyz, xyz[:50] - [0, 0, 0.1]])
    winner = project(xyz, "top", (64, 48))
    assert winner.shape == (48, 64) and winner.min() == -1 and winner.max() < len(xyz)
    shown = set(np.unique(winner[winner >= 0]).tolist())
    assert shown and not shown & set(range(300, 350))
    structure = rng.random(len(xyz)) < 0.5
    for view in ("top", "perspective"):
        winner = project(xyz, view, (64, 48), structure=structure)
        for colours in (rng.integers(0, 256, (len(xyz), 3), dtype=np.uint8),
                        np.zeros((len(xyz), 3), np.uint8)):
            image = paint(winner, colours, background=7)
            np.testing.assert_array_equal(image[winner >= 0], colours[winner[winner >= 0]])
            assert (image[winner < 0] == 7).all()
            np.testing.assert_array_equal(
                image, render(xyz, colours, view, (64, 48), background=7, structure=structure))
        panels = [("a", colours), ("b", 255 - colours)]
        np.testing.assert_array_equal(
            render_panels(xyz, panels, view, (64, 48), structure=structure, winner=winner),
            render_panels(xyz, panels, view, (64, 48), structure=structure))
    assert (project(xyz[:0], "top", (8, 6)) == -1).all()


def _cloud_data(page: str) -> dict:
    block = re.search(r'<script id="cloud-data" type="application/json">(.*?)</script>',
                      page, re.S)
    return json.loads(block.group(1))


def _decoded(cloud: dict, key: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(cloud[key]), np.uint8).reshape(-1, 3)


def test_html_has_truth_and_errors_only_with_labels(labeler, room):
    result = labeler.label(room)
    report = result.to_report(room)
    class_rgb = class_colors(result.labels, T)
    seg_rgb = segment_colors(result.segment_ids)
    plain = render_html(report, room.xyz, class_rgb, seg_rgb)
    assert 'id="view-truth"' not in plain and 'id="by-error"' not in plain
    assert "truth_rgb" not in _cloud_data(plain)
    truth_rgb = class_colors(room.labels, T)
    error_rgb = error_colors(result.labels, room.labels)
    page = render_html(report, room.xyz, class_rgb, seg_rgb, truth_rgb=truth_rgb,
                       error_rgb=error_rgb)
    assert 'id="view-truth"' in page and 'id="by-error"' in page
    cloud = _cloud_data(page)
    np.testing.assert_array_equal(_decoded(cloud, "truth_rgb"), truth_rgb)
    np.testing.assert_array_equal(_decoded(cloud, "error_rgb"), error_rgb)
    with pytest.raises(ValueError, match="truth_rgb and error_rgb go together"):
        render_html(report, room.xyz, class_rgb, seg_rgb, truth_rgb=truth_rgb)


def test_outputs_with_and_without_labels(tmp_path, labeler, room):
    result = labeler.label(room)
    report = result.to_report(room)
    paths = write_outputs(tmp_path / "labelled", room, result, source="office_3.ply", html=True,
                          report=report)
    written = json.loads(paths["report"].read_text())
    assert written["timings"]["write"] == report["timings"]["write"] > 0
    for view in ("top", "perspective"):
        compare = cv2.imread(str(paths[f"png_{view}_compare"]))
        assert compare.shape == (600, 2400, 3)
    page = paths["html"].read_text()
    cloud = _cloud_data(page)
    np.testing.assert_array_equal(_decoded(cloud, "error_rgb"),
                                  error_colors(result.labels, room.labels))
    structure = np.frombuffer(base64.b64decode(cloud["structure"]), np.uint8).astype(bool)
    np.testing.assert_array_equal(structure, structure_mask(T, result.labels, room.labels))

    unlabelled = replace(room, labels=None, instances=None)
    paths = write_outputs(tmp_path / "plain", unlabelled, result, source="office_3.ply",
                          html=True)
    assert not any("compare" in kind for kind in paths)
    assert 'id="view-truth"' not in paths["html"].read_text()


def test_one_segment_colouring_for_segment_and_label(tmp_path, labeler, room, room_file):
    out = tmp_path / "segments.ply"
    assert main(["--quiet", "segment", str(room_file), "--out", str(out)]) == 0
    fields = read_fields(out)
    pairs = set(zip(fields["segment"].tolist(), map(tuple, fields["rgb"].tolist()), strict=True))
    by_segment = dict(pairs)
    assert len(by_segment) == len(pairs)  # one colour per segment
    result = labeler.label(room)
    page = write_outputs(tmp_path / "label", room, result, source=room_file, png=False,
                         html=True)["html"].read_text()
    label_rgb = _decoded(_cloud_data(page), "segment_rgb")
    by_label = dict(zip(result.segment_ids.tolist(), map(tuple, label_rgb.tolist()),
                        strict=True))
    common = set(by_segment) & set(by_label)
    assert len(common) > 5
    assert all(by_segment[s] == by_label[s] for s in common)


# Runs the page's program with a minimal DOM: canvases record the pixels drawn.
NODE_DOM = r"""
const fs = require("fs");
const html = fs.readFileSync(process.argv[2], "utf8");
const data = id => html.match(new RegExp(`<script id="${id}" type="application/json">([\\s\\S]*?)</script>`))[1];
const ids = new Set([...html.matchAll(/id="([^"]+)"/g)].map(m => m[1]));
const elements = {};
function element(id) {
  if (!ids.has(id)) return null;
  if (!elements[id]) {
    const e = { id, innerHTML: "", textContent: "", checked: true, width: 90, height: 56,
                addEventListener() {}, dataset: {} };
    e.getContext = () => ({ createImageData: (w, h) => ({ data: new Uint8ClampedArray(w * h * 4) }),
                            putImageData: img => { e.pixels = Buffer.from(img.data).toString("base64"); } });
    elements[id] = e;
  }
  return elements[id];
}
global.document = { getElementById: id => id.endsWith("-data") ? { textContent: data(id) } : element(id),
                    createElement: () => ({}), body: { dataset: {} } };
global.window = { addEventListener() {} };
const program = [...html.matchAll(/<script>([\s\S]*?)<\/script>/g)][0][1];
eval(program);
const drawn = { "class": element("view").pixels, truth: element("view-truth") && element("view-truth").pixels };
if (element("by-error")) { element("by-error").onclick(); drawn.error = element("view").pixels; }
console.log(JSON.stringify(drawn));
"""


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_page_program_draws_truth_and_errors(tmp_path, labeler, room):
    result = labeler.label(room)
    paths = write_outputs(tmp_path, room, result, source="office_3.ply", png=False, html=True)
    script = tmp_path / "dom.js"
    script.write_text(NODE_DOM)
    done = subprocess.run([NODE, str(script), str(paths["html"])], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    drawn = {k: np.frombuffer(base64.b64decode(v), np.uint8).reshape(-1, 4)[:, :3]
             for k, v in json.loads(done.stdout).items()}

    def colours(image):
        painted = image[(image != 255).any(axis=1)]
        return {tuple(c) for c in np.unique(painted, axis=0).tolist()}

    truth = {tuple(c) for c in class_colors(room.labels, T).tolist()}
    # the truth view draws the true classes (the cut-away hides the ceiling)
    assert colours(drawn["truth"]) <= truth and len(colours(drawn["truth"])) >= 4
    assert colours(drawn["class"]) <= {tuple(T.colors[c]) for c in np.unique(result.labels)}
    # the untrained test model gets most points wrong, and some right
    assert (result.labels != room.labels).mean() > 0.5
    assert ERROR_COLOR in colours(drawn["error"])
    assert colours(drawn["error"]) <= {ERROR_COLOR, CORRECT_COLOR}

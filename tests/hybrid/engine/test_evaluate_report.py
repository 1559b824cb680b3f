"""The printed evaluation summary: per-class table and confusion matrix (rows = truth)
against a hand-computed three-class case."""

import numpy as np
import pytest

from hybrid.cli.evaluate import format_report
from hybrid.engine.evaluate import confusion_percent
from hybrid.metrics import segmentation_scores

# truth wall: 8 points (6 right, 2 as chair); chair: 4 (1 as wall, 3 right);
# door: absent from truth and prediction; table: 2 points, both predicted chair
NAMES = ("wall", "door", "chair", "table")
M = np.array([[6, 0, 2, 0],
              [0, 0, 0, 0],
              [1, 0, 3, 0],
              [0, 0, 2, 0]])


def _report():
    seg = {**segmentation_scores(M, NAMES).to_dict(), "confusion": M.tolist(),
           "confusion_percent": confusion_percent(M).tolist()}
    return {"split": "test", "rooms": [{}, {}], "points": 14, "seconds": 1.25, "seg": seg}


def test_confusion_percent_by_hand():
    np.testing.assert_allclose(confusion_percent(M), [[75, 0, 25, 0], [0, 0, 0, 0],
                                                      [25, 0, 75, 0], [0, 0, 100, 0]])


def test_printout_percent_by_hand():
    text = format_report(_report())
    # IoU: wall 6/(6+1+2) , chair 3/(3+4+1), table 0; mIoU over the 3 present classes
    iou = {"wall": 6 / 9, "chair": 3 / 8, "table": 0.0}
    lines = text.splitlines()
    assert lines[0] == "test: 2 rooms, 14 points, 1.2 s"
    assert lines[1] == (f"segmentation  oAcc {9 / 14:.4f}  mAcc {(0.75 + 0.75 + 0) / 3:.4f}  "
                        f"mIoU {sum(iou.values()) / 3:.4f}")
    assert lines[2:6] == ["  class           IoU    acc     points",
                          f"  wall         {iou['wall']:.4f} 0.7500          8",
                          f"  chair        {iou['chair']:.4f} 0.7500          4",
                          "  table        0.0000 0.0000          2"]
    assert lines[6:] == [
        "  confusion (rows = truth, columns = prediction, % of the true class's points)",
        "                wall chair table",
        "  wall            75    25     .",
        "  chair           25    75     .",
        "  table            .   100     .",
    ]


def test_printout_counts_and_none():
    counts = format_report(_report(), confusion="counts").splitlines()
    assert counts[-5:] == ["  confusion (rows = truth, columns = prediction, points)",
                           "                wall chair table",
                           "  wall             6     2     .",
                           "  chair            1     3     .",
                           "  table            .     2     ."]
    assert "confusion" not in format_report(_report(), confusion="none")


def test_small_shares_stay_visible():
    m = np.array([[999, 1], [0, 5]])
    seg = {**segmentation_scores(m, ("wall", "chair")).to_dict(), "confusion": m.tolist(),
           "confusion_percent": confusion_percent(m).tolist()}
    text = format_report({"split": "val", "rooms": [], "points": 1005, "seconds": 0.0,
                          "seg": seg})
    assert text.splitlines()[-2] == "  wall           100    <1"
    assert pytest.approx(confusion_percent(m)[0, 1]) == 0.1


def test_evaluate_writes_row_percentages():
    from test_evaluate import ColourOracle, _rooms

    from hybrid.engine.evaluate import evaluate

    report = evaluate(ColourOracle(), _rooms(), votes=1, n_points=50, batch_size=4)
    counts = np.array(report["seg"]["confusion"])
    percent = np.array(report["seg"]["confusion_percent"])
    truth = counts.sum(axis=1) > 0
    np.testing.assert_allclose(percent[truth].sum(axis=1), 100)
    np.testing.assert_allclose(percent[truth], 100 * counts[truth] / counts[truth].sum(1)[:, None])
    assert not percent[~truth].any()
    # the oracle calls every table (class 9) a wall (class 0)
    assert percent[9, 0] == 100


def test_scene_matrix_counts_rooms():
    m = np.array([[2, 1], [0, 3]])
    scene = {**segmentation_scores(m, ("bedroom", "office")).to_dict(), "confusion": m.tolist(),
             "confusion_percent": confusion_percent(m).tolist()}
    lines = format_report({"split": "test", "rooms": [{}] * 6, "points": 60, "seconds": 2.0,
                           "scene": scene}).splitlines()
    assert lines[1] == f"scene         oAcc {5 / 6:.4f}  mAcc {(2 / 3 + 1) / 2:.4f}  " \
                       f"mIoU {(2 / 3 + 3 / 4) / 2:.4f}"
    assert lines[2:] == ["  confusion (rows = truth, columns = prediction, % of the true "
                         "class's rooms)",
                         "               bedro offic",
                         "  bedroom         67    33",
                         "  office           .   100"]

import numpy as np
import pytest
import torch
from sklearn.metrics import confusion_matrix as sk_confusion
from sklearn.metrics import jaccard_score
from torch import nn

from hybrid.data.cloud import LabeledCloud
from hybrid.engine.checkpoint import save_checkpoint
from hybrid.engine.dataset import InputSpec
from hybrid.engine.evaluate import ConfusionAccumulator, evaluate, evaluate_checkpoint
from hybrid.errors import CheckpointError, InputError


class ColourOracle(nn.Module):
    """Reads the class from the red channel (label·10) but calls class 9 'wall' (0);
    always answers scene 3."""

    def __init__(self):
        super().__init__()
        self.w = nn.Parameter(torch.zeros(1))
        self.config = {"in_channels": 6}

    def forward(self, points):
        label = torch.round(points[..., 3] * 255 / 10).long()
        label = torch.where(label == 9, 0, label)
        seg = nn.functional.one_hot(label, 15).float() * 20 + self.w
        scene = torch.full((len(points), 6), -5.0)
        scene[:, 3] = 5
        return {"seg_logits": seg, "scene_logits": scene}


def _rooms():
    from _tiny import make_rooms

    rooms = []
    for room in make_rooms(2, n=120):
        rgb = room.rgb.copy()
        rgb[:, 0] = room.labels * 10
        labels = room.labels.copy()
        labels[:5] = -1  # unlabelled points are not scored
        rooms.append(LabeledCloud(xyz=room.xyz, rgb=rgb, labels=labels, scene=room.scene,
                                  name=room.name))
    return rooms


def test_scores_against_sklearn():
    rooms = _rooms()
    report = evaluate(ColourOracle(), rooms, votes=2, n_points=50, batch_size=4)
    truth = np.concatenate([r.labels for r in rooms])
    keep = truth >= 0
    pred = np.where(truth == 9, 0, truth)[keep]
    truth = truth[keep]
    want = sk_confusion(truth, pred, labels=np.arange(15))
    np.testing.assert_array_equal(report["seg"]["confusion"], want)
    assert report["seg"]["oacc"] == pytest.approx((truth == pred).mean())
    present = np.union1d(truth, pred)
    iou = jaccard_score(truth, pred, labels=present, average=None)
    assert report["seg"]["miou"] == pytest.approx(iou.mean())
    assert report["seg"]["iou"]["table"] == 0.0 and report["seg"]["iou"]["bed"] is None
    scenes = [r.scene for r in rooms]
    assert report["scene"]["oacc"] == pytest.approx(np.mean(np.array(scenes) == 3))
    assert report["scene"]["confusion"][0][3] == scenes.count(0)
    assert [r["pred_scene"] for r in report["rooms"]] == ["office"] * len(rooms)
    assert report["rooms"][0]["scene_probs"]["office"] > 0.99
    assert report["points"] == sum(map(len, rooms))
    assert report["settings"] == {"votes": 2, "n_points": 50, "seed": 0, "max_points": None,
                                  "matmul_precision": "highest"}


def test_accumulator_pairs_and_skips():
    acc = ConfusionAccumulator(3, 2)
    acc.add(seg_true=np.array([0, 1, -1]), seg_probs=np.eye(3)[[0, 2, 1]])
    assert acc.has_seg and not acc.has_scene
    np.testing.assert_array_equal(acc.seg, [[1, 0, 0], [0, 0, 1], [0, 0, 0]])
    assert acc.summary() == {"seg_oacc": 0.5, "seg_miou": pytest.approx(1 / 3)}
    acc.add(scene_true=torch.tensor([1]), scene_probs=torch.tensor([[0.2, 0.8]]))
    assert acc.summary()["scene_oacc"] == 1.0


def test_evaluate_errors():
    with pytest.raises(InputError, match="no rooms to evaluate"):
        evaluate(ColourOracle(), [])
    with pytest.raises(InputError, match="rooms without point labels cannot be scored"):
        evaluate(ColourOracle(), [LabeledCloud(xyz=np.zeros((3, 3)), name="bare")])


def test_evaluate_checkpoint(tmp_path):
    from _tiny import TINY, TinyDual

    from hybrid.data.loaders.s3dis import write_s3dis_room
    from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy

    rooms = _rooms()
    data = tmp_path / "data"
    for i, room in enumerate(rooms):
        write_s3dis_room(data / "Area_1" / f"{room.scene_name}_{i + 1}", room)
    (data / "splits.json").write_text('{"test": ["Area_1/bedroom_1", "Area_1/office_3"]}')
    model = TinyDual()
    assert model.config["type"] == TINY
    ckpt = save_checkpoint(tmp_path / "m.pt", model, taxonomy=DEFAULT_TAXONOMY,
                           input_spec=InputSpec(), train_config={"n_points": 64})
    report = evaluate_checkpoint(ckpt, data, "test", out=tmp_path / "r.json", votes=1)
    assert report["split"] == "test" and len(report["rooms"]) == 2
    assert report["settings"]["n_points"] == 64  # from the checkpoint's training config
    assert (tmp_path / "r.json").is_file()
    other = save_checkpoint(tmp_path / "o.pt", model, taxonomy=Taxonomy(scenes=("a", "b")),
                            input_spec=InputSpec())
    with pytest.raises(CheckpointError, match="but the data uses"):
        evaluate_checkpoint(other, data, "test")

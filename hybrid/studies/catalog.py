"""The studies: [Dual-task]'s comparisons and [DetSMRF]'s Table 2 as lists of cells.

A *cell* is one trained model: :class:`~hybrid.engine.config.TrainConfig` overrides on
top of the budget, and which element classes its rooms keep. A *row* of a study's
table reads one prediction array of one cell: the model's own predictions on the test
rooms (``evaluation="model"``: ``scene_model``, ``seg_model``) or those of the hybrid
pipeline built on it (``evaluation="pipeline"``: the four labelings ``seg_<mode>`` of
:data:`hybrid.pipeline.MODES`, the model's scene ``scene_model``, the scene after the
rules ``scene_rules`` and after the element likelihood ``scene_likelihood``). Cells with
the same content are trained once and shared by every study that uses them
([Dual-task]'s "Ours" row is the same model in Tables 2, 4, 6, 8, 10, 11 and 13).

The paper's figures are percentages as printed; ``acc`` holds the per-scene accuracy
columns (Tables 3, 5, 7, ...), keyed by this toolkit's scene names (the paper's
"saloon"/"restaurant" is ``restaurant``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hybrid.config import check_choice
from hybrid.errors import InputError

#: Element subsets a cell's rooms keep: every class, or only the classes that occur in
#: every scene type ([Dual-task] §5.3, :func:`hybrid.studies.runner.common_classes`).
ELEMENT_SUBSETS: tuple[str, ...] = ("all", "common")
#: Where a row's predictions come from.
EVALUATIONS: tuple[str, ...] = ("model", "pipeline")


@dataclass(frozen=True)
class Cell:
    """One trained model.

    Parameters
    ----------
    name : str
        Folder name stem of the cell (its content hash is appended).
    train : mapping, default={}
        TrainConfig overrides on top of the budget's (``{"model": "pointnet_cls"}``).
    elements : {"all", "common"}, default="all"
        ``"common"`` keeps only the points of the classes common to all scenes, in
        every split.
    """

    name: str
    train: Mapping[str, Any] = field(default_factory=dict)
    elements: str = "all"

    def __post_init__(self) -> None:
        check_choice(self.elements, "elements", ELEMENT_SUBSETS)


@dataclass(frozen=True)
class Row:
    """One row of a study table.

    Parameters
    ----------
    label : str
        The row's name in the table (the paper's, where it has one).
    cell : Cell
    key : str
        Prediction array of the cell: ``scene_model``, ``seg_model`` (model evaluation)
        or ``scene_model``, ``scene_rules``, ``scene_likelihood``, ``seg_<mode>`` (pipeline
        evaluation).
    evaluation : {"model", "pipeline"}, default="model"
    paper : mapping, optional
        The paper's figures (percent): summary metrics by name (``oacc``, ``macc``,
        ``miou``, ``micro_f``, ``macro_f``) and ``acc``, per-scene accuracies by scene.
    """

    label: str
    cell: Cell
    key: str
    evaluation: str = "model"
    paper: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        check_choice(self.evaluation, "evaluation", EVALUATIONS)


@dataclass(frozen=True)
class Study:
    """A comparison of the papers as a table of rows.

    Parameters
    ----------
    name : str
        CLI name (``hybrid study NAME``).
    title : str
    source : str
        The paper's tables it reproduces.
    task : {"scene", "seg"}
        Which truth the rows are scored against.
    metrics : tuple of str
        Summary columns (fields of :class:`hybrid.metrics.SegmentationScores`).
    per_class : bool
        Also a column per scene with its accuracy (the paper's single-scene tables).
    rows : tuple of Row
    note : str
        How the cells map onto the paper's experiment.
    """

    name: str
    title: str
    source: str
    task: str
    metrics: tuple[str, ...]
    per_class: bool
    rows: tuple[Row, ...]
    note: str = ""


# -- the cells ----------------------------------------------------------------------------

DUAL = Cell("dual-task")
SCENE_ONLY = Cell("dual-task-scene-only", {"model": {"type": "dual_task_pointnet2",
                                                     "tasks": ["scene"]}})
SEG_ONLY = Cell("dual-task-seg-only", {"model": {"type": "dual_task_pointnet2",
                                                 "tasks": ["seg"]}})
POINTNET_CLS = Cell("pointnet-cls", {"model": "pointnet_cls"})
POINTNET2_CLS = Cell("pointnet2-cls-msg", {"model": "pointnet2_cls_msg"})
POINTNET_SEG = Cell("pointnet-seg", {"model": "pointnet_seg"})
POINTNET2_SEG = Cell("pointnet2-seg-msg", {"model": "pointnet2_seg_msg"})
POINT_LOADING = Cell("dual-task-point-loading", {"loading": "point"})
FULL_TASK = Cell("dual-task-full-task", {"storage": "full_task"})
NLL = Cell("dual-task-nll", {"loss": "nll"})
CE_NLL = Cell("dual-task-ce-nll", {"loss": "ce+nll"})
COMMON_SCENE = Cell("common-scene-loading", elements="common")
COMMON_POINT = Cell("common-point-loading", {"loading": "point"}, elements="common")

_SCENES = ("bedroom", "parlor", "hospital", "restaurant", "office", "conference")


def _paper(oacc: float, macc: float, miou: float, *acc: float) -> dict:
    # a scene-table row: oAcc, Acc, mIoU, then the single-scene accuracies in the
    # paper's column order (bedroom, parlor, hospital, restaurant, office, conference)
    out: dict[str, Any] = {"oacc": oacc, "macc": macc, "miou": miou}
    if acc:
        out["acc"] = dict(zip(_SCENES, acc, strict=True))
    return out


OURS = _paper(76.5, 80.6, 72.2, 100, 66.7, 100, 50, 100, 66.7)
_SCENE_METRICS = ("oacc", "macc", "miou")

STUDIES: dict[str, Study] = {s.name: s for s in (
    Study("scene", "Indoor scene recognition: dual-task model vs single-task classifiers",
          "[Dual-task] Tables 2-3", "scene", _SCENE_METRICS, True, (
              Row("Ours (dual-task PointNet++)", DUAL, "scene_model", paper=OURS),
              Row("PointNet-cls", POINTNET_CLS, "scene_model",
                  paper=_paper(52.9, 56.9, 44.2, 73.7, 30.6, 100, 61.0, 89.1, 43.8)),
              Row("PointNet++-cls-msg", POINTNET2_CLS, "scene_model",
                  paper=_paper(64.7, 69.4, 55.0, 66.7, 33.3, 100, 50, 100, 66.7)),
          ), "The classifiers are trained from scratch on the same rooms (the paper "
             "fine-tunes them)."),
    Study("scene_only", "Scene recognition with the segmentation task on and off",
          "[Dual-task] Tables 11-12", "scene", _SCENE_METRICS, True, (
              Row("Scene recognition and semantic segmentation", DUAL, "scene_model",
                  paper=OURS),
              Row("Scene recognition only", SCENE_ONLY, "scene_model",
                  paper=_paper(70.6, 72.2, 61.1, 33.3, 33.3, 100, 100, 100, 66.7)),
          ), "Scene recognition only: the dual-task model built without its segmentation "
             "branch (model.tasks=[scene])."),
    Study("segmentation", "Semantic segmentation: dual-task model vs PointNet / PointNet++, "
          "with and without the MRF", "[Dual-task] Table 10", "seg", _SCENE_METRICS, False, (
              Row("PointNet", POINTNET_SEG, "seg_model", paper=_paper(75.9, 56.3, 45.3)),
              Row("PointNet++", POINTNET2_SEG, "seg_model", paper=_paper(80.1, 59.4, 50.7)),
              Row("PointNet-MRF", POINTNET_SEG, "seg_segment_mrf", "pipeline",
                  paper=_paper(76.3, 54.7, 44.1)),
              Row("PointNet++-MRF", POINTNET2_SEG, "seg_segment_mrf", "pipeline",
                  paper=_paper(81.3, 62.1, 53.9)),
              Row("Ours (dual-task PointNet++)", DUAL, "seg_model",
                  paper=_paper(98.9, 91.4, 87.8)),
              Row("Ours, segmentation only", SEG_ONLY, "seg_model"),
              Row("Ours + segment MRF (the hybrid)", DUAL, "seg_segment_mrf", "pipeline"),
          ), "The -MRF rows apply this toolkit's segment MRF ([DetSMRF]) to the baseline's "
             "probabilities; the paper's rows are other authors' MRFs. PointNet++ is the "
             "MSG segmentation model."),
    Study("loading", "Point-based vs scene-based data loading", "[Dual-task] Tables 4-5",
          "scene", _SCENE_METRICS, True, (
              Row("Scene-based", DUAL, "scene_model", paper=OURS),
              Row("Point-based", POINT_LOADING, "scene_model",
                  paper=_paper(71.2, 70.8, 53.3, 74.5, 43.1, 99.5, 60.7, 88.0, 59.1)),
          ), "Point-based: a scene label per point, the scene is the argmax of the mean "
             "per-point probability."),
    Study("storage", "Single-task vs full-task optimum model storage",
          "[Dual-task] Tables 6-7", "scene", _SCENE_METRICS, True, (
              Row("Single task optimum", DUAL, "scene_model", paper=OURS),
              Row("Full task optimum", FULL_TASK, "scene_model",
                  paper=_paper(70.6, 75.0, 61.1, 100, 33.3, 100, 50, 100, 66.7)),
          ), "Both cells train identically; they differ in which epoch's weights best.pt "
             "keeps, and best.pt is what is scored."),
    Study("rules", "Scene recognition with and without the scene-element rules",
          "[Dual-task] Tables 8-9", "scene", _SCENE_METRICS, True, (
              Row("Model only", DUAL, "scene_model", "pipeline", paper=OURS),
              Row("Model and association rule", DUAL, "scene_rules", "pipeline",
                  paper=_paper(82.4, 84.7, 77.8, 100, 66.7, 100, 75.0, 100, 66.7)),
              Row("Model and element likelihood", DUAL, "scene_likelihood", "pipeline"),
          ), "Rules mined from the cell's training rooms (rules.RuleMiner defaults); they "
             "see the elements of the default labeling (segment MRF). The likelihood row "
             "(rules.SceneLikelihood, w = 0.5; not in [Dual-task]) counts its detection "
             "rates in the same labeling of the val rooms."),
    Study("loss", "Loss variants", "[Dual-task] Tables 13-14", "scene", _SCENE_METRICS, True, (
        Row("Ours (cross-entropy)", DUAL, "scene_model", paper=OURS),
        Row("Nll Loss", NLL, "scene_model",
            paper=_paper(64.7, 69.4, 55.3, 66.7, 33.3, 100, 50, 100, 66.7)),
        Row("Cross Entropy + Nll", CE_NLL, "scene_model",
            paper=_paper(64.7, 70.8, 56.7, 66.7, 66.7, 100, 25.0, 100, 66.7)),
    ), "NLL on log-softmax is cross-entropy (hybrid.engine.losses): the rows can differ "
       "only by floating-point rounding in training."),
    Study("consistent", "Scene recognition when the element categories are consistent",
          "[Dual-task] Tables 15-16", "scene", _SCENE_METRICS, True, (
              Row("Point-based", COMMON_POINT, "scene_model",
                  paper=_paper(28.8, 26.3, 14.6, 49.5, 34.5, 15.3, 46.2, 5.4, 7.0)),
              Row("Scene-based", COMMON_SCENE, "scene_model",
                  paper=_paper(35.7, 35.6, 22.3, 80.0, 20.0, 40.0, 40.0, 0, 33.3)),
          ), "Every split keeps only the points of the classes present in at least 85 % of "
             "the training rooms of every scene, so only global features can tell the "
             "scenes apart."),
    Study("labelings", "The four labelings: point argmax, voxel MRF, segment argmax, "
          "segment MRF", "[DetSMRF] Table 2", "seg", ("micro_f", "macro_f", "oacc", "miou"),
          False, (
              Row("DetOnly (point argmax)", DUAL, "seg_point_argmax", "pipeline",
                  paper={"micro_f": 87.27, "macro_f": 90.33}),
              Row("Det3DMRF (voxel MRF)", DUAL, "seg_voxel_mrf", "pipeline",
                  paper={"micro_f": 96.41, "macro_f": 88.66}),
              Row("DetSOnly (segment argmax)", DUAL, "seg_segment_argmax", "pipeline",
                  paper={"micro_f": 93.75, "macro_f": 93.40}),
              Row("DetS3DMRF (segment MRF)", DUAL, "seg_segment_mrf", "pipeline",
                  paper={"micro_f": 98.40, "macro_f": 94.54}),
          ), "The paper's unaries are object detectors on RGB-D scenes with five object "
             "classes; here they are the dual-task model's probabilities (as `hybrid "
             "ablate`)."),
)}


def get_studies(names: list[str] | tuple[str, ...]) -> list[Study]:
    """The studies called ``names`` (``"all"``: every study), in the order given.

    Raises
    ------
    InputError
        No name, or an unknown one; the message lists the available studies.
    """
    available = ", ".join(STUDIES)
    if not names:
        raise InputError(f"name at least one study (or all); available: {available}")
    if "all" in names:
        return list(STUDIES.values())
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise InputError(f"unknown study {', '.join(map(repr, unknown))}; available: "
                         f"{available} (or all)")
    return [STUDIES[n] for n in dict.fromkeys(names)]

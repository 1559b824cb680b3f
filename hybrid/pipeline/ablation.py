"""The labelings of [DetSMRF] Table 2 and the scene accuracy of [Dual-task], with and
without rules, over a data split: one inference and one segmentation per room, every
mode scored from its own confusion matrix, and the calibration error (ECE) of the
class and scene probabilities."""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence

import numpy as np
from tqdm import tqdm

from hybrid.data.cloud import LabeledCloud
from hybrid.metrics import binned_calibration_error, calibrated_ece_reference, segmentation_scores
from hybrid.pipeline.config import MODES
from hybrid.pipeline.labeler import HybridLabeler, PreparedCloud

logger = logging.getLogger(__name__)


def evaluate_modes(labeler: HybridLabeler, rooms: Iterable[LabeledCloud],
                   modes: Sequence[str] = tuple(MODES), *, progress: bool = True,
                   prepared: Sequence[PreparedCloud] | None = None) -> dict:
    """Score every labeling mode and the scene decision on labeled rooms.

    Parameters
    ----------
    labeler : HybridLabeler
        Its rules (if any) give the scene "with rules" figures; its config gives every
        other parameter.
    rooms : iterable of LabeledCloud
        Rooms with point labels and a scene label.
    modes : sequence of str, default=all of :data:`MODES`
    progress : bool, default=True
        A progress bar over the rooms.
    prepared : sequence of PreparedCloud, optional
        :meth:`HybridLabeler.prepare` of each room (same order), to score another
        configuration without running inference and segmentation again.

    Returns
    -------
    dict
        ``modes``: per mode oacc, macc, miou, micro_f, macro_f, per-class iou, confusion,
        scene_oacc_rules (rules applied to that mode's labels); ``scene``: rooms,
        oacc_model (argmax of the model's scene probabilities), oacc_rules (rules on
        the default mode's labels, or on the first mode's), changed (decisions the rules
        changed), fixed / broken (changes that made a room right / wrong), changes (per
        changed room: room, truth, model and final scene, the rules' explanation);
        ``timings``: mean seconds per stage per room.
    """
    rooms = list(rooms)
    taxonomy = labeler.taxonomy
    c = taxonomy.n_classes
    confusion = {m: np.zeros((c, c), dtype=np.int64) for m in modes}
    scene_right_rules = dict.fromkeys(modes, 0)
    model_right = 0
    changes: list[dict] = []  # one record per scene the rules changed
    timings: dict[str, float] = {}
    point_conf, point_right, scene_conf, scene_right = [], [], [], []
    final_conf, final_right = [], []  # the corrected scene's posterior, where it has one
    scene_mode = "segment_mrf" if "segment_mrf" in modes else modes[0]
    for k, room in enumerate(tqdm(rooms, desc="rooms", unit="room",
                                  disable=not progress or None)):
        if room.scene < 0 or not room.has_labels:
            raise ValueError(f"room {room.name!r} has no scene or point labels to score")
        results = (labeler.label_modes(room, modes) if prepared is None
                   else labeler.label_prepared(room, prepared[k], modes))
        for mode, result in results.items():
            confusion[mode] += result.confusion(room.labels)
            scene_right_rules[mode] += result.scene == room.scene_name
        result = results[scene_mode]
        labeled = room.labels >= 0
        probs = result.point_probs[labeled]
        point_conf.append(probs.max(axis=1))
        point_right.append(probs.argmax(axis=1) == room.labels[labeled])
        right = result.model_scene == room.scene_name
        if result.scene_probs is not None:
            scene_conf.append(float(result.scene_probs.max()))
            scene_right.append(right)
        if result.correction is not None and result.correction.posterior:
            final_conf.append(max(result.correction.posterior))
            final_right.append(result.scene == room.scene_name)
        model_right += right
        if result.scene != result.model_scene:
            changes.append({"room": room.name, "truth": room.scene_name,
                            "model": result.model_scene, "final": result.scene,
                            "explanation": result.correction.explanation})
        for stage, seconds in result.timings.items():
            timings[stage] = timings.get(stage, 0.0) + seconds / len(rooms)
    reference = calibrated_ece_reference(scene_conf)
    report = {"modes": {}, "scene": {
        "rooms": len(rooms), "scene_mode": scene_mode,
        "oacc_model": model_right / len(rooms),
        "oacc_rules": scene_right_rules[scene_mode] / len(rooms),
        "changed": len(changes),
        "fixed": sum(c["final"] == c["truth"] for c in changes),
        "broken": sum(c["model"] == c["truth"] for c in changes), "changes": changes},
        "calibration": {
            "ece_class": binned_calibration_error(np.concatenate(point_conf),
                                                  np.concatenate(point_right)),
            "ece_scene": binned_calibration_error(scene_conf, scene_right),
            # the likelihood's or logistic scoring's posterior of the final scene
            "ece_scene_final": (binned_calibration_error(final_conf, final_right)
                                if final_conf and len(final_conf) == len(rooms) else None),
            # what sampling alone gives a perfectly calibrated model at this room count
            "ece_scene_reference": {"mean": reference[0], "p95": reference[1]},
            "class_temperature": labeler.config.calibration.class_temperature,
            "scene_temperature": labeler.config.calibration.scene_temperature,
            "file": labeler.config.calibration.file},
        "timings": timings}
    for mode in modes:
        scores = segmentation_scores(confusion[mode], taxonomy.classes)
        report["modes"][mode] = {
            "oacc": scores.oacc, "macc": scores.macc, "miou": scores.miou,
            "micro_f": scores.micro_f, "macro_f": scores.macro_f,
            "iou": {name: None if np.isnan(v) else float(v)
                    for name, v in zip(taxonomy.classes, scores.iou, strict=True)},
            "scene_oacc_rules": scene_right_rules[mode] / len(rooms),
            "confusion": confusion[mode].tolist()}
    return report


def format_table(report: dict) -> str:
    """The report as a plain-text table (one row per mode)."""
    lines = [f"{'mode':<16}{'oAcc':>8}{'mAcc':>8}{'mIoU':>8}{'microF':>8}{'macroF':>8}"]
    for mode, s in report["modes"].items():
        lines.append(f"{mode:<16}{s['oacc']:>8.4f}{s['macc']:>8.4f}{s['miou']:>8.4f}"
                     f"{s['micro_f']:>8.4f}{s['macro_f']:>8.4f}")
    sc = report["scene"]
    lines.append(f"scene oAcc over {sc['rooms']} rooms: model {sc['oacc_model']:.4f}, with rules "
                 f"{sc['oacc_rules']:.4f} ({sc['changed']} changed: {sc['fixed']} fixed, "
                 f"{sc['broken']} broken)")
    lines += [f"  {c['room']} (truth {c['truth']}): {c['explanation']}" for c in sc["changes"]]
    cal = report.get("calibration")
    if cal:
        lines.append(f"ECE (15 bins): classes {cal['ece_class']:.4f}, scenes "
                     f"{cal['ece_scene']:.4f} (temperatures {cal['class_temperature']:.3g} / "
                     f"{cal['scene_temperature']:.3g}, calibration {cal['file']})")
        ref = cal["ece_scene_reference"]
        lines.append(f"scene ECE of a perfectly calibrated model with these confidences "
                     f"({sc['rooms']} rooms): {ref['mean']:.4f} on average, "
                     f"{ref['p95']:.4f} at the 95th percentile")
        if cal.get("ece_scene_final") is not None:
            lines.append(f"ECE of the corrected scene's posterior: {cal['ece_scene_final']:.4f}")
    return "\n".join(lines)

"""Run studies: generate (or read) the data, train and evaluate every cell once, write
the tables.

Layout of the output folder::

    data/                       the generated synthetic set (absent with --data)
    cache/                      parsed rooms (npz)
    cells/<name>-<hash>/        one folder per cell: the training run (config.yaml,
                                metrics, best.pt, last.pt), cell.json,
                                predictions_model.npz, predictions_pipeline.npz,
                                rules.json (pipeline evaluation of a scene model)
    <study>.json, <study>.md    the tables

A cell folder's name ends in a hash of everything that defines its training (the
resolved TrainConfig without paths and device, the element subset, the data), so a
cell is found again by any study that uses it and by any later run. A cell that has
finished training is not trained again; one that stopped part-way resumes from
``last.pt``; predictions whose settings (votes, sample size, pipeline config) still
hold are not recomputed. ``overwrite=True`` retrains and re-evaluates the cells the
studies use.

Prediction files hold, over the test rooms in order: ``rooms`` (names), ``scene_true``
(R,) and the scene predictions (R,), ``seg_true`` (all points of all rooms, -1 =
unlabelled) and the per-point predictions; ``settings`` (a JSON string) says how they
were made. The tables are computed from these files only.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm.auto import tqdm

from hybrid.config import config_from_dict, config_to_dict
from hybrid.data.cloud import LabeledCloud
from hybrid.errors import InputError
from hybrid.fileio import atomic_path, write_json
from hybrid.studies.budget import Budget
from hybrid.studies.catalog import Cell, get_studies
from hybrid.studies.tables import build_table, write_table

if TYPE_CHECKING:
    from hybrid.engine.config import TrainConfig
    from hybrid.pipeline import PipelineConfig

logger = logging.getLogger(__name__)

#: TrainConfig fields left out of a cell's hash: where things are, not what is trained.
_NOT_HASHED = ("data_root", "cache_dir", "device", "num_workers")
#: Occurrence a class needs in every scene to count as common ([Dual-task] §3.3's 85 %).
COMMON_OCCURRENCE = 0.85
#: Weight of the likelihood scoring in the rules study (rules.SceneLikelihood's default; a
#: study's few val rooms, which give the rates, are too few to choose it as well).
STUDY_LIKELIHOOD_WEIGHT = 0.5


def run_studies(names: Sequence[str], out_dir: str | os.PathLike, *, budget: Budget | None = None,
                data: str | os.PathLike | None = None, overwrite: bool = False,
                progress: bool = True) -> dict[str, dict]:
    """Run the studies called ``names`` and write their tables into ``out_dir``.

    Parameters
    ----------
    names : sequence of str
        Study names of :data:`hybrid.studies.STUDIES`, or ``["all"]``.
    out_dir : path-like
        Output folder (see the module docstring); reused between runs as the cache.
    budget : Budget, optional
        Default: the ``small`` budget.
    data : path-like, optional
        A data set with train, val and test splits in any layout
        :func:`hybrid.engine.dataset.load_split` reads (S3DIS with ``splits.json``,
        ScanNet, ...); default:
        a synthetic set generated with the budget's ``rooms``, ``points`` and
        ``data_seed`` into ``out_dir/data``.
    overwrite : bool, default=False
        Retrain and re-evaluate every cell the studies use.
    progress : bool, default=True
        A tqdm bar over the cells (and the bars of training and evaluation).

    Returns
    -------
    dict
        The table of each study by name (as written to ``<study>.json``).

    Raises
    ------
    InputError
        Unknown study, a data folder without the three splits, bad budget values.
    """
    return StudyRunner(out_dir, budget=budget, data=data, overwrite=overwrite,
                       progress=progress).run(names)


class StudyRunner:
    """Train, evaluate and tabulate studies; see :func:`run_studies`.

    Attributes
    ----------
    trained_ : list of str
        Cell folders trained (or resumed) by the last :meth:`run`.
    evaluated_ : list of str
        ``"<cell folder>/<evaluation>"`` computed by the last :meth:`run`.
    """

    def __init__(self, out_dir: str | os.PathLike, *, budget: Budget | None = None,
                 data: str | os.PathLike | None = None, overwrite: bool = False,
                 progress: bool = True) -> None:
        self.out_dir = Path(out_dir)
        self.budget = budget or Budget()
        self.data = None if data is None else Path(data)
        self.overwrite = overwrite
        self.progress = progress

    def run(self, names: Sequence[str]) -> dict[str, dict]:
        """Run the studies ``names``; returns their tables by name."""
        studies = get_studies(list(names))
        self.trained_, self.evaluated_ = [], []
        root, identity = self._data()
        splits = {s: _load(root, s, self.out_dir / "cache") for s in ("train", "val", "test")}
        cells: dict[str, tuple[Cell, set[str]]] = {}
        for study in studies:
            for row in study.rows:
                key = self.cell_dir(row.cell, identity).name
                cells.setdefault(key, (row.cell, set()))[1].add(row.evaluation)
        bar = tqdm(cells.items(), desc="cells", unit="cell", disable=not self.progress or None)
        for key, (cell, evaluations) in bar:
            bar.set_postfix_str(cell.name)
            self._run_cell(self.out_dir / "cells" / key, cell, sorted(evaluations), splits,
                           identity)
        tables = {}
        meta = {"budget": config_to_dict(self.budget), "data": identity,
                "commit": code_version()}
        for study in studies:
            table = build_table(study, {row.label: self.cell_dir(row.cell, identity)
                                        for row in study.rows}, self.out_dir, meta,
                                taxonomy=splits["test"][0].taxonomy)
            write_table(table, self.out_dir / study.name)
            tables[study.name] = table
        return tables

    # -- cells --------------------------------------------------------------------------

    def train_config(self, cell: Cell) -> TrainConfig:
        """The :class:`~hybrid.engine.config.TrainConfig` of ``cell`` under this budget."""
        from hybrid.engine.config import TrainConfig

        # no periodic checkpoints: a study scores best.pt and resumes from last.pt
        return config_from_dict(TrainConfig, {**self.budget.train_overrides(), "save_every": 0,
                                              **cell.train})

    def cell_dir(self, cell: Cell, identity: dict) -> Path:
        """``out_dir/cells/<name>-<hash>``; the hash covers what defines the training."""
        config = config_to_dict(self.train_config(cell))
        content = {"train": {k: v for k, v in config.items() if k not in _NOT_HASHED},
                   "elements": cell.elements, "data": identity}
        digest = hashlib.sha1(json.dumps(content, sort_keys=True).encode()).hexdigest()[:10]
        return self.out_dir / "cells" / f"{cell.name}-{digest}"

    def _run_cell(self, folder: Path, cell: Cell, evaluations: list[str],
                  splits: dict[str, list[LabeledCloud]], identity: dict) -> None:
        from hybrid.engine.trainer import train

        config = self.train_config(cell)
        rooms = splits
        if cell.elements == "common":
            keep = common_classes(splits["train"])
            rooms = {name: [keep_classes(r, keep) for r in split] for name, split in splits.items()}
        info_path = folder / "cell.json"
        info = json.loads(info_path.read_text()) if info_path.is_file() else {}
        done = _epochs_done(folder)
        if self.overwrite or done < config.epochs:
            resume = not self.overwrite and done > 0
            logger.info("%s %s", "resuming" if resume else "training", folder.name)
            tic = time.perf_counter()
            train(config, folder, resume=resume, overwrite=self.overwrite,
                  train_rooms=rooms["train"], val_rooms=rooms["val"])
            info["train_seconds"] = time.perf_counter() - tic + (
                info.get("train_seconds", 0.0) if resume else 0.0)
            self.trained_.append(folder.name)
            for old in folder.glob("predictions_*.npz"):  # made by other weights
                old.unlink()
        checkpoint = folder / "best.pt" if (folder / "best.pt").is_file() else folder / "last.pt"
        info.update(name=cell.name, train=dict(cell.train), elements=cell.elements,
                    data=identity, checkpoint=checkpoint.name)
        if cell.elements == "common":
            info["classes_kept"] = [splits["train"][0].taxonomy.classes[c] for c in keep]
        for evaluation in evaluations:
            settings = self._settings(evaluation)
            path = folder / f"predictions_{evaluation}.npz"
            if path.is_file() and _stored_settings(path) == settings:
                continue
            tic = time.perf_counter()
            arrays = (self._evaluate_model if evaluation == "model" else self._evaluate_pipeline)(
                checkpoint, rooms, folder)
            with atomic_path(path) as tmp:
                np.savez_compressed(tmp, settings=np.array(json.dumps(settings, sort_keys=True)),
                                    **arrays)
            info.setdefault("eval_seconds", {})[evaluation] = time.perf_counter() - tic
            self.evaluated_.append(f"{folder.name}/{evaluation}")
        write_json(info_path, info)

    def _settings(self, evaluation: str) -> dict:
        # everything that changes the predictions of an evaluation, beside the weights
        settings = {"evaluation": evaluation, "votes": self.budget.votes,
                    "n_points": self.budget.n_points, "batch_size": self.budget.batch_size}
        if evaluation == "pipeline":
            settings["pipeline"] = config_to_dict(self._pipeline_config())
            settings["likelihood"] = {"weight": STUDY_LIKELIHOOD_WEIGHT,
                                      "detection": "fraction"}
        else:
            settings["max_points"] = self._pipeline_config().inference.max_points
        return json.loads(json.dumps(settings))

    def _pipeline_config(self) -> PipelineConfig:
        from hybrid.engine.distributed import resolve_device
        from hybrid.pipeline import PipelineConfig

        config = PipelineConfig()
        # the inference of the pipeline is the model evaluation's, so "Model only" rows
        # of both evaluations agree
        config.inference = replace(config.inference, votes=self.budget.votes,
                                   n_points=self.budget.n_points,
                                   batch_size=self.budget.batch_size,
                                   device=str(resolve_device(self.budget.device)))
        return config

    def _evaluate_model(self, checkpoint: Path, rooms: dict, folder: Path) -> dict:
        from hybrid.engine.checkpoint import load_model
        from hybrid.infer import predict

        inference = self._pipeline_config().inference
        model = load_model(checkpoint, device=inference.device)
        test = rooms["test"]
        scene, seg = [], []
        for room in tqdm(test, desc="evaluate", unit="room", leave=False,
                         disable=not self.progress or None):
            pred = predict(model, room, votes=inference.votes, n_points=inference.n_points,
                           batch_size=inference.batch_size, device=inference.device,
                           seed=inference.seed, max_points=inference.max_points)
            if pred.scene_probs is not None:
                scene.append(pred.scene)
            if pred.labels is not None:
                seg.append(pred.labels)
        arrays = _truth(test)
        if scene:
            arrays["scene_model"] = np.asarray(scene, np.int64)
        if seg:
            arrays["seg_model"] = np.concatenate(seg).astype(np.int16)
        return arrays

    def _evaluate_pipeline(self, checkpoint: Path, rooms: dict, folder: Path) -> dict:
        import rules
        from hybrid.engine.checkpoint import load_model
        from hybrid.pipeline import MODES, HybridLabeler

        config = self._pipeline_config()
        model = load_model(checkpoint, device=config.inference.device)
        taxonomy = model.taxonomy
        miner = None
        if "scene" in model.tasks:
            train = rooms["train"]
            miner = rules.RuleMiner().fit(_element_counts(train), [r.scene for r in train],
                                          taxonomy.classes, taxonomy.scenes)
            miner.to_file(folder / "rules.json")
        labeler = HybridLabeler(model, miner, config=config)
        likelihood = None
        if miner is not None and rooms["val"]:
            # detection rates measured through this model on the val rooms
            val = [labeler.label(room) for room in tqdm(
                rooms["val"], desc="likelihood rates", unit="room", leave=False,
                disable=not self.progress or None)]
            likelihood = rules.SceneLikelihood(weight=STUDY_LIKELIHOOD_WEIGHT).fit(
                [labeler.detected_elements(r.labels) for r in val], [r.scene for r in rooms["val"]],
                taxonomy.classes, taxonomy.scenes)
        test = rooms["test"]
        seg = {mode: [] for mode in MODES}
        scenes = {"scene_model": [], "scene_rules": [], "scene_likelihood": []}
        for room in tqdm(test, desc="pipeline", unit="room", leave=False,
                         disable=not self.progress or None):
            results = labeler.label_modes(room, MODES)
            for mode, result in results.items():
                seg[mode].append(result.labels)
            final = results[config.mode]
            if final.model_scene is not None:
                scenes["scene_model"].append(taxonomy.scenes.index(final.model_scene))
                scenes["scene_rules"].append(taxonomy.scenes.index(final.scene))
            if likelihood is not None:
                scenes["scene_likelihood"].append(int(likelihood.predict(
                    final.scene_probs[None], [labeler.detected_elements(final.labels)])[0]))
        arrays = _truth(test)
        arrays.update({f"seg_{mode}": np.concatenate(v).astype(np.int16) for mode, v in seg.items()})
        arrays.update({key: np.asarray(v, np.int64) for key, v in scenes.items() if v})
        return arrays

    def _data(self) -> tuple[Path, dict]:
        # the data folder and what identifies its content (part of every cell's hash)
        if self.data is not None:
            root = self.data
            if not root.is_dir():
                raise InputError(f"--data {root} is not a folder; give a data set with train, "
                                 "val and test splits (e.g. from `hybrid synth`)")
            # the split lists and the generator's record identify the content; the rooms
            # themselves are not hashed (that would read every file)
            digest = hashlib.sha1()
            for name in ("splits.json", "synth_config.json"):
                if (root / name).is_file():
                    digest.update((root / name).read_bytes())
            return root, {"root": str(root.resolve()), "content": digest.hexdigest()[:12]}
        from hybrid.data.synthetic import write_benchmark

        root = self.out_dir / "data"
        wanted = {"seed": self.budget.data_seed, "rooms_per_scene": self.budget.rooms,
                  "points": self.budget.points}
        config_path = root / "synth_config.json"
        found = None
        if config_path.is_file():
            stored = json.loads(config_path.read_text())
            found = {"seed": stored["seed"], "rooms_per_scene": stored["rooms_per_scene"],
                     "points": stored["room_params"]["points"]}
        if found != wanted:
            write_benchmark(root, self.budget.rooms, self.budget.data_seed,
                            points=self.budget.points, overwrite=True, progress=self.progress)
        stored = json.loads(config_path.read_text())
        return root, {"generator": stored["generator"], "version": stored["version"],
                      **wanted}


def common_classes(rooms: Sequence[LabeledCloud],
                   threshold: float = COMMON_OCCURRENCE) -> np.ndarray:
    """Classes present in at least ``threshold`` of the rooms of every scene.

    Presence is :func:`rules.presence_matrix`'s (50 points or 0.5 % of the room).

    Parameters
    ----------
    rooms : sequence of LabeledCloud
        Labelled rooms with scenes.
    threshold : float, default=0.85

    Returns
    -------
    ndarray of int64
        Class indices, ascending.

    Raises
    ------
    InputError
        When no class is common to all scenes.
    """
    import rules

    taxonomy = rooms[0].taxonomy
    table = rules.occurrence_table(_element_counts(rooms), [r.scene for r in rooms],
                                   n_scenes=taxonomy.n_scenes)
    seen = ~np.isnan(table).all(axis=1)  # scene types without training rooms do not vote
    keep = np.flatnonzero((table[seen] >= threshold).all(axis=0))
    if keep.size == 0:
        raise InputError("no element class occurs in every scene type of the training rooms; "
                         "the consistent-elements study needs at least one")
    return keep


def keep_classes(room: LabeledCloud, classes: np.ndarray) -> LabeledCloud:
    """The points of ``room`` whose label is one of ``classes``."""
    return room.select(np.flatnonzero(np.isin(room.labels, classes)))


def code_version() -> str:
    """``git describe`` of the source tree (commit, ``-dirty`` when modified), else the
    package version."""
    from hybrid import __version__

    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True,
                             text=True, timeout=10, cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return __version__
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else __version__


def _load(root: Path, split: str, cache: Path) -> list[LabeledCloud]:
    from hybrid.engine.dataset import load_split

    return load_split(root, split, cache)


def _epochs_done(folder: Path) -> int:
    metrics = folder / "metrics.json"
    if not (folder / "last.pt").is_file() or not metrics.is_file():
        return 0
    return len(json.loads(metrics.read_text())["history"])


def _stored_settings(path: Path) -> dict | None:
    with np.load(path) as data:
        return json.loads(str(data["settings"])) if "settings" in data else None


def _truth(rooms: Sequence[LabeledCloud]) -> dict:
    return {"rooms": np.array([r.name for r in rooms]),
            "scene_true": np.array([r.scene for r in rooms], np.int64),
            "seg_true": np.concatenate([r.labels for r in rooms]).astype(np.int16)}


def _element_counts(rooms: Sequence[LabeledCloud]) -> np.ndarray:
    # points per class per room (a loop over rooms, vectorised within each)
    c = rooms[0].taxonomy.n_classes
    return np.stack([np.bincount(r.labels[r.labels >= 0], minlength=c) for r in rooms])


__all__ = ["StudyRunner", "run_studies", "common_classes", "keep_classes", "code_version"]

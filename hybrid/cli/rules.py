"""`hybrid rules`: mine scene-element rules from a labeled data set, show a rules file,
apply rules to a labeled cloud's scene probabilities ([Dual-task] §3.3).

``RULES`` arguments accept ``default`` for the rules file shipped with the toolkit
(``hybrid/assets/rules_default.json``, mined from the synthetic benchmark).
"""

from __future__ import annotations

import argparse
import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hybrid.assets import DEFAULT_RULES  # what `default` means
from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_file
from rules.defaults import DEFAULT_DELTA, MINER_DEFAULTS  # plain values: `--help` stays fast

if TYPE_CHECKING:  # keep `hybrid --help` fast: rules pulls in mlxtend and scikit-learn,
    from hybrid.data.cloud import LabeledCloud  # hybrid.data numba
    from hybrid.data.taxonomy import Taxonomy
    from rules import RuleMiner

log = logging.getLogger(__name__)



def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "rules", help="mine, show and apply scene-element association rules",
        description="Scene-element association rules ([Dual-task] §3.3): mine them from a "
        "labeled data set, show a rules file, or correct a scene prediction with them.")
    commands = parser.add_subparsers(dest="rules_command", metavar="SUBCOMMAND", required=True)

    mine = commands.add_parser(
        "mine", help="mine rules from a labeled data set in the S3DIS layout",
        description="Count the points of every element class in every labeled room of DIR "
        "(S3DIS layout, e.g. written by `hybrid synth`), compute P(element present | scene), "
        "keep the elements above --occurrence-threshold as the relationship sample and mine "
        "{elements} -> scene rules with mlxtend. Rooms of unknown scene type are skipped.")
    mine.add_argument("--data", required=True, type=Path, metavar="DIR",
                      help="data set root holding Area_N/<room>/Annotations")
    mine.add_argument("--out", required=True, type=Path, metavar="RULES.json",
                      help="rules file to write")
    mine.add_argument("--split", default="train",
                      help="split of DIR/splits.json to mine (default: train); 'all' for "
                      "every room")
    mine.add_argument("--cache-dir", type=Path, metavar="DIR",
                      help="cache parsed rooms (npz) here")
    d = MINER_DEFAULTS
    mine.add_argument("--min-support", type=float, default=d["min_support"],
                      help=f"minimum support of antecedent+scene (default: {d['min_support']})")
    mine.add_argument("--min-confidence", type=float, default=d["min_confidence"],
                      help=f"minimum confidence P(scene | antecedent) "
                      f"(default: {d['min_confidence']})")
    mine.add_argument("--min-lift", type=float, default=d["min_lift"],
                      help=f"keep rules with lift above it (default: {d['min_lift']})")
    mine.add_argument("--max-len", type=int, default=d["max_len"],
                      help=f"maximum elements in an antecedent (default: {d['max_len']})")
    mine.add_argument("--presence-min-points", type=int, default=d["presence_min_points"],
                      help="an element with at least this many points is present "
                      f"(default: {d['presence_min_points']})")
    mine.add_argument("--presence-min-fraction", type=float,
                      default=d["presence_min_fraction"],
                      help="... or with at least this fraction of the room's labeled points "
                      f"(default: {d['presence_min_fraction']})")
    mine.add_argument("--occurrence-threshold", type=float, default=d["occurrence_threshold"],
                      help="relationship sample: elements with P(present | scene) above it "
                      f"(default: {d['occurrence_threshold']})")
    mine.add_argument("--algorithm", choices=("fpgrowth", "apriori"), default=d["algorithm"],
                      help=f"frequent-itemset algorithm (default: {d['algorithm']})")
    mine.add_argument("--prune-redundant", action=argparse.BooleanOptionalAction,
                      default=d["prune_redundant"],
                      help="drop rules A -> s that a rule on a subset of A matches in "
                      "confidence (default: pruned; --no-prune-redundant keeps them)")
    mine.add_argument("--relationship", type=Path, metavar="SAMPLE.yaml",
                      help="mine under this reviewed relationship sample instead of the "
                      "computed one ([Dual-task] step ii)")
    mine.add_argument("--relationship-out", type=Path, metavar="SAMPLE.yaml",
                      help="also write the relationship sample as commented YAML to review")
    mine.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    mine.set_defaults(func=_mine)

    show = commands.add_parser(
        "show", help="print a rules file as a table",
        description="Print the rules (antecedent -> scene, support, confidence, lift), the "
        "relationship sample and the mining parameters of a rules file.")
    show.add_argument("rules", metavar="RULES", help="rules file, or 'default'")
    show.add_argument("--scene", help="only the rules of this scene")
    show.add_argument("--sort", choices=("scene", "confidence", "lift", "support"),
                      default="scene", help="row order (default: scene, then confidence)")
    show.add_argument("--top", type=int, metavar="N", help="print at most N rules")
    show.set_defaults(func=_show)

    apply = commands.add_parser(
        "apply", help="correct a scene prediction with the rules",
        description="Find the elements present in a labeled cloud's point labels and let "
        "the rules decide between the scenes whose probabilities are within --delta of the "
        "top one; prints the chosen scene and why.")
    apply.add_argument("rules", metavar="RULES", help="rules file, or 'default'")
    apply.add_argument("--cloud", required=True, type=Path, metavar="LABELED.ply",
                       help="point cloud with per-point class labels")
    apply.add_argument("--scene-probs", required=True, metavar="P1,P2,...|REPORT.json",
                       help="scene probabilities in the rules file's scene order, as comma-"
                       "separated numbers or a JSON file: a list, a {scene: p} mapping, or an "
                       "object with a 'scene_probs' list/mapping (top level or under 'scene'), such as a "
                       "`hybrid label` report")
    apply.add_argument("--delta", type=float, default=DEFAULT_DELTA,
                       help=f"scene similarity threshold δ (default: {DEFAULT_DELTA})")
    apply.add_argument("--json", type=Path, metavar="OUT.json",
                       help="also write the correction as JSON")
    apply.set_defaults(func=_apply)


def _mine(args: argparse.Namespace) -> int:
    from hybrid.data.loaders.s3dis import S3DISDataset
    from rules import RelationshipSample, RuleMiner

    outputs = [p for p in (args.out, args.relationship_out) if p is not None]
    existing = [str(p) for p in outputs if p.exists()]
    if existing and not args.overwrite:
        raise InputError(f"{', '.join(existing)} already exist(s); pass --overwrite to replace")
    if args.relationship_out is not None and \
            Path(args.relationship_out).resolve() == Path(args.out).resolve():
        raise InputError(f"--out and --relationship-out are both {args.out}; give them "
                         "different files")
    # refused before the rooms are read: a folder, a path under a file, the input sample
    inputs = [args.relationship] if args.relationship else []
    check_output_file(args.out, inputs)
    if args.relationship_out is not None:
        check_output_file(args.relationship_out, inputs, flag="--relationship-out")
    if args.relationship:
        check_input_file(args.relationship, "--relationship sample")
    miner = RuleMiner(min_support=args.min_support, min_confidence=args.min_confidence,
                      min_lift=args.min_lift,
                      presence_min_points=args.presence_min_points,
                      presence_min_fraction=args.presence_min_fraction,
                      occurrence_threshold=args.occurrence_threshold, max_len=args.max_len,
                      algorithm=args.algorithm, prune_redundant=args.prune_redundant)
    miner._validate_params()  # fail on bad parameters before reading the data
    relationship = RelationshipSample.load(args.relationship) if args.relationship else None
    dataset = S3DISDataset(args.data, split=None if args.split == "all" else args.split,
                           cache_dir=args.cache_dir)
    counts, scenes, taxonomy = _count_elements(dataset)
    miner.fit(counts, scenes, taxonomy.classes, taxonomy.scenes, relationship=relationship)
    miner.to_file(args.out)
    if args.relationship_out:
        miner.save_relationship(args.relationship_out)
    print(f"mined {len(miner.rules_)} rules from {len(counts)} rooms "
          f"({_scene_summary(miner)}) -> {args.out}")
    return 0


def _count_elements(dataset: Sequence[LabeledCloud]) -> tuple[np.ndarray, np.ndarray, Taxonomy]:
    """Points per class per room (rooms of unknown scene skipped), scenes, taxonomy."""
    if len(dataset) == 0:
        raise InputError(f"{dataset!r} has no room to mine")
    taxonomy = dataset[0].taxonomy
    counts, scenes, skipped = [], [], []
    for index in range(len(dataset)):  # one room at a time; counting is vectorised
        cloud = dataset[index]
        if not cloud.taxonomy.same_labels(taxonomy):
            raise InputError(f"room {cloud.name!r} uses another taxonomy than the first room")
        if cloud.scene < 0 or cloud.labels is None:
            skipped.append(cloud.name)
            continue
        labels = cloud.labels[cloud.labels >= 0]
        counts.append(np.bincount(labels, minlength=taxonomy.n_classes))
        scenes.append(cloud.scene)
    if skipped:
        log.info("skipped %d rooms of unknown scene type or without labels: %s%s",
                 len(skipped), ", ".join(skipped[:5]), " ..." if len(skipped) > 5 else "")
    if not counts:
        raise InputError(f"{dataset!r}: no room has both a known scene type and labels")
    return np.stack(counts), np.asarray(scenes, dtype=np.int64), taxonomy


def _scene_summary(miner: RuleMiner) -> str:
    return ", ".join(f"{s} {n}" for s, n in zip(miner.scene_names_, miner.n_samples_,
                                                strict=True) if n)


def _load_miner(spec: str) -> tuple[RuleMiner, Path]:
    from rules import RuleMiner

    path = DEFAULT_RULES if spec == "default" else Path(spec)
    if spec == "default" and not path.is_file():
        raise InputError(f"rules file {path} does not exist (the default rules file is made "
                         "by scripts/make_default_rules.sh)")
    check_input_file(path, "rules file")
    return RuleMiner.from_file(path), path


def _show(args: argparse.Namespace) -> int:
    if args.top is not None and args.top < 0:
        raise InputError(f"--top must be >= 0 (rules to print), got {args.top}")
    miner, path = _load_miner(args.rules)
    rules = miner.rules_
    if args.scene is not None:
        if args.scene not in miner.scene_names_:
            raise InputError(f"unknown scene {args.scene!r}; the file has "
                             f"{', '.join(miner.scene_names_)}")
        rules = [r for r in rules if r.scene == args.scene]
    if args.sort != "scene":
        rules = sorted(rules, key=lambda r: -getattr(r, args.sort))
    if args.top is not None:
        rules = rules[:args.top]
    params = ", ".join(f"{k}={v}" for k, v in miner.get_params().items())
    lines = [f"{path}: {len(miner.rules_)} rules from {int(miner.n_samples_.sum())} scenes "
             f"({_scene_summary(miner)})", f"parameters: {params}", ""]
    width = max([len(", ".join(sorted(r.antecedent))) for r in rules] + [len("antecedent")])
    scene_width = max(len(s) for s in miner.scene_names_)
    lines.append(f"{'antecedent':<{width}}    {'scene':<{scene_width}}  support  confidence"
                 "    lift")
    lines += [f"{', '.join(sorted(r.antecedent)):<{width}} -> {r.scene:<{scene_width}}  "
              f"{r.support:7.3f}  {r.confidence:10.3f}  {r.lift:6.2f}" for r in rules]
    if not rules:
        lines.append("(no rule)")
    occurrence = miner.occurrence_by_scene()
    lines += ["", f"relationship sample (P(present | scene) > {miner.relationship_.threshold}):"]
    for scene in miner.scene_names_:
        names = miner.relationship_.elements_of(scene)
        shown = [f"{e} {occurrence[scene][e]:.2f}" if scene in occurrence else e for e in names]
        lines.append(f"  {scene:<{scene_width}}  {', '.join(shown) if shown else '-'}")
    print("\n".join(lines))
    return 0


def _apply(args: argparse.Namespace) -> int:
    from hybrid.data.io import read_cloud
    from hybrid.fileio import write_json

    check_input_file(args.cloud, "--cloud")
    if args.json is not None:
        check_output_file(args.json, [args.cloud, args.scene_probs], flag="--json")
    miner, _ = _load_miner(args.rules)
    probs = _scene_probs(args.scene_probs, miner.scene_names_)
    cloud = read_cloud(args.cloud)
    if cloud.labels is None or not cloud.has_labels:
        raise InputError(f"{args.cloud} has no per-point class labels; label it first "
                         "(hybrid label)")
    if tuple(cloud.taxonomy.classes) != tuple(miner.element_names_):
        raise InputError(f"{args.cloud} uses classes {', '.join(cloud.taxonomy.classes)} but "
                         f"the rules use {', '.join(miner.element_names_)}")
    counts = np.bincount(cloud.labels[cloud.labels >= 0], minlength=len(miner.element_names_))
    present = miner.present_elements(counts)
    correction = miner.correct(probs, present, delta=args.delta)
    ranked = sorted(zip(miner.scene_names_, map(float, probs), strict=True),
                    key=lambda t: -t[1])
    lines = [f"elements present: {', '.join(sorted(present)) or '-'}",
             "scene probabilities: " + ", ".join(f"{s} {p:.3f}" for s, p in ranked),
             f"scene: {correction.scene}" + (f" (model: {correction.model_scene})"
                                             if correction.changed else ""),
             correction.explanation]
    for score in correction.scores:
        fired = "; ".join(f"{r} (conf {r.confidence:.2f}, lift {r.lift:.2f})"
                          for r in score.fired) or "no rule fired"
        exclusive = f" exclusive: {', '.join(score.exclusive)};" if score.exclusive else ""
        lines.append(f"  {score.scene} p={score.probability:.3f}:{exclusive} {fired}")
    print("\n".join(lines))
    if args.json:
        write_json(args.json, correction.to_dict())
    return 0


def _scene_probs(spec: str, scene_names: tuple[str, ...]) -> list:
    """Scene probabilities from comma-separated numbers or a JSON file (see --help)."""
    path = Path(spec)
    if not path.suffix.lower() == ".json":
        try:
            return [float(v) for v in spec.split(",")]
        except ValueError:
            raise InputError(f"--scene-probs {spec!r}: expected comma-separated numbers "
                             f"({len(scene_names)}: {', '.join(scene_names)}) or a .json "
                             "file") from None
    check_input_file(path, "--scene-probs file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError(f"{path} is not a JSON file of scene probabilities ({exc})") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path} is not valid JSON: {exc}") from None
    # a `hybrid label` report holds them under scene.probabilities
    found = [holder[key] for holder in (data, data.get("scene") if isinstance(data, dict) else None)
             for key in ("scene_probs", "probabilities")
             if isinstance(holder, dict) and key in holder]
    if found:
        data = found[0]
    if isinstance(data, dict):
        missing = [s for s in scene_names if s not in data]
        if missing:
            raise InputError(f"{path}: no probability for scene(s) {', '.join(missing)}; "
                             "expected a {scene: probability} mapping over "
                             f"{', '.join(scene_names)}")
        data = [data[s] for s in scene_names]
    if not isinstance(data, list):
        raise InputError(f"{path}: expected a list of {len(scene_names)} probabilities, a "
                         "{scene: probability} mapping or an object with 'scene_probs'")
    return data

"""The dual-task loss of [Dual-task] eq. (1): ``loss = k1·L_scene + k2·L_seg``.

Each term is a mean over its targets: over the samples of the batch for scene-based
loading (``scene_logits`` (B, S) against ``scene`` (B,)), over the points for
point-based loading (``point_scene_logits`` (B, N, S) against ``scene`` (B, N)), and
over the points for segmentation (``seg_logits`` (B, N, C) against ``seg`` (B, N)).
Targets equal to ``ignore_index`` (-1: unlabelled) are left out of the mean; a term
whose targets are all ignored is 0. With class weights ``w`` a term is the weighted
mean ``Σ_i w[y_i]·ℓ_i / Σ_i w[y_i]`` (``torch.nn.functional.cross_entropy``'s
convention). A term whose logits the model did not output (a disabled task) is absent.

The loss variants of the ablation ([Dual-task] §5.2, Table 13) compute exactly:

``"ce"``
    both terms ``F.cross_entropy(logits, y)`` = ``-log softmax(logits)[y]``.
``"nll"``
    both terms ``F.nll_loss(F.log_softmax(logits), y)``, the original PointNet++
    formulation (log-softmax in the network, NLL loss on top).
``"ce+nll"``
    the scene term as ``"ce"``, the segmentation term as ``"nll"`` (the mixed
    combination).

All three are the same function: NLL on log-softmax *is* cross-entropy, so the values
and gradients agree to floating-point rounding (tests check 1e-6). The paper's
differences between them cannot come from the loss formula itself; the variants exist
so the ablation can be run and show this.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import torch
import torch.nn.functional as F

from hybrid.config import check_choice
from hybrid.errors import InputError

LOSS_VARIANTS: tuple[str, ...] = ("ce", "nll", "ce+nll")
#: Class-weight modes of :func:`class_weights` (a list of floats is also accepted).
WEIGHT_MODES: tuple[str, ...] = ("none", "balanced", "balanced_cbrt")
# (scene term, segmentation term) of each variant
_TERMS = {"ce": ("ce", "ce"), "nll": ("nll", "nll"), "ce+nll": ("ce", "nll")}


def class_weights(counts: np.ndarray, mode: str | Sequence[float] = "none") -> np.ndarray | None:
    """Per-class loss weights from label counts.

    Parameters
    ----------
    counts : ndarray of shape (n_classes,)
        Number of targets per class in the training data.
    mode : {"none", "balanced", "balanced_cbrt"} or sequence of float, default="none"
        ``"none"``: no weights (None). ``"balanced"``: ``total / (n_present · count)``
        for classes present (scikit-learn's ``compute_class_weight("balanced")`` over the
        present classes), 0 for absent ones. ``"balanced_cbrt"``: ``(max_count /
        count) ** (1/3)`` for present classes, 0 for absent ones: the milder weighting
        of the usual PointNet++ S3DIS recipe, which lifts rare classes without letting
        a class of 0.1 % of the points outweigh the walls a thousandfold. A sequence:
        used as given.

    Returns
    -------
    ndarray of shape (n_classes,), float32, or None

    Raises
    ------
    InputError
        Unknown mode, or a sequence of the wrong length or with negative values.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if isinstance(mode, str):
        if mode == "none":
            return None
        if mode not in WEIGHT_MODES:
            raise InputError(f"class weights must be one of {', '.join(WEIGHT_MODES)} or a "
                             f"list of floats; got {mode!r}")
        present = counts > 0
        weights = np.zeros_like(counts)
        if mode == "balanced":
            weights[present] = counts.sum() / (present.sum() * counts[present])
        else:
            weights[present] = np.cbrt(counts.max() / counts[present])
        return weights.astype(np.float32)
    weights = np.asarray(mode, dtype=np.float32)
    if weights.shape != counts.shape or (weights < 0).any():
        raise InputError(f"class weights must be {len(counts)} non-negative numbers (one per "
                         f"class), got {list(mode)}")
    return weights


def _term(kind: str, logits: torch.Tensor, target: torch.Tensor,
          weight: torch.Tensor | None, ignore_index: int) -> torch.Tensor:
    # logits (..., K), target (...); shapes checked by DualTaskLoss.forward
    logits = logits.reshape(-1, logits.shape[-1])
    target = target.reshape(-1)
    if not bool((target != ignore_index).any()):
        return logits.sum() * 0.0  # nothing labelled: 0, still connected to the graph
    if kind == "ce":
        return F.cross_entropy(logits, target, weight=weight, ignore_index=ignore_index)
    return F.nll_loss(F.log_softmax(logits, dim=-1), target, weight=weight,
                      ignore_index=ignore_index)


class DualTaskLoss(torch.nn.Module):
    """``k1·L_scene + k2·L_seg`` over the outputs a model produced (module docstring).

    Parameters
    ----------
    k1 : float, default=1.0
        Weight of the scene term, in [0, 1].
    k2 : float, default=1.0
        Weight of the segmentation term, in [0, 1].
    variant : {"ce", "nll", "ce+nll"}, default="ce"
    seg_weight : array-like of shape (C,), optional
        Class weights of the segmentation term.
    scene_weight : array-like of shape (S,), optional
        Class weights of the scene term.
    ignore_index : int, default=-1
    """

    def __init__(self, *, k1: float = 1.0, k2: float = 1.0, variant: str = "ce",
                 seg_weight: np.ndarray | None = None, scene_weight: np.ndarray | None = None,
                 ignore_index: int = -1) -> None:
        super().__init__()
        check_choice(variant, "loss variant", LOSS_VARIANTS)
        if not (0 <= k1 <= 1 and 0 <= k2 <= 1):
            raise InputError(f"k1 and k2 must lie in [0, 1], got k1={k1}, k2={k2}")
        self.k1, self.k2, self.variant, self.ignore_index = float(k1), float(k2), variant, ignore_index
        for name, w in (("seg_weight", seg_weight), ("scene_weight", scene_weight)):
            self.register_buffer(name, None if w is None else torch.as_tensor(w, dtype=torch.float32))

    def forward(self, outputs: Mapping[str, torch.Tensor], seg: torch.Tensor | None = None,
                scene: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Compute the loss.

        Parameters
        ----------
        outputs : mapping
            The model's outputs: ``seg_logits`` (B, N, C), ``scene_logits`` (B, S) and/or
            ``point_scene_logits`` (B, N, S).
        seg : LongTensor of shape (B, N), optional
            Element class per point.
        scene : LongTensor of shape (B,) or (B, N), optional
            Scene per sample (uses ``scene_logits``) or per point (uses
            ``point_scene_logits``).

        Returns
        -------
        dict
            ``loss`` (the weighted total, scalar), plus ``scene`` and/or ``seg`` (the
            unweighted terms, scalars) for the terms computed.

        Raises
        ------
        InputError
            No term can be computed, or the targets do not fit the logits.
        """
        scene_kind, seg_kind = _TERMS[self.variant]
        terms: dict[str, torch.Tensor] = {}
        total = None
        if scene is not None:
            key = "point_scene_logits" if scene.dim() == 2 else "scene_logits"
            if key in outputs:
                _check_target(outputs[key], scene, key)
                terms["scene"] = _term(scene_kind, outputs[key], scene, self.scene_weight,
                                       self.ignore_index)
                total = self.k1 * terms["scene"]
            elif scene.dim() == 2 and "scene_logits" in outputs:
                raise InputError("per-point scene targets (point-based loading) need a model "
                                 "built with point_scene=True (point_scene_logits)")
        if seg is not None and "seg_logits" in outputs:
            _check_target(outputs["seg_logits"], seg, "seg_logits")
            terms["seg"] = _term(seg_kind, outputs["seg_logits"], seg, self.seg_weight,
                                 self.ignore_index)
            total = self.k2 * terms["seg"] if total is None else total + self.k2 * terms["seg"]
        if total is None:
            raise InputError(f"no loss term: outputs {sorted(outputs)} do not match the "
                             f"targets given (seg={seg is not None}, scene={scene is not None})")
        return {"loss": total, **terms}


def _check_target(logits: torch.Tensor, target: torch.Tensor, key: str) -> None:
    if tuple(logits.shape[:-1]) != tuple(target.shape):
        raise InputError(f"{key} has shape {tuple(logits.shape)}, so targets of shape "
                         f"{tuple(logits.shape[:-1])} are expected; got {tuple(target.shape)}")


def dual_task_loss(outputs: Mapping[str, torch.Tensor], seg: torch.Tensor | None = None,
                   scene: torch.Tensor | None = None, **params) -> dict[str, torch.Tensor]:
    """Functional form of :class:`DualTaskLoss`: ``DualTaskLoss(**params)(outputs, seg, scene)``."""
    return DualTaskLoss(**params)(outputs, seg, scene)

"""PNG views of a labeled cloud: top-down and perspective, rendered by z-buffer splatting.

Rendering is numpy with a numba z-buffer (no GL context needed, so it works on headless
servers).
Two cut-aways open the room to the viewer:

* the ceiling would hide the room from above, so both views drop the top of the room
  (points above :data:`CUT_FRACTION` of its height range);
* the walls nearest the camera would hide the furniture in the perspective view, so the
  points of :data:`CUTAWAY_CLASSES` that lie on the camera's side of the room centre
  (a vertical plane through the centre, facing the camera) are dropped too.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numba
import numpy as np

from hybrid.data.taxonomy import Taxonomy
from hybrid.fileio import atomic_path

#: Fraction of the room's height range kept by the cut-away (drops ceiling and beams).
CUT_FRACTION = 0.85
#: Classes removed between the perspective camera and the room centre.
CUTAWAY_CLASSES: tuple[str, ...] = ("wall", "ceiling")
#: Perspective camera position, relative to the room centre, in units of the room's
#: largest extent: above one corner, looking at the centre.
PERSPECTIVE_EYE = (-0.9, -1.1, 0.9)
VIEWS: tuple[str, ...] = ("top", "perspective")


def structure_mask(taxonomy: Taxonomy, predicted: np.ndarray,
                   truth: np.ndarray | None = None) -> np.ndarray:
    """Points of :data:`CUTAWAY_CLASSES`, the ones the perspective cut-away may drop.

    Parameters
    ----------
    taxonomy : Taxonomy
        Classes of ``CUTAWAY_CLASSES`` it lacks are ignored.
    predicted : ndarray of shape (n_points,), int
        Predicted class per point.
    truth : ndarray of shape (n_points,), int, optional
        True class per point (-1 = unlabelled).

    Returns
    -------
    ndarray of shape (n_points,), bool
        By the true class where a point has one, else by the predicted class: a true
        window predicted as wall stays in the view, so the error it carries is seen.
    """
    wanted = [taxonomy.classes.index(c) for c in CUTAWAY_CLASSES if c in taxonomy.classes]
    label = np.asarray(predicted)
    if truth is not None:
        label = np.where(np.asarray(truth) >= 0, truth, label)
    return np.isin(label, wanted)


def _frame(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Height cut-away mask, and the centre (3,) and largest extent of what it keeps."""
    z_lo, z_hi = xyz[:, 2].min(), xyz[:, 2].max()
    keep = (xyz[:, 2] <= z_lo + CUT_FRACTION * (z_hi - z_lo) if z_hi > z_lo
            else np.ones(len(xyz), bool))
    kept = xyz[keep]
    low, high = kept.min(0), kept.max(0)
    return keep, (low + high) / 2, float(np.max(high - low)) or 1.0


def cutaway_mask(xyz: np.ndarray, view: str = "perspective",
                 structure: np.ndarray | None = None) -> np.ndarray:
    """Points a view draws (see the module docstring for the two cut-aways).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres
        At least one point.
    view : {"top", "perspective"}
    structure : ndarray of shape (n_points,), bool, optional
        Points that may be cut away in front of the perspective camera, e.g. from
        :func:`structure_mask`; None keeps all walls.

    Returns
    -------
    ndarray of shape (n_points,), bool
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    return _cut(xyz, view, structure, _frame(xyz))


def _cut(xyz: np.ndarray, view: str, structure: np.ndarray | None,
         frame: tuple[np.ndarray, np.ndarray, float]) -> np.ndarray:
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of {', '.join(VIEWS)}")
    keep, centre, _ = frame
    keep = keep.copy()
    if view == "perspective" and structure is not None:
        towards_eye = np.array(PERSPECTIVE_EYE[:2]) / np.hypot(*PERSPECTIVE_EYE[:2])
        near = (xyz[:, :2] - centre[:2]) @ towards_eye > 0
        keep &= ~(near & np.asarray(structure, bool))
    return keep


def project(xyz: np.ndarray, view: str = "perspective", size: tuple[int, int] = (800, 600),
            structure: np.ndarray | None = None) -> np.ndarray:
    """Which point each pixel of a view shows: the camera work of :func:`render`, done
    once for any number of colourings (:func:`paint`).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres
    view : {"top", "perspective"}
        ``top`` is an orthographic view from above; ``perspective`` looks from above one
        corner towards the room centre.
    size : (width, height) in pixels
    structure : ndarray of shape (n_points,), bool, optional
        Points cut away when they stand between the perspective camera and the room
        centre (:func:`cutaway_mask`); the camera does not move with the cut.

    Returns
    -------
    ndarray of shape (height, width), int64
        Index into ``xyz`` of the nearest point splatted on each pixel, -1 where none.
    """
    width, height = size
    winner = np.full((height, width), -1, dtype=np.int64)
    if len(xyz) == 0:
        return winner
    xyz = np.asarray(xyz, dtype=np.float64)
    frame = _frame(xyz)
    index = np.flatnonzero(_cut(xyz, view, structure, frame))
    _, centre, extent = frame
    xyz = xyz[index]
    if len(xyz) == 0:
        return winner
    if view == "top":
        u, v, depth = xyz[:, 0] - centre[0], -(xyz[:, 1] - centre[1]), -xyz[:, 2]
        scale = 0.92 * min(width, height) / extent
    else:  # perspective (_cut has rejected other names)
        eye = centre + np.array(PERSPECTIVE_EYE) * extent
        forward = centre - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        rel = xyz - eye
        depth = rel @ forward
        front = depth > 1e-6
        index, rel, depth = index[front], rel[front], depth[front]
        u, v = (rel @ right) / depth, -(rel @ up) / depth
        u, v = u - (u.min() + u.max()) / 2, v - (v.min() + v.max()) / 2
        spread = max(np.ptp(u), np.ptp(v)) or 1.0
        scale = 0.95 * min(width, height) / spread
    px = np.rint(u * scale + width / 2).astype(np.int64)
    py = np.rint(v * scale + height / 2).astype(np.int64)
    _splat(px, py, np.ascontiguousarray(depth, np.float64), index, winner,
           np.full((height, width), np.inf))
    return winner


@numba.njit(cache=True, nogil=True)
def _splat(px, py, depth, index, winner, nearest):  # pragma: no cover (compiled)
    # z-buffer: each point covers the 2 x 2 pixels from (px, py), which closes the gaps
    # between sparse points, and the nearest point wins each pixel (at equal depth the
    # later one); one pass instead of a depth sort of every point
    height, width = winner.shape
    for j in range(px.shape[0]):
        for y in range(max(py[j], 0), min(py[j] + 2, height)):
            for x in range(max(px[j], 0), min(px[j] + 2, width)):
                if depth[j] <= nearest[y, x]:
                    nearest[y, x] = depth[j]
                    winner[y, x] = index[j]


def paint(winner: np.ndarray, colors: np.ndarray, background: int = 255) -> np.ndarray:
    """Colour a view :func:`project` computed.

    Parameters
    ----------
    winner : ndarray of shape (height, width), int64
        Point index per pixel, -1 where none.
    colors : ndarray of shape (n_points, 3), uint8
    background : int, default=255
        Grey level of empty pixels.

    Returns
    -------
    image : ndarray of shape (height, width, 3), uint8, RGB
    """
    image = np.full((*winner.shape, 3), background, dtype=np.uint8)
    shown = winner >= 0
    image[shown] = np.asarray(colors)[winner[shown]]
    return image


def render(xyz: np.ndarray, colors: np.ndarray, view: str = "perspective",
           size: tuple[int, int] = (800, 600), background: int = 255,
           structure: np.ndarray | None = None) -> np.ndarray:
    """Render points to an RGB image (:func:`project` then :func:`paint`).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), float32, metres
    colors : ndarray of shape (n_points, 3), uint8
    view, size, structure
        As for :func:`project`.
    background : int, default=255
        Grey level of empty pixels.

    Returns
    -------
    image : ndarray of shape (height, width, 3), uint8, RGB
    """
    return paint(project(xyz, view, size, structure), colors, background)


def render_panels(xyz: np.ndarray, panels: list[tuple[str, np.ndarray]],
                  view: str = "perspective", size: tuple[int, int] = (800, 600),
                  structure: np.ndarray | None = None,
                  winner: np.ndarray | None = None) -> np.ndarray:
    """Several colourings of one cloud side by side, from the same camera, each titled.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres
    panels : list of (title, colors)
        ``colors`` of shape (n_points, 3), uint8, one panel each, left to right.
    view, size, structure
        As for :func:`render` (``size`` is one panel's).
    winner : ndarray of shape (height, width), int64, optional
        :func:`project` of these arguments, when the caller has it already.

    Returns
    -------
    image : ndarray of shape (height, width * len(panels), 3), uint8, RGB
    """
    if winner is None:
        winner = project(xyz, view, size, structure)
    images = []
    for title, colors in panels:
        image = paint(winner, colors)
        cv2.putText(image, title, (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (30, 30, 30), 2,
                    cv2.LINE_AA)
        images.append(image)
    return np.concatenate(images, axis=1)


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an RGB image as PNG, atomically."""
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write PNG {path}")
    return Path(path)

"""PNG views of a labeled cloud: top-down and perspective, rendered by z-buffer splatting.

Rendering is vectorised numpy (no GL context needed, so it works on headless servers).
The ceiling would hide the room from above, so both views cut away the top of the room.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hybrid.fileio import atomic_path

#: Fraction of the room's height range kept by the cut-away (drops ceiling and beams).
CUT_FRACTION = 0.85


def segment_colors(point_segment: np.ndarray, seed: int = 0) -> np.ndarray:
    """A deterministic random colour per segment id, shape (N, 3) uint8; -1 is black."""
    n_segments = int(point_segment.max()) + 1 if point_segment.size else 0
    palette = np.random.default_rng(seed).integers(40, 256, size=(max(n_segments, 1), 3))
    colors = palette[np.clip(point_segment, 0, None)].astype(np.uint8)
    colors[point_segment < 0] = 0
    return colors


def render(xyz: np.ndarray, colors: np.ndarray, view: str = "perspective",
           size: tuple[int, int] = (800, 600), background: int = 255) -> np.ndarray:
    """Render points to an RGB image.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), float32, metres
    colors : ndarray of shape (n_points, 3), uint8
    view : {"top", "perspective"}
        ``top`` is an orthographic view from above; ``perspective`` looks from above one
        corner towards the room centre.
    size : (width, height) in pixels

    Returns
    -------
    image : ndarray of shape (height, width, 3), uint8, RGB
    """
    width, height = size
    xyz = np.asarray(xyz, dtype=np.float64)
    z_lo, z_hi = xyz[:, 2].min(), xyz[:, 2].max()
    keep = xyz[:, 2] <= z_lo + CUT_FRACTION * (z_hi - z_lo) if z_hi > z_lo else np.ones(len(xyz), bool)
    xyz, colors = xyz[keep], colors[keep]
    image = np.full((height, width, 3), background, dtype=np.uint8)
    if len(xyz) == 0:
        return image
    centre = (xyz.min(0) + xyz.max(0)) / 2
    extent = float(np.max(xyz.max(0) - xyz.min(0))) or 1.0
    if view == "top":
        u, v, depth = xyz[:, 0] - centre[0], -(xyz[:, 1] - centre[1]), -xyz[:, 2]
        scale = 0.92 * min(width, height) / extent
    elif view == "perspective":
        eye = centre + np.array([-0.9, -1.1, 0.9]) * extent
        forward = centre - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        rel = xyz - eye
        depth = rel @ forward
        front = depth > 1e-6
        xyz, colors, rel, depth = xyz[front], colors[front], rel[front], depth[front]
        u, v = (rel @ right) / depth, -(rel @ up) / depth
        u, v = u - (u.min() + u.max()) / 2, v - (v.min() + v.max()) / 2
        spread = max(np.ptp(u), np.ptp(v)) or 1.0
        scale = 0.95 * min(width, height) / spread
    else:
        raise ValueError(f"unknown view {view!r}; expected 'top' or 'perspective'")
    px = np.rint(u * scale + width / 2).astype(np.int64)
    py = np.rint(v * scale + height / 2).astype(np.int64)
    # nearest point wins each pixel: sort far-to-near, later writes overwrite earlier ones;
    # a 2x2 splat closes the gaps between sparse points
    order = np.argsort(-depth, kind="stable")
    px, py, colors = px[order], py[order], colors[order]
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        x, y = px + dx, py + dy
        inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
        image[y[inside], x[inside]] = colors[inside]
    return image


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an RGB image as PNG, atomically."""
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write PNG {path}")
    return Path(path)

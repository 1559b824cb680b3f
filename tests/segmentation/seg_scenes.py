"""Piecewise-planar test scenes, made here so the tests need no data files."""

from __future__ import annotations

import numpy as np


def sample_rect(rng: np.random.Generator, origin, u, v, n: int) -> np.ndarray:
    """``n`` uniform points on the parallelogram ``origin + s u + t v``, s, t in [0, 1]."""
    st = rng.random((n, 2))
    return np.asarray(origin) + st[:, :1] * np.asarray(u) + st[:, 1:] * np.asarray(v)


def grid_rect(origin, u, v, nu: int, nv: int) -> np.ndarray:
    """A regular ``nu x nv`` grid on the parallelogram (cell centres)."""
    s, t = np.meshgrid((np.arange(nu) + 0.5) / nu, (np.arange(nv) + 0.5) / nv, indexing="ij")
    s, t = s.reshape(-1, 1), t.reshape(-1, 1)
    return np.asarray(origin) + s * np.asarray(u) + t * np.asarray(v)


def box_faces(lo, hi):
    """The 6 faces of an axis-aligned box as (origin, u, v)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    return [
        ((x0, y0, z0), (dx, 0, 0), (0, dy, 0)), ((x0, y0, z1), (dx, 0, 0), (0, dy, 0)),
        ((x0, y0, z0), (dx, 0, 0), (0, 0, dz)), ((x0, y1, z0), (dx, 0, 0), (0, 0, dz)),
        ((x0, y0, z0), (0, dy, 0), (0, 0, dz)), ((x1, y0, z0), (0, dy, 0), (0, 0, dz)),
    ]


def make_room(n_points: int = 20000, seed: int = 0, noise: float = 0.002,
              color_noise: float = 4.0):
    """A room (floor, ceiling, 4 walls) with two boxes on the floor.

    Every element has its own label and a distinct colour; points are spread over the
    faces in proportion to their area (density ~ n_points / 60 m^2).

    Returns
    -------
    xyz (n, 3) float64, rgb (n, 3) uint8, labels (n,) int64
    """
    rng = np.random.default_rng(seed)
    w, d, h = 5.0, 4.0, 2.5
    room = box_faces((0, 0, 0), (w, d, h))
    # label, face, colour: floor, ceiling, walls, then the two boxes' visible faces
    parts = [(0, room[0], (120, 90, 60)), (1, room[1], (235, 235, 235))]
    parts += [(2 + i, f, c) for i, (f, c) in enumerate(zip(
        room[2:], [(200, 60, 60), (60, 160, 60), (60, 60, 200), (200, 200, 60)], strict=True))]
    for j, (lo, hi, col) in enumerate([((1.0, 1.0, 0.0), (2.0, 1.8, 0.75), (30, 30, 30)),
                                       ((3.2, 2.2, 0.0), (4.0, 3.4, 1.1), (150, 60, 200))]):
        parts += [(6 + j, f, col) for f in box_faces(lo, hi)[1:]]  # no bottom face
    areas = np.array([np.linalg.norm(np.cross(f[1], f[2])) for _, f, _ in parts])
    counts = np.maximum(1, np.round(areas / areas.sum() * n_points).astype(int))
    xyz = np.concatenate([sample_rect(rng, *f, c) for (_, f, _), c in zip(parts, counts,
                                                                           strict=True)])
    labels = np.repeat([p[0] for p in parts], counts)
    rgb = np.repeat(np.array([p[2] for p in parts], float), counts, axis=0)
    xyz += rng.normal(0, noise, xyz.shape)
    rgb = np.clip(rgb + rng.normal(0, color_noise, rgb.shape), 0, 255).astype(np.uint8)
    perm = rng.permutation(len(xyz))
    return xyz[perm], rgb[perm], labels[perm].astype(np.int64)

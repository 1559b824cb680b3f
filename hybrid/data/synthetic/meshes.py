"""Triangle meshes of room primitives: boxes, cylinders, quads, and walls with openings.

A room is a list of :class:`Part` (world-frame primitives carrying a class, an instance
and a colour); :func:`part_meshes` turns them into one small triangle mesh each, which
the scanner adds to an Open3D ``RaycastingScene`` as one geometry per part.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

_CYLINDER_SEGMENTS = 16


class Part(NamedTuple):
    """One primitive of a room in world coordinates.

    Attributes
    ----------
    shape : {"box", "cylinder", "quad"}
        See :class:`hybrid.data.synthetic.furniture.Prim`.
    center : ndarray of shape (3,), metres
    size : ndarray of shape (3,), metres
        Extents along the part's own x, y, z (a quad has one zero extent).
    yaw : float, radians
        Rotation about the vertical axis.
    label : int
        Element class index (``DEFAULT_TAXONOMY.classes``).
    instance : int
        Instance id within the room.
    color : ndarray of shape (3,), float, 0-255
        Base colour before lighting.
    shine : float, default=0.0
        Specularity in [0, 1] (glass, screens, metal): depth cameras lose such returns.
    """

    shape: str
    center: np.ndarray
    size: np.ndarray
    yaw: float
    label: int
    instance: int
    color: np.ndarray
    shine: float = 0.0


class PartMeshes(NamedTuple):
    """Triangles of all parts, concatenated.

    Attributes
    ----------
    vertices : ndarray of shape (n_vertices, 3), float32
    triangles : ndarray of shape (n_triangles, 3), uint32
        Indices local to each part's vertex block.
    vertex_offsets, triangle_offsets : ndarray of shape (n_parts + 1,), int64
        Part ``i`` owns ``vertices[vertex_offsets[i]:vertex_offsets[i + 1]]`` and the
        matching triangle block.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    vertex_offsets: np.ndarray
    triangle_offsets: np.ndarray

    def part(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (V, 3) float32 and local triangles (T, 3) uint32 of part ``i``."""
        v = self.vertices[self.vertex_offsets[i]:self.vertex_offsets[i + 1]]
        t = self.triangles[self.triangle_offsets[i]:self.triangle_offsets[i + 1]]
        return v, t


def _box_template() -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)])
    faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                      [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return corners, faces


def _cylinder_template(segments: int) -> tuple[np.ndarray, np.ndarray]:
    angle = np.arange(segments) * 2 * np.pi / segments
    ring = np.column_stack([0.5 * np.cos(angle), 0.5 * np.sin(angle)])
    verts = np.concatenate([np.column_stack([ring, np.full(segments, -0.5)]),
                            np.column_stack([ring, np.full(segments, 0.5)]),
                            [[0, 0, -0.5], [0, 0, 0.5]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    bottom, top = 2 * segments, 2 * segments + 1
    faces = np.concatenate([np.column_stack([i, j, i + segments]),
                            np.column_stack([j, j + segments, i + segments]),
                            np.column_stack([np.full(segments, bottom), j, i]),
                            np.column_stack([np.full(segments, top), i + segments, j + segments])])
    return verts, faces


_TEMPLATES = {"box": _box_template(), "cylinder": _cylinder_template(_CYLINDER_SEGMENTS)}
# a quad lies in the plane of its zero extent: corners of the unit square in the other two
_QUAD_FACES = np.array([[0, 1, 2], [1, 3, 2]])


def _quad_corners(size: np.ndarray) -> np.ndarray:
    flat = int(np.argmin(size))
    a, b = [k for k in range(3) if k != flat]
    corners = np.zeros((4, 3))
    corners[:, a] = [-0.5, 0.5, -0.5, 0.5]
    corners[:, b] = [-0.5, -0.5, 0.5, 0.5]
    return corners


def part_meshes(parts: Sequence[Part]) -> PartMeshes:
    """Triangle meshes of ``parts`` (one block of vertices and triangles per part).

    Parameters
    ----------
    parts : sequence of Part
        World-frame primitives; sizes must be positive except a quad's one zero extent.

    Returns
    -------
    PartMeshes
    """
    verts, tris = [], []
    for part in parts:  # one entry per primitive (hundreds per room), not per point
        if part.shape == "quad":
            local, faces = _quad_corners(part.size), _QUAD_FACES
        else:
            local, faces = _TEMPLATES[part.shape]
        c, s = np.cos(part.yaw), np.sin(part.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        verts.append((local * part.size) @ rot.T + part.center)
        tris.append(faces)
    vertex_offsets = np.concatenate([[0], np.cumsum([len(v) for v in verts])]).astype(np.int64)
    triangle_offsets = np.concatenate([[0], np.cumsum([len(t) for t in tris])]).astype(np.int64)
    return PartMeshes(np.concatenate(verts).astype(np.float32),
                      np.concatenate(tris).astype(np.uint32), vertex_offsets, triangle_offsets)


def wall_cells(length: float, height: float,
               openings: Sequence[tuple[float, float, float, float]]) -> np.ndarray:
    """Rectangles covering a wall except its openings.

    Parameters
    ----------
    length, height : float, metres
        The wall spans u in [0, length] along the wall and v in [0, height] up.
    openings : sequence of (u0, u1, v0, v1)
        Door and window holes, inside the wall and not overlapping each other.

    Returns
    -------
    ndarray of shape (n_cells, 4)
        ``(u0, u1, v0, v1)`` of each solid cell; the cells tile the wall minus the holes.

    Examples
    --------
    >>> wall_cells(4.0, 3.0, [(1.0, 2.0, 0.0, 2.0)]).tolist()
    [[0.0, 1.0, 0.0, 3.0], [1.0, 2.0, 2.0, 3.0], [2.0, 4.0, 0.0, 3.0]]
    """
    holes = np.asarray(openings, dtype=float).reshape(-1, 4)
    us = np.unique(np.concatenate([[0.0, length], holes[:, :2].ravel()]))
    cells = []
    for u0, u1 in zip(us[:-1], us[1:], strict=True):  # a few columns per wall
        mid = (u0 + u1) / 2
        cover = holes[(holes[:, 0] < mid) & (holes[:, 1] > mid)]
        vs = np.unique(np.concatenate([[0.0, height], cover[:, 2:].ravel()]))
        for v0, v1 in zip(vs[:-1], vs[1:], strict=True):
            vmid = (v0 + v1) / 2
            if not ((cover[:, 2] < vmid) & (cover[:, 3] > vmid)).any():
                cells.append((u0, u1, v0, v1))
    return np.asarray(cells, dtype=float).reshape(-1, 4)

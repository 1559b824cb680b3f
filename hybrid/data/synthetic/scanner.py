"""Terrestrial-scanner simulation of a room layout with Open3D's ``RaycastingScene``.

All primitives of the layout go into the scene as one triangle mesh (triangle id ->
part -> class, instance and colour). A scanner at about 1.5 m casts rays on a regular
spherical grid (azimuth x elevation, elevation -60 to +90 degrees: the tripod hides the
cone below it); the first hit is the point, so occlusion shadows come for free and the
areal density falls with range (a fixed angular step spreads over r^2). A return is
kept with probability ``exp(-range / range_falloff) * (0.3 + 0.7 |cos incidence|)``,
the range gets Gaussian noise, and rays are subsampled (or the grid refined) so the
cloud has exactly the requested number of points; with density evening
(:func:`even_out`) the scanners cast more and the registered cloud is thinned towards
an even spacing. Colours are the primitive's base colour under the room's lighting
(:func:`lit`: ceiling lights with orientation and distance fall-off, daylight from
above, exposure and white balance) plus sensor noise. The RGB-D capture
(:mod:`hybrid.data.synthetic.rgbd`) shares the scene, the lighting and the cloud
assembly.
"""

from __future__ import annotations

import logging

import numpy as np
import open3d as o3d

from hybrid.data.cloud import LabeledCloud
from hybrid.data.synthetic.meshes import part_meshes
from hybrid.data.synthetic.room import RoomLayout
from hybrid.errors import InputError

log = logging.getLogger(__name__)

#: Elevation range of the ray grid, degrees above the horizon.
ELEVATION: tuple[float, float] = (-60.0, 90.0)
_CHUNK_RAYS = 1 << 20  # rays cast per call: bounds the memory of a 4M-point room
_MAX_PASSES = 4


def check_scan_args(points: int, noise: float, range_falloff: float) -> tuple[int, float, float]:
    """Validate the scanning knobs; returns them as (int, float, float)."""
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points <= 0:
        raise InputError(f"points must be a positive integer (target points per room), "
                         f"got {points!r}")
    if not (isinstance(noise, (int, float, np.floating)) and np.isfinite(noise) and noise >= 0):
        raise InputError(f"noise must be a finite range noise >= 0 in metres (e.g. 0.005), "
                         f"got {noise!r}")
    if not (isinstance(range_falloff, (int, float, np.floating)) and range_falloff > 0):
        raise InputError(f"range_falloff must be > 0 metres (float('inf') keeps every "
                         f"return), got {range_falloff!r}")
    return int(points), float(noise), float(range_falloff)


def free_floor(layout: RoomLayout, rng: np.random.Generator, clearance: float,
               candidates: int = 512) -> np.ndarray:
    """Random floor positions (n, 2) at least 0.3 m from the walls and ``clearance``
    metres from every obstacle rectangle (maybe none)."""
    w, d, _ = layout.size
    cand = rng.uniform(0.3, [max(w - 0.3, 0.3), max(d - 0.3, 0.3)], size=(candidates, 2))
    obs = layout.obstacles
    blocked = ((cand[:, None, 0] > obs[None, :, 0] - clearance)
               & (cand[:, None, 0] < obs[None, :, 2] + clearance)
               & (cand[:, None, 1] > obs[None, :, 1] - clearance)
               & (cand[:, None, 1] < obs[None, :, 3] + clearance)).any(axis=1)
    return cand[~blocked]


def rect_distance(xy: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Distance (n,) in metres from each point (n, 2) to the nearest rectangle
    ``(x0, y0, x1, y1)`` of ``rects`` (m, 4) (0 inside one; inf when there are none)."""
    dx = np.maximum(np.maximum(rects[None, :, 0] - xy[:, None, 0], xy[:, None, 0]
                               - rects[None, :, 2]), 0.0)
    dy = np.maximum(np.maximum(rects[None, :, 1] - xy[:, None, 1], xy[:, None, 1]
                               - rects[None, :, 3]), 0.0)
    return np.hypot(dx, dy).min(axis=1, initial=np.inf)


def place_scanners(layout: RoomLayout, count: int, rng: np.random.Generator,
                   height: float = 1.5, clearance: float = 0.35,
                   among: float = 0.6) -> np.ndarray:
    """Scanner positions on free floor among the furniture, spread out.

    A surveyor sets the tripod in the gaps between the furniture, not in the empty
    middle of a room: the positions are drawn from the free floor within ``among``
    metres beyond the clearance of some obstacle (all the free floor when none is that
    close), then spread out by farthest-point choice.

    Parameters
    ----------
    layout : RoomLayout
    count : int
        Number of scanners (>= 1).
    rng : numpy.random.Generator
    height : float, default=1.5
        Mean scanner height in metres (each position jitters by ±0.1 m).
    clearance : float, default=0.35
        Minimum distance in metres to any obstacle rectangle (0.1 m where the room has
        no such floor; the room's centre where it has none either).
    among : float, default=0.6
        Positions are at most ``clearance + among`` metres from an obstacle where the
        room has such free floor.

    Returns
    -------
    ndarray of shape (count, 3), float64, metres
    """
    free = free_floor(layout, rng, clearance)
    if len(free) == 0:  # a full small room: squeeze the tripod in where it stands
        free = free_floor(layout, rng, min(clearance, 0.1))
    if len(free) == 0:
        w, d, _ = layout.size
        log.warning("no free floor for a scanner in a %.1f x %.1f m room; using the centre",
                    w, d)
        free = np.array([[w / 2, d / 2]])
    near = rect_distance(free, layout.obstacles) <= clearance + among
    if near.any():
        free = free[near]
    chosen = [free[0]]
    for _ in range(count - 1):  # at most a few scanners
        gap = np.min(np.linalg.norm(free[:, None] - np.asarray(chosen)[None], axis=2), axis=1)
        chosen.append(free[int(np.argmax(gap))])
    z = height + rng.uniform(-0.1, 0.1, count)
    return np.column_stack([np.asarray(chosen), z])


def raycasting_scene(layout: RoomLayout) -> tuple[o3d.t.geometry.RaycastingScene, np.ndarray]:
    """The scene (all primitives as one triangle mesh) and the part index of each
    triangle (``primitive_ids`` of a hit -> index into ``layout.parts``)."""
    meshes = part_meshes(layout.parts)
    part_of = np.repeat(np.arange(len(layout.parts)), np.diff(meshes.triangle_offsets))
    # triangles index their part's vertex block: shift them to the whole vertex array
    triangles = meshes.triangles.astype(np.int64) + meshes.vertex_offsets[part_of, None]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(meshes.vertices),
                        o3d.core.Tensor(triangles.astype(np.uint32)))
    return scene, part_of


def _grid_directions(n_rays: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """Elevations (radians) of a spherical grid of about ``n_rays`` rays, and its number
    of azimuth steps; equal angular steps, randomly offset."""
    lo, hi = np.radians(ELEVATION)
    step = np.sqrt(2 * np.pi * (hi - lo) / n_rays)
    n_az = max(8, int(round(2 * np.pi / step)))
    n_el = max(2, int(round((hi - lo) / step)))
    el = lo + (np.arange(n_el) + rng.random()) * (hi - lo) / n_el
    return el, n_az


def _cast(scene: o3d.t.geometry.RaycastingScene, origin: np.ndarray, n_rays: int,
          noise: float, range_falloff: float,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Kept returns of one grid: points (k,3) f32, normals (k,3) f32, triangle ids, rays cast."""
    el, n_az = _grid_directions(n_rays, rng)
    az = (np.arange(n_az) + rng.random()) * 2 * np.pi / n_az
    cos_az, sin_az = np.cos(az).astype(np.float32), np.sin(az).astype(np.float32)
    rows = max(1, _CHUNK_RAYS // n_az)
    xyz, normals, gids = [], [], []
    for r0 in range(0, len(el), rows):  # chunks of ~1M rays
        e = el[r0:r0 + rows].astype(np.float32)
        dirs = np.empty((len(e), n_az, 3), np.float32)
        dirs[..., 0] = np.cos(e)[:, None] * cos_az
        dirs[..., 1] = np.cos(e)[:, None] * sin_az
        dirs[..., 2] = np.sin(e)[:, None]
        dirs = dirs.reshape(-1, 3)
        rays = np.concatenate([np.broadcast_to(origin.astype(np.float32), dirs.shape), dirs], 1)
        hit = scene.cast_rays(o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy()
        nrm = hit["primitive_normals"].numpy()
        cos_inc = np.abs(np.einsum("ij,ij->i", nrm, dirs))
        keep_p = np.exp(-np.where(np.isfinite(t), t, 0) / range_falloff) * (0.3 + 0.7 * cos_inc)
        keep = np.isfinite(t) & (rng.random(len(t)) < keep_p)
        t_k, d_k, n_k = t[keep], dirs[keep], nrm[keep]
        if noise > 0:
            t_k = t_k + rng.normal(0.0, noise, len(t_k)).astype(np.float32)
        xyz.append(origin.astype(np.float32) + d_k * t_k[:, None])
        flip = np.einsum("ij,ij->i", n_k, d_k) > 0  # face the scanner
        n_k[flip] *= -1
        normals.append(n_k)
        gids.append(hit["primitive_ids"].numpy()[keep].astype(np.int64))
    return np.concatenate(xyz), np.concatenate(normals), np.concatenate(gids), len(el) * n_az


def _scan_one(scene: o3d.t.geometry.RaycastingScene, origin: np.ndarray, target: int,
              noise: float, range_falloff: float, rng: np.random.Generator
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exactly ``target`` returns from one scanner (fewer only if the room cannot give them)."""
    got: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    have, rate = 0, 0.6  # expected share of rays that return
    for _ in range(_MAX_PASSES):  # refine with a second, offset grid when short
        n_rays = int(np.ceil((target - have) / rate * 1.1)) + 1000
        part = _cast(scene, origin, n_rays, noise, range_falloff, rng)
        got.append(part[:3])
        have += len(part[0])
        rate = max(len(part[0]) / part[3], 1e-3)
        if have >= target:
            break
    xyz, normals, gids = (np.concatenate(a) for a in zip(*got, strict=True))
    if have < target:
        log.warning("scanner at %s returned %d of %d points", np.round(origin, 2), have, target)
        return xyz, normals, gids
    pick = np.sort(rng.choice(have, target, replace=False))
    return xyz[pick], normals[pick], gids[pick]


def lit(layout: RoomLayout, xyz: np.ndarray, normals: np.ndarray,
        base: np.ndarray) -> np.ndarray:
    """Colours (float, 0-255 scale, unclipped) of surface points under the room's lighting.

    ``base * (ambient + (1 - ambient) * min(1.2, 1.5 * direct) + sky * n_z) * gain * tint``:
    ``direct`` sums ``|n . l| / d / (1 + (d / 3.5 m)^2)`` over the ceiling lights (shading
    by orientation and distance), the sky term brightens upward-facing surfaces (daylight
    from above), ``gain`` is the exposure and ``tint`` the white balance.

    Parameters
    ----------
    layout : RoomLayout
        Supplies ``lights``, ``gain``, ``tint``, ``ambient`` and ``sky``.
    xyz, normals : ndarray of shape (n, 3), float32
    base : ndarray of shape (n, 3), float
        Base colour (0-255) of the hit primitive.

    Returns
    -------
    ndarray of shape (n, 3), float32
    """
    direct = np.zeros(len(xyz), np.float32)
    for light in layout.lights.astype(np.float32):  # a few lights per room
        v = light - xyz
        dist = np.linalg.norm(v, axis=1) + 1e-6
        direct += np.abs(np.einsum("ij,ij->i", normals, v)) / dist / (1 + (dist / 3.5) ** 2)
    light = layout.ambient + (1 - layout.ambient) * np.minimum(1.2, 1.5 * direct)
    light = light + layout.sky * normals[:, 2]
    return (base * (light * layout.gain)[:, None] * layout.tint).astype(np.float32)


def shade(layout: RoomLayout, xyz: np.ndarray, normals: np.ndarray, base: np.ndarray,
          rng: np.random.Generator) -> np.ndarray:
    """:func:`lit` colours plus sensor noise (sd 3 per channel), as uint8 RGB.

    Parameters
    ----------
    layout : RoomLayout
    xyz, normals : ndarray of shape (n, 3), float32
    base : ndarray of shape (n, 3), float
        Base colour (0-255) of the hit primitive.
    rng : numpy.random.Generator
        Sensor noise.

    Returns
    -------
    ndarray of shape (n, 3), uint8
    """
    rgb = lit(layout, xyz, normals, base)
    rgb += rng.normal(0.0, 3.0, rgb.shape).astype(np.float32)
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def cell_keys(xyz: np.ndarray, voxel: float) -> np.ndarray:
    """One int64 key per point naming its ``voxel``-sized grid cell (n,) int64."""
    cells = np.floor(xyz / voxel).astype(np.int64)
    cells -= cells.min(axis=0)
    dims = cells.max(axis=0) + 1
    return (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]


def even_out(xyz: np.ndarray, k: int, strength: float, voxel: float,
             rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` of the points, drawn to even out the density.

    Each point is weighted by ``count ** -strength``, ``count`` the number of points in
    its ``voxel``-sized cell, and ``k`` are drawn without replacement with probability
    proportional to the weights (Efraimidis-Spirakis keys ``log(u) / weight``). Strength
    0 is a uniform subsample (the scanner's angular density stays); 1 gives every
    occupied cell about the same number of points (density by surface area, as the
    spatially subsampled clouds of public data sets).

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), float
    k : int
        0 <= k <= n.
    strength : float
        In [0, 1].
    voxel : float
        Cell edge in metres.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of shape (k,), int64, sorted
    """
    _, inverse, counts = np.unique(cell_keys(xyz, voxel), return_inverse=True,
                                   return_counts=True)
    return weighted_sample(counts[inverse].astype(np.float64) ** -strength, k, rng)


def weighted_sample(weight: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` items drawn without replacement with probability proportional to
    ``weight`` (n,) > 0 (Efraimidis-Spirakis keys ``log(u) / weight``); (k,) int64, sorted."""
    keys = np.log(rng.random(len(weight))) / weight
    return np.sort(np.argpartition(-keys, k - 1)[:k]) if k else np.empty(0, np.int64)


def scan_layout(layout: RoomLayout, origins: np.ndarray, *, points: int, noise: float = 0.005,
                range_falloff: float = 30.0, rng: np.random.Generator | None = None,
                name: str = "", even: float = 0.0) -> LabeledCloud:
    """Scan a layout from the given scanner positions into a labeled cloud.

    Parameters
    ----------
    layout : RoomLayout
    origins : array-like of shape (n_scanners, 3), metres
        Scanner positions (inside the room).
    points : int
        Total number of points (split evenly between the scanners when ``even`` is 0).
    noise : float, default=0.005
        Standard deviation of the range noise in metres.
    range_falloff : float, default=30.0
        Range (metres) at which the return probability has dropped to 1/e.
    rng : numpy.random.Generator, optional
        Ray offsets, dropout, noise and subsampling; default ``default_rng(0)``.
    name : str, default=""
    even : float, default=0.0
        Density evening in [0, 1] (:func:`even_out`): 0 keeps the raw angular density
        of the scanners; above 0 the scanners cast ``1 + 2 * even`` times the points and
        the registered cloud is thinned to ``points`` towards an even spacing.

    Returns
    -------
    LabeledCloud
        ``xyz`` float32, ``rgb`` uint8, ``normals`` (facing the scanner), ``labels`` and
        ``instances`` of the hit primitive, ``scene = layout.scene``.

    Examples
    --------
    >>> from hybrid.data.synthetic.layouts import empty_room
    >>> room = empty_room(4.0, 3.0, 2.5)
    >>> cloud = scan_layout(room, [[2.0, 1.5, 1.5]], points=1000)
    >>> len(cloud), sorted(set(cloud.labels.tolist()))
    (1000, [0, 1, 2])
    """
    points, noise, range_falloff = check_scan_args(points, noise, range_falloff)
    even = check_fraction(even, "even")
    origins = np.asarray(origins, dtype=float)
    w, d, h = layout.size
    if origins.ndim != 2 or origins.shape[1] != 3 or len(origins) == 0:
        raise InputError(f"origins must have shape (n_scanners, 3), got {origins.shape}")
    inside = (origins > 0).all(1) & (origins < [w, d, h]).all(1)
    if not inside.all():
        raise InputError(f"scanner positions {origins[~inside].round(2).tolist()} are outside "
                         f"the room [0, {w:g}] x [0, {d:g}] x [0, {h:g}] m")
    rng = np.random.default_rng(0) if rng is None else rng
    return _scan_layout(layout, origins, points, noise, range_falloff, rng, name, even)


def check_fraction(value: object, name: str) -> float:
    """Validate a knob in [0, 1]; returns it as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not (
            0.0 <= float(value) <= 1.0):
        raise InputError(f"{name} must be a number in [0, 1], got {value!r}")
    return float(value)


def labeled_cloud(layout: RoomLayout, xyz: np.ndarray, normals: np.ndarray, part: np.ndarray,
                  rgb: np.ndarray, name: str) -> LabeledCloud:
    """The cloud of surface points given the part each lies on (labels, instances)."""
    labels = np.array([p.label for p in layout.parts], np.int64)[part]
    instances = np.array([p.instance for p in layout.parts], np.int64)[part]
    return LabeledCloud(xyz=xyz, rgb=rgb, normals=normals, labels=labels, instances=instances,
                        scene=layout.scene, name=name)


def part_table(layout: RoomLayout) -> tuple[np.ndarray, np.ndarray]:
    """Base colour (n_parts, 3) float32 and shine (n_parts,) float32 of every part."""
    return (np.array([p.color for p in layout.parts], np.float32).reshape(-1, 3),
            np.array([p.shine for p in layout.parts], np.float32))


def _scan_layout(layout: RoomLayout, origins: np.ndarray, points: int, noise: float,
                 range_falloff: float, rng: np.random.Generator, name: str,
                 even: float = 0.0) -> LabeledCloud:
    # arguments validated by scan_layout / generate_room
    scene, part_of = raycasting_scene(layout)
    cast = int(np.ceil(points * (1 + 2 * even)))
    shares = np.full(len(origins), cast // len(origins))
    shares[: cast % len(origins)] += 1
    scans = [_scan_one(scene, o, int(n), noise, range_falloff, rng)
             for o, n in zip(origins, shares, strict=True) if n > 0]
    xyz, normals, tris = (np.concatenate(a) for a in zip(*scans, strict=True))
    if even > 0:
        w, d, h = layout.size
        area = 2 * w * d + 2 * (w + d) * h  # the room box; furniture adds to it
        pick = even_out(xyz, min(points, len(xyz)), even, 3 * np.sqrt(area / cast), rng)
        xyz, normals, tris = xyz[pick], normals[pick], tris[pick]
    part = part_of[tris]
    base, _ = part_table(layout)
    rgb = shade(layout, xyz, normals, base[part], rng)
    return labeled_cloud(layout, xyz, normals, part, rgb, name)

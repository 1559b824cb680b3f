"""Hand-held RGB-D capture of a room layout: a camera walk, depth frames, voxel fusion.

The camera walks a loop through the room from one group of furniture to the next,
each frame looking down 20-45 degrees at a group's centre from 0.8-2 m (or, one frame
in 20, low on a wall), held at 0.9-1.9 m, so furniture and the floor around it fill the
frames, the floor behind and distant walls are seen less, and the ceiling hardly at all,
as in hand-held scans (:func:`camera_path`). Each frame
casts one ray per pixel of a Kinect-like camera (58.5 x 45.6 degrees, 0.4-3 m
depth) through the same ``RaycastingScene`` as the scanner. A depth pixel is lost on
specular surfaces unless seen near normal incidence (``|cos| >= shine``: glass 0.9,
screens 0.8, metal 0.35), on dark surfaces beyond ``3 m * luminance / 60`` (base
luminance of 0-255; dark cloth and screens stay holes unless seen up close), at grazing
incidence (``|cos| < 0.15``) and at random (5 %); the depth gets Gaussian noise
``noise * (0.4 + 0.6 z^2)`` (z in metres: ``noise`` at 1 m, growing with the square of
the depth as a structured-light sensor's does). Each frame has its own exposure
(auto-exposure, sd 8 %).

Fusion: the points of all frames are binned into cubic voxels whose size is tuned so
the room gives about twice the requested number of voxels; in each voxel the
instance seen most wins, and the voxel's point is the mean position, colour and normal
of that instance's samples (noise averages out as in TSDF fusion). That gives an even,
mesh-vertex-like spacing (about 1-2 cm for 200k points in a bedroom). The voxels are
then subsampled to exactly ``points`` with probability proportional to their fusion
weight (samples of the winning instance): surfaces seen often and from close by stay
dense, glimpsed ones thin out, as low-weight voxels do in a fused mesh.
"""
from __future__ import annotations

import logging

import numpy as np
import open3d as o3d

from hybrid.data.cloud import LabeledCloud
from hybrid.data.synthetic import scanner
from hybrid.data.synthetic.room import RoomLayout
from hybrid.errors import InputError

log = logging.getLogger(__name__)

#: Field of view (degrees, horizontal x vertical) and depth range (metres) of the camera.
FOV: tuple[float, float] = (58.5, 45.6)
DEPTH_RANGE: tuple[float, float] = (0.4, 3.0)
_OVERSAMPLE = 3.0  # depth samples per fused point: several frames see each voxel
_SURPLUS = 2.0  # fused voxels per point before the weight-driven subsample
#: Camera distance to its target (metres, along the line of sight) and downward pitch
#: (degrees) of a hand-held walk; objects within GROUP_REACH metres form a group.
DISTANCE: tuple[float, float] = (0.8, 2.0)
PITCH: tuple[float, float] = (20.0, 45.0)
GROUP_REACH = 1.0


def camera_path(layout: RoomLayout, views: int, rng: np.random.Generator) -> tuple[np.ndarray,
                                                                                      np.ndarray]:
    """Camera centres and look-at targets of a hand-held walk through the furniture.

    A person scanning a room walks from one group of furniture to the next and films
    each from close by, looking down at it. Each frame (95 %) aims at the centre of a
    furniture group: a random floor object and the objects within :data:`GROUP_REACH`
    of it (footprint centres weighted by area, at half their mean height); the rest aim
    low on a wall. The camera stands 0.8-2 m from the target (along the line of sight)
    on the room's side of it, looking down 20-45 degrees, held at 0.9-1.9 m; a
    position inside furniture taller than the camera moves to the nearest free floor.
    The frames are ordered by their angle about the room's centre, a loop.

    Returns
    -------
    centres, targets : ndarray of shape (views, 3), float64, metres
    """
    w, d, h = layout.size
    targets = np.column_stack([rng.uniform(0.2, w - 0.2, views), rng.uniform(0.2, d - 0.2, views),
                               rng.uniform(0.2, 1.2, views)])
    side = rng.integers(4, size=views)  # wall targets: on one of the four walls
    targets[side == 0, 1], targets[side == 1, 0] = 0.0, w
    targets[side == 2, 1], targets[side == 3, 0] = d, 0.0
    objects = layout.objects
    if len(objects):
        centre = (objects[:, :2] + objects[:, 2:4]) / 2
        area = np.prod(objects[:, 2:4] - objects[:, :2], axis=1) + 1e-3
        pick = rng.integers(len(objects), size=views)
        group = (np.linalg.norm(centre[pick][:, None] - centre[None], axis=2)
                 <= GROUP_REACH) * area  # (views, n_objects) weights of each frame's group
        group /= group.sum(axis=1, keepdims=True)
        on_group = np.column_stack([group @ centre, 0.5 * (group @ objects[:, 4])])
        use = rng.random(views) < 0.95
        targets[use] = on_group[use]
    back = np.array([w / 2, d / 2]) - targets[:, :2]  # the camera is on the room's side
    heading = np.arctan2(back[:, 1], back[:, 0]) + rng.uniform(-0.7, 0.7, views)
    pitch = np.radians(rng.uniform(*PITCH, views))
    dist = rng.uniform(*DISTANCE, views)
    spot = targets[:, :2] + (dist * np.cos(pitch))[:, None] * np.column_stack(
        [np.cos(heading), np.sin(heading)])
    spot = np.clip(spot, 0.3, [w - 0.3, d - 0.3])
    z = np.clip(targets[:, 2] + dist * np.sin(pitch), 0.9, min(1.9, h - 0.3))
    if len(objects):
        inside = ((spot[:, None] > objects[None, :, :2]) & (spot[:, None] < objects[None, :, 2:4])
                  ).all(axis=2) & (objects[None, :, 4] > z[:, None] - 0.3)
        blocked = inside.any(axis=1)
        if blocked.any():
            free = scanner.free_floor(layout, rng, clearance=0.1)
            if len(free):
                nearest = np.argmin(np.linalg.norm(spot[blocked, None] - free[None], axis=2), 1)
                spot[blocked] = free[nearest]
    centres = np.column_stack([spot, z])
    tour = np.argsort(np.arctan2(centres[:, 1] - d / 2, centres[:, 0] - w / 2))
    return centres[tour], targets[tour]


def _frame_rays(centre: np.ndarray, target: np.ndarray, width: int,
                height: int) -> np.ndarray:
    """Rays (width * height, 6) float32 of a pinhole camera at ``centre`` looking at
    ``target`` (roll 0); directions have unit length along the optical axis's depth."""
    forward = target - centre
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right) + 1e-12
    up = np.cross(right, forward)
    tx, ty = np.tan(np.radians(FOV[0]) / 2), np.tan(np.radians(FOV[1]) / 2)
    u = (np.arange(width) + 0.5) / width * 2 - 1
    v = (np.arange(height) + 0.5) / height * 2 - 1
    uu, vv = np.meshgrid(u * tx, v * ty)
    # t along these directions is the pixel's depth z (not its range)
    dirs = forward + uu.reshape(-1, 1) * right + vv.reshape(-1, 1) * up
    return np.concatenate([np.broadcast_to(centre, dirs.shape), dirs], 1).astype(np.float32)


def capture_rgbd(layout: RoomLayout, *, points: int, views: int, noise: float,
                 rng: np.random.Generator, name: str = "") -> LabeledCloud:
    """Capture and fuse a room with a hand-held RGB-D camera (inputs validated by the
    caller, :func:`hybrid.data.synthetic.generate_room`).

    Parameters
    ----------
    layout : RoomLayout
    points : int
        Points of the fused cloud (exact unless the frames see fewer voxels: logged).
    views : int
        Number of depth frames along the walk.
    noise : float
        Depth noise sd at 1 m, metres.
    rng : numpy.random.Generator
    name : str, default=""

    Returns
    -------
    LabeledCloud
        As :func:`hybrid.data.synthetic.scanner.scan_layout`; normals face the camera.
    """
    scene, part_of = scanner.raycasting_scene(layout)
    base, shine = scanner.part_table(layout)
    luminance = base @ np.array([0.299, 0.587, 0.114], np.float32)
    centres, targets = camera_path(layout, views, rng)
    pixels = points * _OVERSAMPLE / views / 0.75  # about 3/4 of the pixels give depth
    height = max(8, int(round(np.sqrt(pixels * 3 / 4))))
    width = max(8, int(round(height * 4 / 3)))
    xyz, normals, parts, colours = [], [], [], []
    for centre, target in zip(centres, targets, strict=True):  # tens of frames
        rays = _frame_rays(centre, target, width, height)
        hit = scene.cast_rays(o3d.core.Tensor(rays))
        z = hit["t_hit"].numpy()
        ok = np.isfinite(z) & (z > DEPTH_RANGE[0]) & (z < DEPTH_RANGE[1])
        tri = np.where(ok, hit["primitive_ids"].numpy(), 0).astype(np.int64)
        part = part_of[tri]
        dirs = rays[:, 3:]
        nrm = hit["primitive_normals"].numpy()
        cos_inc = np.abs(np.einsum("ij,ij->i", nrm, dirs)) / np.linalg.norm(dirs, axis=1)
        # specular surfaces return only near normal incidence, dark ones only up close
        reach = DEPTH_RANGE[1] * np.clip(luminance[part] / 60, 0.1, 1.0)
        ok &= (cos_inc >= np.maximum(shine[part], 0.15)) & (z <= reach)
        ok &= rng.random(len(z)) >= 0.05
        z, dirs, nrm, part = z[ok], dirs[ok], nrm[ok], part[ok]
        z = z + rng.normal(0.0, 1.0, len(z)).astype(np.float32) * noise * (0.4 + 0.6 * z**2)
        p = centre.astype(np.float32) + dirs * z[:, None]
        flip = np.einsum("ij,ij->i", nrm, dirs) > 0  # face the camera
        nrm[flip] *= -1
        exposure = float(np.exp(rng.normal(0.0, 0.08)))
        colours.append(scanner.lit(layout, p, nrm, base[part]) * exposure)
        xyz.append(p)
        normals.append(nrm)
        parts.append(part)
    xyz, normals, parts, colours = (np.concatenate(a) for a in (xyz, normals, parts, colours))
    if len(xyz) == 0:
        raise InputError(f"none of the {views} RGB-D frames saw a surface; use more views")
    instances = np.array([p.instance for p in layout.parts], np.int64)[parts]
    fused = _fuse(xyz, normals, colours, parts, instances, points, rng)
    xyz, normals, colours, part = fused
    rgb = np.clip(np.rint(colours + rng.normal(0.0, 3.0, colours.shape)), 0, 255).astype(np.uint8)
    return scanner.labeled_cloud(layout, xyz, normals, part, rgb, name)


def _voxel_size(xyz: np.ndarray, target: int) -> float:
    """Voxel edge (metres) giving about ``target`` occupied voxels: surfaces fill
    voxels in proportion to 1 / edge^2, so two corrections from a first guess suffice."""
    size = 0.02
    for _ in range(2):
        keys = np.sort(scanner.cell_keys(xyz, size))  # sorting beats np.unique's hashing
        occupied = 1 + np.count_nonzero(keys[1:] != keys[:-1])
        size *= np.sqrt(occupied / target)
    return float(size)


def _fuse(xyz: np.ndarray, normals: np.ndarray, colours: np.ndarray, parts: np.ndarray,
          instances: np.ndarray, points: int, rng: np.random.Generator
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One point per voxel (the majority instance's mean), subsampled to ``points`` with
    probability proportional to each voxel's number of samples (its fusion weight)."""
    size = _voxel_size(xyz, int(points * _SURPLUS))
    for _ in range(4):  # a few voxels short: shrink them a little
        _, voxel = np.unique(scanner.cell_keys(xyz, size), return_inverse=True)
        # group samples by (voxel, instance); the biggest group of each voxel wins
        groups, group_of, group_n = np.unique(voxel * (instances.max() + 1) + instances,
                                              return_inverse=True, return_counts=True)
        group_voxel = groups // (instances.max() + 1)
        order = np.lexsort((-group_n, group_voxel))
        first = np.ones(len(order), bool)
        first[1:] = group_voxel[order[1:]] != group_voxel[order[:-1]]
        winners = order[first]
        if len(winners) >= points or size < 0.004:
            break
        size *= 0.9
    if len(winners) < points:
        log.warning("RGB-D frames saw %d voxels, fewer than the %d points asked", len(winners),
                    points)
    # keep voxels by their fusion weight (samples of the winning instance): surfaces seen
    # often and from close by are kept dense, glimpsed ones (far floor, distant walls) thin
    winners = winners[scanner.weighted_sample(group_n[winners].astype(np.float64),
                                              min(points, len(winners)), rng)]
    slot = np.full(len(groups), -1, np.int64)
    slot[winners] = np.arange(len(winners))
    member = slot[group_of]
    keep = member >= 0
    m = member[keep]
    n = np.bincount(m, minlength=len(winners)).astype(np.float64)[:, None]

    def mean(values: np.ndarray) -> np.ndarray:
        return np.stack([np.bincount(m, values[keep, c], len(winners))
                         for c in range(values.shape[1])], 1) / n

    part, one = np.empty(len(winners), np.int64), np.empty((len(winners), 3), np.float32)
    part[m], one[m] = parts[keep], normals[keep]  # any sample's part and normal
    nrm = mean(normals)
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    # both faces of a thin part in one voxel cancel out: keep one sample's normal there
    nrm = np.where(length > 0.5, nrm / np.maximum(length, 1e-12), one)
    return (mean(xyz).astype(np.float32), nrm.astype(np.float32), mean(colours).astype(np.float32),
            part)

"""Placement rules of the synthetic rooms: ``(room, element, count, parent) -> [Placed]``.

Each rule of :data:`PLACERS` (described in :data:`hybrid.data.synthetic.scenes.PLACEMENTS`)
draws poses for up to ``count`` instances of an element and builds those that fit: a
floor object must lie inside the room and may overlap only reserved rectangles that
allow its height (a chair may go under its own table: the rule passes the parent's
rectangle as ``ignore``); wall objects avoid openings and each other; objects on a
support surface avoid each other. What finds no room is skipped.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hybrid.data.synthetic.fixtures import CURTAIN_REACH, DOUBLE_DOOR
from hybrid.data.synthetic.room import Placed, Pose, Room, footprint, half_extents, local_rect
from hybrid.data.synthetic.scenes import Element

Placer = Callable[[Room, Element, "int | None", "Placed | None"], list]


def _place_opening(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Doors and windows: a hole in a wall plus the frame/panel/pane object."""
    out = []
    is_door = el.kind == "door"
    corner = 0.15 if is_door else CURTAIN_REACH + 0.1  # curtains must not cross a corner
    for _ in range(count):
        size, seed = room.model(el)
        w = size[0]
        z0 = room.rng.uniform(*el.elevation)
        h = min(size[2], room.height - z0 - (0.3 if is_door else 0.25))
        for _ in range(40):
            spot = room.wall_spot(w, corner)
            if spot is None or not room.wall_free(spot[0], spot[1] - w / 2, spot[1] + w / 2,
                                                  z0, z0 + h, 0.15):
                continue
            side, u = spot
            pose = room.wall_pose(side, u, 0.0, z0)
            if is_door:  # keep the swing area (one leaf deep) free of everything
                leaf = w / 2 if w > DOUBLE_DOOR else w
                swing = local_rect(pose, -w / 2 - 0.1, w / 2 + 0.1, 0.0, leaf + 0.1)
                if room.overlaps(swing)[0].any():
                    continue
                room.reserve(swing, 0.0, 2.0)
            else:  # only furniture lower than the sill in front of a window
                room.reserve(local_rect(pose, -w / 2, w / 2, 0.0, 0.3), z0, 0.0)
            room.openings[side].append((u - w / 2, u + w / 2, z0, z0 + h))
            instance = room.emit(el, room.make(el, np.array([w, 0.0, h]), seed), pose)
            out.append(Placed(*pose, np.array([w, 0.0, h]), None, None, instance=instance))
            break
    return out


def _place_wall_mount(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Boards, screens, pictures on a wall, where nothing taller than their bottom stands."""
    out = []
    for _ in range(count):
        size, seed = room.model(el)
        w = size[0]
        z0 = room.rng.uniform(*el.elevation)
        h = min(size[2], room.height - z0 - 0.1)
        if h <= 0.05:
            continue
        for _ in range(40):
            spot = room.wall_spot(w, 0.2)
            if spot is None or not room.wall_free(spot[0], spot[1] - w / 2, spot[1] + w / 2,
                                                  z0, z0 + h, 0.1):
                continue
            side, u = spot
            pose = room.wall_pose(side, u, 0.0, z0)
            strip = local_rect(pose, -w / 2, w / 2, 0.0, max(0.4, size[1]))
            hit, r = room.overlaps(strip)
            if (hit & (r[:, 5] > z0)).any():
                continue
            room.reserve(strip, z0, 0.0)
            room.mounted[side].append((u - w / 2, u + w / 2, z0, z0 + h))
            built_size = np.array([w, size[1], h])
            instance = room.emit(el, room.make(el, built_size, seed), pose)
            out.append(Placed(*pose, built_size, None, None, instance=instance))
            break
    return out


def _place_below(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Under the parent window, on the wall (radiators): as wide as the window at most."""
    size, seed = room.model(el)
    w = min(size[0], parent.size[0])
    z0 = room.rng.uniform(*el.elevation)
    h = min(size[2], parent.z - z0 - 0.12)
    if h < 0.2:
        return []
    built_size = np.array([w, size[1], h])
    pose = (parent.x, parent.y, z0, parent.yaw)
    rect = footprint(pose, built_size)  # the window's strip allows what is under its sill
    x0, y0, x1, y1 = rect
    c, s = np.cos(parent.yaw), np.sin(parent.yaw)  # the box stands in front of the wall
    shift = (-s * size[1] / 2, c * size[1] / 2)
    rect = (x0 + shift[0], y0 + shift[1], x1 + shift[0], y1 + shift[1])
    hit, r = room.overlaps(rect)
    if (hit & (r[:, 4] < z0 + h)).any():
        return []
    room.reserve(rect, 0.0, z0 + h)
    instance = room.emit(el, room.make(el, built_size, seed), pose)
    return [Placed(*pose, built_size, None, None, instance=instance)]

def _place_ceiling(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Beams across the short side, evenly spaced; lights clear of beams and each other."""
    size, seed = room.model(el)
    w, d, h = room.width, room.depth, room.height
    out = []
    if el.kind == "beam":
        along_y = w >= d
        pitch = max(w, d) / (count + 1)
        for i in range(count):
            t = pitch * (i + 1 + room.rng.uniform(-0.15, 0.15))
            pose = (t, d / 2, h, 0.0) if along_y else (w / 2, t, h, np.pi / 2)
            beam_size = np.array([size[0], d if along_y else w, size[2]])
            instance = room.emit(el, room.make(el, beam_size, seed), pose)
            room.ceiling_rects.append(footprint(pose, beam_size))
            out.append(Placed(*pose, beam_size, None, None, instance=instance))
        return out
    for _ in range(count):
        for _ in range(40):
            yaw = float(room.rng.integers(2)) * np.pi / 2
            ex, ey = half_extents(size[0], size[1], yaw)
            if 2 * ex + 0.6 > w or 2 * ey + 0.6 > d:
                break
            x = room.rng.uniform(ex + 0.3, w - ex - 0.3)
            y = room.rng.uniform(ey + 0.3, d - ey - 0.3)
            rect = (x - ex - 0.2, y - ey - 0.2, x + ex + 0.2, y + ey + 0.2)
            if any(a0 < rect[2] and a2 > rect[0] and a1 < rect[3] and a3 > rect[1]
                   for a0, a1, a2, a3 in room.ceiling_rects):
                continue
            instance = room.emit(el, room.make(el, size, seed), (x, y, h, yaw))
            room.ceiling_rects.append(rect)
            room.lights.append((x, y, h - 0.1))
            out.append(Placed(x, y, h, yaw, size, None, None, instance=instance))
            break
    return out


def _place_wall(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    out = []
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose | None:
            spot = room.wall_spot(size[0], 0.02)
            if spot is None:
                return None
            return room.wall_pose(spot[0], spot[1], size[1] / 2 + room.rng.uniform(0.01, 0.05))

        placed = room.try_place(el, size, seed, propose)
        if placed is not None:
            out.append(placed)
    return out


def _place_wall_run(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Side by side along the free stretches of the walls (walls in random order), each
    as wide as its width range and the stretch allow, until ``count`` stand."""
    out: list[Placed] = []
    step, (w_min, w_max) = 0.05, el.size[0]
    deepest, tallest = el.size[1][1], el.size[2][1]
    for side in room.rng.permutation(4):
        # which 5 cm slices of the strip along this wall can take the deepest, tallest one
        u = np.arange(step / 2, room.length[side], step)
        centre = (room.start[side] + u[:, None] * room.direction[side]
                  + (deepest / 2 + 0.02) * room.normal[side])
        half = np.abs(room.direction[side]) * step / 2 + np.abs(room.normal[side]) * deepest / 2
        lo, hi = centre - half, centre + half
        rects = np.asarray(room.rects, float).reshape(-1, 6)
        clash = ((lo[:, None, 0] < rects[None, :, 2]) & (hi[:, None, 0] > rects[None, :, 0])
                 & (lo[:, None, 1] < rects[None, :, 3]) & (hi[:, None, 1] > rects[None, :, 1])
                 & (tallest > rects[None, :, 4])).any(axis=1)
        edges = np.flatnonzero(np.diff(np.r_[1, clash.astype(np.int8), 1]))  # run bounds
        for a, b in zip(edges[::2], edges[1::2], strict=True):  # free slices a..b-1
            u0, u1 = a * step + 0.01, b * step - 0.01
            while len(out) < count and u1 - u0 >= w_min:
                size, seed = room.model(el)
                width = min(size[0], u1 - u0)
                if u1 - u0 - width < w_min:  # close the stretch rather than leave a gap
                    width = min(u1 - u0, w_max)
                size = np.array([width, size[1], size[2]])
                pose = room.wall_pose(int(side), u0 + width / 2, size[1] / 2 + 0.02)
                out.append(room.build(el, size, seed, pose, floor=True))
                u0 += width + 0.01
        if len(out) == count:
            break
    return out


def _place_row(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """The arrangement (wall, spacing, offset) that fits the most of ``count`` objects."""
    size, seed = room.model(el)
    w, d = size[0], size[1]
    best: list[Pose] = []
    for _ in range(20):
        side = int(room.rng.integers(4))
        if room.length[side] < room.length[(side + 1) % 4]:
            side = (side + 1) % 4  # a long wall
        gap = room.rng.uniform(0.7, 1.3)
        m = min(count, int((room.length[side] - 0.2 + gap) // (w + gap)))
        if m < 1:
            continue
        span = m * w + (m - 1) * gap
        u0 = room.rng.uniform(0.1, room.length[side] - 0.1 - span) + w / 2
        poses = [room.wall_pose(side, u0 + i * (w + gap), d / 2 + 0.03) for i in range(m)]
        fitting = [p for p in poses if room.fits(p, size)]
        if len(fitting) > len(best):
            best = fitting
        if len(best) == count:
            break
    return [room.build(el, size, seed, pose, floor=True) for pose in best]


def _place_center(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Room centre; the object shrinks (to 60 %) when it does not fit."""
    size, seed = room.model(el)
    size = size.copy()
    long_side, short_side = max(room.width, room.depth), min(room.width, room.depth)
    size[0] = min(size[0], max(long_side - 2.2, 0.8))
    size[1] = min(size[1], max(short_side - 2.2, 0.5))
    yaw = 0.0 if room.width >= room.depth else np.pi / 2
    for scale in np.linspace(1.0, 0.6, 5):
        shrunk = size * np.array([scale, np.sqrt(scale), 1.0])

        def propose() -> Pose:
            return (room.width / 2 + room.rng.uniform(-0.3, 0.3),
                    room.depth / 2 + room.rng.uniform(-0.3, 0.3), 0.0, yaw)

        placed = room.try_place(el, shrunk, seed, propose, tries=8)
        if placed is not None:
            return [placed]
    return []


def _place_grid(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """A regular grid of (possibly different) tables; the pitch leaves room for chairs."""
    biggest = np.array([el.size[0][1], el.size[1][1]])
    pitch = biggest + room.rng.uniform(1.0, 1.5, 2)
    n = np.maximum(1, ((np.array([room.width, room.depth]) - 0.6) // pitch).astype(int))
    xs = room.width / 2 + (np.arange(n[0]) - (n[0] - 1) / 2) * pitch[0]
    ys = room.depth / 2 + (np.arange(n[1]) - (n[1] - 1) / 2) * pitch[1]
    cells = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    out = []
    for x, y in cells[room.rng.permutation(len(cells))]:
        if len(out) == count:
            break
        size, seed = room.model(el)
        yaw = (np.pi / 2 if room.rng.random() < 0.3 else 0.0) + room.rng.uniform(-0.05, 0.05)
        pose = (x + room.rng.uniform(-0.1, 0.1), y + room.rng.uniform(-0.1, 0.1), 0.0, yaw)
        if room.fits(pose, size):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_cluster(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """Desks in a block in the middle of the room: two rows back to back (one row when
    the room is narrow), the rows along the room's long side, 0.9 m kept free in front
    of each desk for its chair; fewer desks if needed."""
    size, seed = room.model(el)
    w, d = size[0], size[1]
    along_x = room.width >= room.depth
    long_side, short_side = (room.width, room.depth) if along_x else (room.depth, room.width)
    rows = 2 if short_side - 2 * d > 2.6 else 1
    per_row = min(int(np.ceil(count / rows)), int((long_side - 2.0) // w))
    if per_row < 1:
        return []
    out = []
    for r in range(rows):
        for i in range(per_row):
            if len(out) == count:
                return out
            u = (i - (per_row - 1) / 2) * w  # along the long side, from the centre
            v = (r - (rows - 1) / 2) * d + room.rng.uniform(-0.1, 0.1) * (rows == 1)
            facing = np.pi if (r == 0 and rows == 2) else 0.0  # backs meet in the middle
            x, y = (room.width / 2 + u, room.depth / 2 + v) if along_x else \
                (room.width / 2 - v, room.depth / 2 + u)
            pose = (x, y, 0.0, facing + (0.0 if along_x else np.pi / 2))
            # keep 0.9 m free in front of each desk for its chair
            c, s = np.cos(pose[3]), np.sin(pose[3])
            seat_zone = (x - s * 0.45, y + c * 0.45, 0.0, pose[3])
            if room.fits(pose, size) and room.fits(seat_zone, size + [0.0, 0.9, 0.0]):
                out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_free(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    out = []
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose | None:
            yaw = room.rng.uniform(-np.pi, np.pi)
            ex, ey = half_extents(size[0], size[1], yaw)
            if 2 * ex >= room.width or 2 * ey >= room.depth:
                return None
            return (room.rng.uniform(ex, room.width - ex), room.rng.uniform(ey, room.depth - ey),
                    0.0, yaw)

        placed = room.try_place(el, size, seed, propose)
        if placed is not None:
            out.append(placed)
    return out


def _facing(x: float, y: float, tx: float, ty: float) -> float:
    """Yaw that turns an object's front (+y) at (x, y) towards (tx, ty)."""
    return float(np.arctan2(-(tx - x), ty - y))


def _place_on(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    """At random spots of the parent's support surface, clear of what is already there;
    a thing wider than the surface is shrunk to fit."""
    if parent.surface is None:
        return []
    x0, x1, y0, y1, z = parent.surface
    taken = room.on_surface.setdefault(parent.instance, [])
    out = []
    for _ in range(count):
        size, seed = room.model(el)
        w, d = min(size[0], x1 - x0), min(size[1], y1 - y0)
        if w <= 0.03 or d <= 0.01:
            return out
        for _ in range(12):
            lx = room.rng.uniform(x0 + w / 2, x1 - w / 2)
            ly = room.rng.uniform(y0 + d / 2, y1 - d / 2)
            rect = (lx - w / 2, ly - d / 2, lx + w / 2, ly + d / 2)
            if any(a0 < rect[2] and a2 > rect[0] and a1 < rect[3] and a3 > rect[1]
                   for a0, a1, a2, a3 in taken):
                continue
            taken.append(rect)
            wx, wy = parent.to_world(lx, ly)
            pose = (wx, wy, parent.z + z, parent.yaw + room.rng.uniform(-0.2, 0.2))
            out.append(room.build(el, np.array([w, d, size[2]]), seed, pose, floor=False))
            break
    return out


def _place_beside(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    size, seed = room.model(el)
    pw, pd = parent.size[0], parent.size[1]
    out = []
    for side in room.rng.permutation([-1, 1])[:count]:
        x, y = parent.to_world(side * (pw / 2 + 0.05 + size[0] / 2), -pd / 2 + size[1] / 2 + 0.02)
        pose = (x, y, 0.0, parent.yaw)
        if room.fits(pose, size):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_seat(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    size, seed = room.model(el)

    def propose() -> Pose:
        x, y = parent.to_world(room.rng.uniform(-0.15, 0.15),
                               parent.size[1] / 2 + size[1] / 2 - 0.2 + room.rng.uniform(0, 0.3))
        return x, y, 0.0, parent.yaw + np.pi + room.rng.uniform(-0.4, 0.4)

    placed = room.try_place(el, size, seed, propose, tries=10, ignore=parent.rect_index)
    return [placed] if placed is not None else []


def _place_front(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    size, seed = room.model(el)

    def propose() -> Pose:
        x, y = parent.to_world(room.rng.uniform(-0.1, 0.1),
                               parent.size[1] / 2 + size[1] / 2 + room.rng.uniform(0.35, 0.6))
        return x, y, 0.0, parent.yaw

    placed = room.try_place(el, size, seed, propose, tries=10)
    return [placed] if placed is not None else []


def _place_around(room: Room, el: Element, count: int | None, parent: Placed | None) -> list:
    """Chairs at the table's edges, facing it (round tables: at equal angles); ``count``
    None fills every side at a chair's pitch (most slots taken)."""
    size, seed = room.model(el)
    pw, pd = parent.size[0], parent.size[1]
    pitch = size[0] + room.rng.uniform(0.15, 0.3)
    if parent.outline == "round":
        n = int(np.clip(np.pi * pw // pitch, 2, 8)) if count is None else count
        angles = (np.arange(n) + room.rng.random()) * 2 * np.pi / n
        slots = [(np.cos(a) * pw / 2, np.sin(a) * pw / 2) for a in angles]
    else:
        m = max(1, int((pw - 0.1) // pitch))
        xs = (np.arange(m) - (m - 1) / 2) * pitch
        slots = [(x, sy * pd / 2) for sy in (-1, 1) for x in xs]
        if pd >= size[0] or count is None:
            slots += [(sx * pw / 2, 0.0) for sx in (-1, 1)]
        keep = (room.rng.random(len(slots)) < 0.85 if count is None
                else np.isin(np.arange(len(slots)), room.rng.permutation(len(slots))[:count]))
        slots = [slot for slot, k in zip(slots, keep, strict=True) if k]
    out = []
    for sx, sy in slots:
        off = size[1] / 2 - room.rng.uniform(-0.05, 0.2)  # pushed in up to 0.2 m
        if parent.outline == "round":
            r = np.hypot(sx, sy)
            (x, y), target = parent.to_world(sx * (1 + off / r), sy * (1 + off / r)), (parent.x, parent.y)
        elif sy:  # along a long side: face the table's axis at the same x
            (x, y), target = parent.to_world(sx, sy + np.sign(sy) * off), parent.to_world(sx, 0.0)
        else:  # at an end: face the centre
            (x, y), target = parent.to_world(sx + np.sign(sx) * off, 0.0), (parent.x, parent.y)
        pose = (x, y, 0.0, _facing(x, y, *target) + room.rng.uniform(-0.15, 0.15))
        if room.fits(pose, size, ignore=parent.rect_index):
            out.append(room.build(el, size, seed, pose, floor=True))
    return out


def _place_near(room: Room, el: Element, count: int, parent: Placed | None) -> list:
    out = []
    reach = max(parent.size[0], parent.size[1]) / 2
    for _ in range(count):
        size, seed = room.model(el)

        def propose(size: np.ndarray = size) -> Pose:
            angle = room.rng.uniform(-np.pi, np.pi)
            dist = reach + room.rng.uniform(0.3, 0.9) + size[1] / 2
            x, y = parent.x + dist * np.cos(angle), parent.y + dist * np.sin(angle)
            return x, y, 0.0, _facing(x, y, parent.x, parent.y)

        placed = room.try_place(el, size, seed, propose, tries=30)
        if placed is not None:
            out.append(placed)
    return out


#: The rule of each ``Element.placement`` (see ``PLACEMENTS`` for what each does).
PLACERS: dict[str, Placer] = {
    "opening": _place_opening, "wall_mount": _place_wall_mount, "below": _place_below,
    "ceiling": _place_ceiling, "wall": _place_wall, "wall_run": _place_wall_run,
    "row": _place_row,
    "center": _place_center, "grid": _place_grid, "cluster": _place_cluster,
    "free": _place_free, "on": _place_on, "beside": _place_beside, "seat": _place_seat,
    "front": _place_front, "around": _place_around, "near": _place_near,
}

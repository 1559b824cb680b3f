"""Fixtures of the synthetic rooms: doors, windows, boards, screens, pictures, radiators
and ceiling elements, as primitives (frame and signature of
:mod:`hybrid.data.synthetic.shapes`).

Wall elements have their local origin on the wall plane, ``+y`` into the room; a door
or window spans x in [-w/2, w/2] and z in [0, h] of its opening. Ceiling elements have
their origin on the ceiling and hang down.
"""

from __future__ import annotations

import numpy as np

from hybrid.data.synthetic.shapes import SHINE, Builder, Built, Paint, Prim, Size, box, stand

#: Door openings wider than this (metres) get two leaves.
DOUBLE_DOOR = 1.25
#: How far (metres) a window's curtains may reach past its opening on each side; the
#: placement keeps windows this far from the room's corners.
CURTAIN_REACH = 0.3


def door(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Door in an opening of width w and height h: frame, leaf or leaves, handles.

    Openings wider than :data:`DOUBLE_DOOR` get two leaves hinged at both jambs. A
    closed leaf sits just behind the wall plane; an open one swings into the room by up
    to 90 degrees (at most one leaf width). Some leaves have a glass panel.
    """
    w, _, h = size
    frame, panel, metal = paint("door"), paint("door"), paint("metal")
    prims = [box(sx * (w / 2 + 0.025), 0, (h + 0.05) / 2, 0.05, 0.14, h + 0.05, frame)
             for sx in (-1, 1)]
    prims.append(box(0, 0, h + 0.025, w + 0.1, 0.14, 0.05, frame))
    leaves = 2 if w > DOUBLE_DOOR else 1
    leaf = w / leaves
    glazed = rng.random() < 0.25
    for side in ((-1, 1) if leaves == 2 else (-1,)):
        angle = 0.0 if rng.random() < 0.4 else rng.uniform(0.15, np.pi / 2)
        # leaf and handle centres relative to the hinge at x = side * w/2, swung by `angle`
        c, s = np.cos(angle), -side * np.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        hinge = np.array([side * w / 2, 0.0])
        (px, py), (hx, hy), (gx, gy) = (hinge + rot @ np.array([-side * x, y])
                                        for x, y in ((leaf / 2, -0.03), (leaf - 0.1, 0.005),
                                                     (leaf / 2, -0.008)))
        yaw = float(np.arctan2(s, c))
        prims.append(box(px, py, h / 2, leaf - 0.01, 0.04, h - 0.01, panel, yaw))
        prims.append(box(hx, hy, 1.0, 0.12, 0.03, 0.03, metal, yaw, SHINE["metal"]))
        if glazed:
            prims.append(box(gx, gy, h * 0.68, leaf * 0.5, 0.005, h * 0.4, paint("glass"), yaw,
                             SHINE["glass"]))
    return Built(prims)


def window(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Window in an opening of width w and height h from the sill: frame, pane, extras.

    The pane is a quad just behind the wall plane; optional mullions, sill board,
    radiator-side ledge and a pair of curtains (curtains are windows in the
    Matterport3D category map) reaching at most :data:`CURTAIN_REACH` past the frame.
    """
    w, _, h = size
    frame = paint("white") if rng.random() < 0.7 else paint("wood")
    prims = [box(sx * (w / 2 + 0.025), 0, h / 2, 0.05, 0.14, h, frame) for sx in (-1, 1)]
    prims += [box(0, 0, z, w + 0.1, 0.14, 0.05, frame) for z in (-0.025, h + 0.025)]
    prims.append(Prim("quad", (0, -0.04, h / 2), (w, 0.0, h), paint("glass"), 0.0, SHINE["glass"]))
    mullions = int(rng.integers(0, 3)) if w > 1.0 else int(rng.random() < 0.4)
    prims += [box(-w / 2 + w * (i + 1) / (mullions + 1), -0.01, h / 2, 0.04, 0.06, h, frame)
              for i in range(mullions)]
    if rng.random() < 0.4:
        prims.append(box(0, -0.01, h * rng.uniform(0.55, 0.7), w, 0.06, 0.04, frame))
    if rng.random() < 0.6:
        prims.append(box(0, 0.09, -0.065, w + 0.2, 0.18, 0.03, frame))
    if rng.random() < 0.3:
        cloth, cw = paint("linen"), rng.uniform(0.25, CURTAIN_REACH + 0.1)
        # from 0.1 m under the sill to 0.2 m over the opening (the placement leaves 0.25 m)
        prims += [box(sx * (w / 2 + cw / 2 - 0.1), 0.15, h / 2 + 0.05, cw, 0.04, h + 0.3, cloth)
                  for sx in (-1, 1)]
    return Built(prims)


def board(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Wall board (white or chalk board) of width w and height h with a frame and tray."""
    w, _, h = size
    frame = paint("metal")
    prims = [box(0, 0.012, h / 2, w, 0.02, h, paint("board"))]
    prims += [box(sx * (w / 2 + 0.01), 0.02, h / 2, 0.02, 0.035, h + 0.04, frame) for sx in (-1, 1)]
    prims += [box(0, 0.02, z, w, 0.035, 0.02, frame) for z in (-0.01, h + 0.01)]
    if rng.random() < 0.6:
        prims.append(box(0, 0.05, -0.03, w * 0.6, 0.08, 0.02, frame))
    return Built(prims)


def board_stand(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Mobile whiteboard or flip chart facing +y: a board on two posts with feet."""
    w, d, h = size
    frame = paint("metal")
    panel_h = min(h - 0.8, rng.uniform(0.8, 1.1))
    prims = [box(0, 0, h - panel_h / 2 - 0.05, w, 0.03, panel_h, paint("board"))]
    prims += [stand(sx * (w / 2 + 0.02), 0, 0, 0.04, 0.04, h, frame) for sx in (-1, 1)]
    prims += [stand(sx * (w / 2 + 0.02), 0, 0, 0.05, d, 0.04, frame) for sx in (-1, 1)]
    return Built(prims)


def tv(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Wall-mounted screen (other)."""
    w, _, h = size
    return Built([box(0, 0.04, h / 2, w, 0.06, h, paint("screen"), 0.0, SHINE["screen"])])


def picture(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Framed picture or poster on a wall (other)."""
    w, _, h = size
    return Built([box(0, 0.012, h / 2, w, 0.024, h, paint("picture")),
                  box(0, 0.004, h / 2, w + 0.04, 0.008, h + 0.04, paint("wood"))])


def radiator(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Radiator or heater panel on the wall below a window (other)."""
    w, d, h = size
    white = paint("white")
    fins = max(2, int(w / 0.08))
    return Built([box(-w / 2 + (i + 0.5) * w / fins, d / 2, h / 2, w / fins - 0.02, d, h, white)
                  for i in range(fins)])


def wall_unit(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Air-conditioning unit or wall cabinet high on a wall (other)."""
    w, d, h = size
    return Built([box(0, d / 2, h / 2, w, d, h, paint("white"))])


def beam(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Ceiling beam: a box hanging down h from the ceiling (origin at the ceiling)."""
    w, d, h = size
    return Built([box(0, 0, -h / 2, w, d, h, paint("ceiling"))])


def light(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Ceiling light (other), origin at the ceiling: a flush panel, or a pendant lamp
    hanging on a cord."""
    w, d, h = size
    if rng.random() < 0.25:
        drop = rng.uniform(0.4, 0.8)
        shade = min(w, d) * 0.8
        return Built([box(0, 0, -drop / 2, 0.01, 0.01, drop, paint("metal")),
                      Prim("cylinder", (0, 0, -drop - 0.1), (shade, shade, 0.2), paint("light"))])
    return Built([box(0, 0, -h / 2 - 0.01, w, d, h, paint("light"))])


BUILDERS: dict[str, Builder] = {
    "door": door, "window": window, "board": board, "board_stand": board_stand, "tv": tv,
    "picture": picture, "radiator": radiator, "wall_unit": wall_unit, "beam": beam,
    "light": light,
}

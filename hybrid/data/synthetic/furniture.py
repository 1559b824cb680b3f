"""Objects of the synthetic rooms as primitives (boxes, cylinders, quads) in a local frame.

Local frame of every object: origin at the centre of its footprint on its support (the
floor, a table top, or the wall plane for doors, windows and wall-mounted panels),
``x`` across its width, ``+y`` its front (towards the room; a wall-mounted object's back
lies on the wall plane ``y = 0``), ``z`` up. A builder takes the object's size
``(w, d, h)`` in metres, a generator for its style choices (legs or pedestal, number of
shelves...) and a ``paint(material) -> rgb`` callable, and returns the :class:`Prim`
list plus, for objects that carry others, the support surface children stand on.

Every builder reads the generator in the same order for the same size, so one generator
seed gives one furniture model (all chairs of a conference room are alike).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

Paint = Callable[[str], np.ndarray]


class Prim(NamedTuple):
    """One primitive of an object, in the object's local frame.

    ``shape`` is ``"box"`` (``size`` = extents along local x, y, z after rotating by
    ``yaw`` about z), ``"cylinder"`` (``size`` = (diameter, diameter, height), axis z) or
    ``"quad"`` (a box with one zero extent: a single rectangle). ``center`` in metres.
    """

    shape: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    color: np.ndarray
    yaw: float = 0.0


class Surface(NamedTuple):
    """Where children stand on an object: the local rectangle x0..x1, y0..y1 at height z."""

    x0: float
    x1: float
    y0: float
    y1: float
    z: float


class Built(NamedTuple):
    prims: list[Prim]
    surface: Surface | None = None


#: Door openings wider than this (metres) get two leaves.
DOUBLE_DOOR = 1.25

Builder = Callable[[np.random.Generator, tuple[float, float, float], Paint], Built]

#: Base colours (RGB 0-255) per material; an instance takes one and jitters it.
MATERIALS: dict[str, tuple[tuple[int, int, int], ...]] = {
    "wall": ((236, 233, 226), (226, 220, 204), (212, 216, 221), (229, 224, 234),
             (204, 212, 197), (241, 238, 230), (222, 209, 190)),
    "ceiling": ((246, 246, 242), (236, 236, 231), (226, 229, 231)),
    "floor": ((152, 112, 76), (176, 136, 96), (112, 112, 118), (92, 97, 112),
              (201, 196, 186), (171, 171, 166), (150, 166, 152), (128, 92, 64)),
    "wood": ((160, 120, 80), (122, 86, 56), (190, 160, 120), (96, 66, 44), (206, 180, 140)),
    "white": ((236, 236, 232), (224, 226, 228), (244, 242, 236)),
    "metal": ((168, 170, 174), (60, 60, 64), (120, 122, 126), (36, 36, 38)),
    "laminate": ((232, 230, 224), (64, 64, 66), (170, 130, 90), (200, 200, 196)),
    "fabric": ((40, 40, 46), (150, 32, 32), (60, 90, 150), (90, 130, 90), (110, 110, 116),
               (160, 120, 80), (70, 50, 90)),
    "linen": ((240, 240, 234), (200, 212, 232), (222, 202, 200), (182, 204, 182),
              (236, 226, 200)),
    "blanket": ((70, 90, 140), (160, 60, 60), (200, 180, 140), (90, 120, 100), (230, 230, 226),
                (120, 100, 150)),
    "sofa": ((120, 120, 126), (80, 90, 122), (132, 90, 70), (70, 100, 80), (172, 162, 142),
             (60, 60, 66), (150, 60, 50)),
    "bright": ((200, 60, 60), (230, 180, 60), (60, 120, 180), (90, 160, 110), (170, 100, 170),
               (240, 140, 90), (240, 230, 210)),
    "glass": ((172, 200, 214), (150, 180, 200), (190, 210, 222), (132, 160, 170)),
    "board": ((246, 246, 246), (236, 241, 240), (60, 90, 70), (40, 44, 48)),
    "door": ((142, 96, 60), (202, 192, 176), (120, 80, 50), (232, 232, 226), (92, 92, 98),
             (70, 100, 130)),
    "screen": ((24, 24, 26), (36, 38, 42), (18, 22, 30)),
    "plant": ((60, 120, 50), (40, 96, 40), (90, 140, 60), (70, 110, 70)),
    "pot": ((170, 90, 60), (220, 220, 216), (60, 60, 60), (150, 130, 110)),
    "carton": ((190, 150, 100), (170, 130, 90), (210, 200, 180)),
    "book": (),  # every book its own random colour (see hybrid.data.synthetic.layouts)
    "light": ((250, 250, 246), (246, 244, 226)),
}


def _box(cx: float, cy: float, cz: float, sx: float, sy: float, sz: float,
         color: np.ndarray, yaw: float = 0.0) -> Prim:
    """A box given by its centre and extents (cz is the centre height)."""
    return Prim("box", (cx, cy, cz), (sx, sy, sz), color, yaw)


def _stand(cx: float, cy: float, z0: float, sx: float, sy: float, sz: float,
           color: np.ndarray) -> Prim:
    """A box standing on height ``z0``."""
    return _box(cx, cy, z0 + sz / 2, sx, sy, sz, color)


def _cyl(cx: float, cy: float, z0: float, diameter: float, height: float,
         color: np.ndarray) -> Prim:
    return Prim("cylinder", (cx, cy, z0 + height / 2), (diameter, diameter, height), color)


def _legs(w: float, d: float, height: float, thick: float, inset: float,
          color: np.ndarray) -> list[Prim]:
    xs, ys = w / 2 - inset - thick / 2, d / 2 - inset - thick / 2
    return [_stand(sx * xs, sy * ys, 0.0, thick, thick, height, color)
            for sx in (-1, 1) for sy in (-1, 1)]


# --- furniture ----------------------------------------------------------------------


def bed(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Bed: base, mattress, optional blanket, headboard at the back (-y, against the wall)."""
    w, d, h = size
    mattress = rng.uniform(0.16, 0.26)
    base = h - mattress
    wood, linen = paint("wood"), paint("linen")
    prims = [_stand(0, 0, 0, w, d, base, wood),
             _stand(0, 0.01, base, w - 0.04, d - 0.06, mattress, linen),
             _stand(0, -d / 2 + 0.03, 0, w, 0.06, h + rng.uniform(0.35, 0.7), wood)]
    if rng.random() < 0.75:
        cover = d * rng.uniform(0.5, 0.75)
        prims.append(_stand(0, d / 2 - cover / 2, h, w - 0.02, cover, 0.04, paint("blanket")))
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.08, -d / 2 + 0.55, h))


def hospital_bed(rng: np.random.Generator, size: tuple[float, float, float],
                 paint: Paint) -> Built:
    """Hospital bed: mattress on a frame with legs, head- and footboard, optional rails."""
    w, d, h = size
    mattress = rng.uniform(0.14, 0.2)
    frame_z = h - mattress - 0.08
    metal, white = paint("metal"), paint("white")
    prims = _legs(w, d, frame_z, 0.05, 0.04, metal)
    prims += [_stand(0, 0, frame_z, w, d, 0.08, metal),
              _stand(0, 0, frame_z + 0.08, w - 0.04, d - 0.08, mattress, paint("linen")),
              _stand(0, -d / 2 + 0.025, 0, w, 0.05, h + rng.uniform(0.3, 0.5), white),
              _stand(0, d / 2 - 0.025, 0, w, 0.05, h + rng.uniform(0.1, 0.25), white)]
    if rng.random() < 0.7:
        rail = d * 0.5
        prims += [_stand(sx * (w / 2 + 0.02), -d / 2 + 0.15 + rail / 2, h, 0.03, rail, 0.3, metal)
                  for sx in (-1, 1)]
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.08, -d / 2 + 0.5, h))


def chair(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Chair facing +y: seat, backrest at -y, four legs or a swivel pedestal, maybe arms."""
    w, d, h = size
    seat_h = rng.uniform(0.42, 0.48)
    fabric, frame = paint("fabric"), paint("metal")
    prims = [_stand(0, 0, seat_h - 0.06, w, d, 0.06, fabric),
             _stand(0, -d / 2 + 0.03, seat_h, w * 0.95, 0.05, h - seat_h, fabric)]
    if rng.random() < 0.5:
        prims += _legs(w, d, seat_h - 0.06, 0.035, 0.02, frame)
    else:
        prims += [_cyl(0, 0, 0.06, 0.05, seat_h - 0.12, frame),
                  _cyl(0, 0, 0.0, min(w, d) * 1.1, 0.06, frame)]
    if rng.random() < 0.35:
        prims += [_stand(sx * (w / 2 - 0.02), 0, seat_h + 0.18, 0.04, d * 0.8, 0.04, frame)
                  for sx in (-1, 1)]
    return Built(prims)


def armchair(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Upholstered armchair facing +y (labelled chair)."""
    w, d, h = size
    seat_h, arm = rng.uniform(0.38, 0.45), rng.uniform(0.1, 0.18)
    back = rng.uniform(0.15, 0.22)
    fabric = paint("sofa")
    return Built([_stand(0, back / 2, 0, w - 2 * arm, d - back, seat_h, fabric),
                  _stand(0, -d / 2 + back / 2, 0, w, back, h, fabric),
                  *(_stand(sx * (w / 2 - arm / 2), 0, 0, arm, d, seat_h + 0.2, fabric)
                    for sx in (-1, 1))])


def table(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Table: a top on four legs, or (when about square, sometimes) round on a pedestal."""
    w, d, h = size
    top = rng.uniform(0.025, 0.05)
    surface, frame = paint("laminate"), paint("metal")
    if abs(w - d) < 0.15 * w and rng.random() < 0.4:
        prims = [_cyl(0, 0, h - top, w, top, surface), _cyl(0, 0, 0.02, 0.08, h - top - 0.02, frame),
                 _cyl(0, 0, 0.0, 0.5 * w, 0.02, frame)]
        r = w / (2 * np.sqrt(2))
        return Built(prims, Surface(-r, r, -r, r, h))
    prims = [_stand(0, 0, h - top, w, d, top, surface),
             *_legs(w, d, h - top, rng.uniform(0.04, 0.07), 0.04, frame)]
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def desk(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Desk facing +y: top, side panels or a drawer block, a modesty panel at the back."""
    w, d, h = size
    top = rng.uniform(0.025, 0.04)
    surface = paint("laminate")
    body = paint("laminate") if rng.random() < 0.5 else surface
    leg_h = h - top
    prims = [_stand(0, 0, leg_h, w, d, top, surface),
             _stand(0, -d / 2 + 0.02, 0.3, w - 0.06, 0.02, leg_h - 0.3, body)]
    if rng.random() < 0.5:
        prims.append(_stand(-w / 2 + 0.22, 0, 0, 0.4, d - 0.04, leg_h, body))
        prims.append(_stand(w / 2 - 0.015, 0, 0, 0.03, d, leg_h, body))
    else:
        prims += [_stand(sx * (w / 2 - 0.015), 0, 0, 0.03, d, leg_h, body) for sx in (-1, 1)]
    return Built(prims, Surface(-w / 2 + 0.1, w / 2 - 0.1, -d / 2 + 0.05, -d / 2 + 0.35, h))


def conference_table(rng: np.random.Generator, size: tuple[float, float, float],
                     paint: Paint) -> Built:
    """Long meeting table: a top on two to four box pedestals."""
    w, d, h = size
    top = rng.uniform(0.03, 0.05)
    surface, body = paint("laminate"), paint("metal")
    n = int(np.clip(round(w / 1.6), 2, 4))
    xs = np.linspace(-w / 2 + 0.4, w / 2 - 0.4, n)
    prims = [_stand(0, 0, h - top, w, d, top, surface)]
    prims += [_stand(float(x), 0, 0, 0.25, d * 0.55, h - top, body) for x in xs]
    return Built(prims, Surface(-w / 2 + 0.1, w / 2 - 0.1, -d / 2 + 0.1, d / 2 - 0.1, h))


def nightstand(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Bedside table: a box with a drawer front (labelled table)."""
    w, d, h = size
    wood = paint("wood")
    return Built([_stand(0, 0, 0, w, d, h, wood),
                  _stand(0, d / 2 + 0.005, h * 0.55, w * 0.8, 0.01, h * 0.3, paint("wood"))],
                 Surface(-w / 2 + 0.04, w / 2 - 0.04, -d / 2 + 0.04, d / 2 - 0.04, h))


def sofa(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Sofa facing +y: seat block with seat cushions, backrest at -y, two arms."""
    w, d, h = size
    seat_h, arm = rng.uniform(0.36, 0.44), rng.uniform(0.12, 0.22)
    back = rng.uniform(0.15, 0.25)
    fabric = paint("sofa")
    inner = w - 2 * arm
    prims = [_stand(0, back / 2, 0, inner, d - back, seat_h - 0.1, fabric),
             _stand(0, -d / 2 + back / 2, 0, w, back, h, fabric),
             *(_stand(sx * (w / 2 - arm / 2), 0, 0, arm, d, seat_h + rng.uniform(0.15, 0.25), fabric)
               for sx in (-1, 1))]
    seats = int(np.clip(round(inner / 0.6), 1, 4))
    seat_w = inner / seats
    prims += [_stand(-inner / 2 + (i + 0.5) * seat_w, back / 2, seat_h - 0.1, seat_w - 0.01,
                     d - back - 0.02, 0.1, fabric) for i in range(seats)]
    y0 = -d / 2 + back
    return Built(prims, Surface(-inner / 2, inner / 2, y0, y0 + 0.2, seat_h))


def cushion(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Throw cushion, standing against a backrest."""
    w, d, h = size
    return Built([_stand(0, 0, 0, w, d, h, paint("bright"))])


def pillow(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Bed pillow, lying flat."""
    w, d, h = size
    return Built([_stand(0, 0, 0, w, d, h, paint("linen"))])


def bookshelf(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Open bookshelf facing +y: sides, top, plinth, back, shelves and rows of books."""
    w, d, h = size
    wood, side = paint("wood"), 0.025
    prims = [_stand(sx * (w / 2 - side / 2), 0, 0, side, d, h, wood) for sx in (-1, 1)]
    prims += [_stand(0, 0, h - side, w, d, side, wood), _stand(0, 0, 0, w, d, 0.08, wood),
              _stand(0, -d / 2 + 0.005, 0, w, 0.01, h, wood)]
    n_shelves = max(2, int((h - 0.1) / rng.uniform(0.3, 0.4)))
    levels = np.linspace(0.08, h - side, n_shelves + 1)
    inner = w - 2 * side
    for lo, hi in zip(levels[:-1], levels[1:], strict=True):
        if lo > 0.08:
            prims.append(_stand(0, 0, lo - 0.02, inner, d - 0.02, 0.02, wood))
        widths = rng.uniform(0.04, 0.25, size=12)
        fill = rng.uniform(0.3, 0.95) * inner
        widths = widths[: max(1, int(np.searchsorted(np.cumsum(widths), fill)))]
        xs = -inner / 2 + np.cumsum(widths) - widths / 2
        gap = hi - lo - 0.02
        for x, bw in zip(xs, widths, strict=True):
            bh = min(gap - 0.02, rng.uniform(0.16, 0.3))
            bd = d * rng.uniform(0.6, 0.85)
            prims.append(_stand(float(x), -d / 2 + 0.01 + bd / 2, float(lo), float(bw) - 0.005,
                                bd, bh, paint("book")))
    return Built(prims)


# --- wall elements: local origin on the wall plane, +y into the room ----------------


def door(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Door in an opening of width w and height h: frame, leaf or leaves, handles.

    The opening spans x in [-w/2, w/2], z in [0, h]. Openings wider than
    :data:`DOUBLE_DOOR` get two leaves hinged at both jambs. A closed leaf sits just
    behind the wall plane; an open one swings into the room (at most one leaf width).
    """
    w, _, h = size
    frame, panel, metal = paint("door"), paint("door"), paint("metal")
    prims = [_box(sx * (w / 2 + 0.025), 0, (h + 0.05) / 2, 0.05, 0.14, h + 0.05, frame)
             for sx in (-1, 1)]
    prims.append(_box(0, 0, h + 0.025, w + 0.1, 0.14, 0.05, frame))
    leaves = 2 if w > DOUBLE_DOOR else 1
    leaf = w / leaves
    for side in ((-1, 1) if leaves == 2 else (-1,)):
        angle = 0.0 if rng.random() < 0.6 else rng.uniform(0.3, 1.6)
        # leaf and handle centres relative to the hinge at x = side * w/2, swung by `angle`
        c, s = np.cos(angle), -side * np.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        hinge = np.array([side * w / 2, 0.0])
        (px, py), (hx, hy) = (hinge + rot @ np.array([-side * x, y])
                              for x, y in ((leaf / 2, -0.03), (leaf - 0.1, 0.005)))
        yaw = float(np.arctan2(s, c))
        prims.append(_box(px, py, h / 2, leaf - 0.01, 0.04, h - 0.01, panel, yaw))
        prims.append(_box(hx, hy, 1.0, 0.12, 0.03, 0.03, metal, yaw))
    return Built(prims)


def window(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Window in an opening of width w and height h from the sill: frame, pane, extras.

    The pane is a quad just behind the wall plane; optional mullion, sill board and a pair
    of curtains (curtains are windows in the Matterport3D category map).
    """
    w, _, h = size
    frame = paint("white")
    prims = [_box(sx * (w / 2 + 0.025), 0, h / 2, 0.05, 0.14, h, frame) for sx in (-1, 1)]
    prims += [_box(0, 0, z, w + 0.1, 0.14, 0.05, frame) for z in (-0.025, h + 0.025)]
    prims.append(Prim("quad", (0, -0.04, h / 2), (w, 0.0, h), paint("glass")))
    if rng.random() < 0.5:
        prims.append(_box(0, -0.01, h / 2, 0.04, 0.06, h, frame))
    if rng.random() < 0.5:
        prims.append(_box(0, 0.09, -0.065, w + 0.2, 0.18, 0.03, frame))
    if rng.random() < 0.3:
        cloth, cw = paint("linen"), rng.uniform(0.25, 0.45)
        prims += [_box(sx * (w / 2 + cw / 2 - 0.1), 0.15, h / 2 + 0.1, cw, 0.04, h + 0.5, cloth)
                  for sx in (-1, 1)]
    return Built(prims)


def board(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Wall board (white or chalk board) of width w and height h with a frame and tray."""
    w, _, h = size
    frame = paint("metal")
    prims = [_box(0, 0.012, h / 2, w, 0.02, h, paint("board"))]
    prims += [_box(sx * (w / 2 + 0.01), 0.02, h / 2, 0.02, 0.035, h + 0.04, frame) for sx in (-1, 1)]
    prims += [_box(0, 0.02, z, w, 0.035, 0.02, frame) for z in (-0.01, h + 0.01)]
    if rng.random() < 0.6:
        prims.append(_box(0, 0.05, -0.03, w * 0.6, 0.08, 0.02, frame))
    return Built(prims)


def tv(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Wall-mounted screen (other)."""
    w, _, h = size
    return Built([_box(0, 0.04, h / 2, w, 0.06, h, paint("screen"))])


# --- other (clutter) ----------------------------------------------------------------


def cabinet(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Closed cabinet or wardrobe facing +y, with door lines and handles."""
    w, d, h = size
    body = paint("laminate")
    doors = max(1, int(round(w / 0.5)))
    prims = [_stand(0, 0, 0, w, d, h, body)]
    xs = -w / 2 + (np.arange(doors) + 0.5) * w / doors
    prims += [_stand(float(x) + 0.1 * w / doors, d / 2 + 0.01, h * 0.45, 0.02, 0.02, 0.12,
                     paint("metal")) for x in xs]
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def counter(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Bar counter facing +y with an overhanging top."""
    w, d, h = size
    return Built([_stand(0, -0.05, 0, w, d - 0.1, h - 0.04, paint("wood")),
                  _stand(0, 0, h - 0.04, w + 0.05, d, 0.04, paint("laminate"))],
                 Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def bin_(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    w, _, h = size
    return Built([_cyl(0, 0, 0, w, h, paint("metal"))])


def plant(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Potted plant: a pot and a foliage block."""
    w, _, h = size
    pot = rng.uniform(0.2, 0.35) * h
    return Built([_cyl(0, 0, 0, w * 0.6, pot, paint("pot")),
                  _cyl(0, 0, pot, w, h - pot, paint("plant"))])


def lamp(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Floor lamp: base, pole and shade."""
    w, _, h = size
    metal = paint("metal")
    return Built([_cyl(0, 0, 0, w * 0.7, 0.03, metal), _cyl(0, 0, 0.03, 0.03, h - 0.3, metal),
                  _cyl(0, 0, h - 0.3, w, 0.3, paint("linen"))])


def carton(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """A box or a small stack of boxes."""
    w, d, h = size
    prims = [_stand(0, 0, 0, w, d, h, paint("carton"))]
    if rng.random() < 0.4:
        prims.append(_stand(0, 0, h, w * 0.8, d * 0.8, h * 0.7, paint("carton")))
    return Built(prims)


def cart(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Trolley: two shelves on four posts."""
    w, d, h = size
    metal, white = paint("metal"), paint("white")
    return Built([*_legs(w, d, h, 0.03, 0.0, metal), _stand(0, 0, h - 0.03, w, d, 0.03, white),
                  _stand(0, 0, 0.2, w, d, 0.03, white)])


def iv_stand(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Drip stand: a star base and a pole with a bag."""
    w, _, h = size
    metal = paint("metal")
    return Built([_cyl(0, 0, 0, w, 0.05, metal), _cyl(0, 0, 0.05, 0.025, h - 0.05, metal),
                  _stand(0.06, 0, h - 0.35, 0.1, 0.04, 0.2, paint("glass"))])


def monitor(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Desk monitor facing +y (stands on a desk)."""
    w, d, h = size
    dark = paint("screen")
    return Built([_stand(0, 0, 0, 0.22, 0.16, 0.02, dark), _stand(0, -0.02, 0.02, 0.05, 0.03, 0.1, dark),
                  _stand(0, 0, 0.1, w, d, h, dark)])


def item(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Small thing on a table: a box (laptop, tray, papers) or a cylinder (cup, vase)."""
    w, d, h = size
    if rng.random() < 0.5:
        return Built([_cyl(0, 0, 0, min(w, d), h, paint("bright"))])
    return Built([_stand(0, 0, 0, w, d, h * 0.3, paint("carton"))])


def beam(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Ceiling beam: a box hanging down h from the ceiling (origin at the ceiling)."""
    w, d, h = size
    return Built([_box(0, 0, -h / 2, w, d, h, paint("ceiling"))])


def light(rng: np.random.Generator, size: tuple[float, float, float], paint: Paint) -> Built:
    """Ceiling light panel (other), origin at the ceiling."""
    w, d, h = size
    return Built([_box(0, 0, -h / 2 - 0.01, w, d, h, paint("light"))])


#: Builder of each element kind named in :data:`hybrid.data.synthetic.layouts.SCENES`.
BUILDERS: dict[str, Builder] = {
    "bed": bed, "hospital_bed": hospital_bed, "chair": chair, "armchair": armchair,
    "table": table, "desk": desk, "conference_table": conference_table,
    "nightstand": nightstand, "sofa": sofa, "cushion": cushion, "pillow": pillow,
    "bookshelf": bookshelf, "door": door, "window": window, "board": board, "tv": tv,
    "cabinet": cabinet, "counter": counter, "bin": bin_, "plant": plant, "lamp": lamp,
    "carton": carton, "cart": cart, "iv_stand": iv_stand, "monitor": monitor, "item": item,
    "beam": beam, "light": light,
}

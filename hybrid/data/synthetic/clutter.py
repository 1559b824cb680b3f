"""Clutter of the synthetic rooms (class ``other``): cabinets, counters, bins, plants,
lamps, boxes, trolleys, screens and the small things on tables and shelves, as
primitives (frame and signature of :mod:`hybrid.data.synthetic.shapes`).
"""

from __future__ import annotations

import numpy as np

from hybrid.data.synthetic.shapes import (
    SHINE,
    Builder,
    Built,
    Paint,
    Surface,
    box,
    cyl,
    legs,
    stand,
    star_base,
)

Size = tuple[float, float, float]


def cabinet(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Closed cabinet, wardrobe or chest of drawers facing +y, with door lines and handles."""
    w, d, h = size
    body = paint("laminate") if rng.random() < 0.5 else paint("wood")
    prims = [stand(0, 0, 0, w, d, h, body)]
    metal = paint("metal")
    if rng.random() < 0.35 and h < 1.4:  # drawers
        n = max(2, int(h / 0.25))
        prims += [stand(0, d / 2 + 0.005, h * (i + 0.1) / n, w * 0.9, 0.01, h * 0.8 / n, body)
                  for i in range(n)]
        prims += [stand(0, d / 2 + 0.015, h * (i + 0.45) / n, 0.12, 0.02, 0.02, metal)
                  for i in range(n)]
    else:
        doors = max(1, int(round(w / 0.5)))
        xs = -w / 2 + (np.arange(doors) + 0.5) * w / doors
        prims += [stand(float(x) + 0.1 * w / doors, d / 2 + 0.01, h * 0.45, 0.02, 0.02, 0.12,
                        metal) for x in xs]
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def wall_cabinet(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Cupboard hung on a wall: a :func:`cabinet` with its back at y = 0 (the wall) and
    its bottom at the origin, as the wall-mounted fixtures are built."""
    built = cabinet(rng, size, paint)
    return Built([p._replace(center=(p.center[0], p.center[1] + size[1] / 2, p.center[2]))
                  for p in built.prims])


def counter(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Bar or service counter facing +y with an overhanging top."""
    w, d, h = size
    return Built([stand(0, -0.05, 0, w, d - 0.1, h - 0.04, paint("wood")),
                  stand(0, 0, h - 0.04, w + 0.05, d, 0.04, paint("laminate"))],
                 Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def bin_(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Waste bin: a round or square can."""
    w, d, h = size
    if rng.random() < 0.5:
        return Built([cyl(0, 0, 0, w, h, paint("metal"))])
    return Built([stand(0, 0, 0, w, d, h, paint("bright"))])


def plant(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Potted plant: a pot and one or two foliage blocks."""
    w, _, h = size
    pot = rng.uniform(0.2, 0.35) * h
    leaves = paint("plant")
    prims = [cyl(0, 0, 0, w * 0.6, pot, paint("pot")), cyl(0, 0, pot, w, (h - pot) * 0.7, leaves)]
    prims.append(cyl(0, 0, pot + (h - pot) * 0.7, w * 0.6, (h - pot) * 0.3, leaves))
    return Built(prims)


def lamp(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Floor or table lamp (by height): base, pole and shade."""
    w, _, h = size
    metal = paint("metal")
    shade = min(0.3, h * 0.35)
    return Built([cyl(0, 0, 0, w * 0.7, 0.03, metal), cyl(0, 0, 0.03, 0.03, h - shade, metal),
                  cyl(0, 0, h - shade, w, shade, paint("linen"))])


def carton(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """A box, a small stack of boxes, or a bag."""
    w, d, h = size
    if rng.random() < 0.25:  # a bag or backpack: a soft block with a flap
        colour = paint("fabric")
        return Built([stand(0, 0, 0, w * 0.8, d * 0.5, h, colour),
                      stand(0, d * 0.3, h * 0.3, w * 0.6, d * 0.15, h * 0.5, colour)])
    prims = [stand(0, 0, 0, w, d, h, paint("carton"))]
    if rng.random() < 0.4:
        prims.append(stand(0, 0, h, w * 0.8, d * 0.8, h * 0.7, paint("carton")))
    return Built(prims)


def cart(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Trolley: two shelves on four posts."""
    w, d, h = size
    metal, white = paint("metal"), paint("white")
    return Built([*legs(w, d, h, 0.03, 0.0, metal), stand(0, 0, h - 0.03, w, d, 0.03, white),
                  stand(0, 0, 0.2, w, d, 0.03, white)],
                 Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03, h))


def iv_stand(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Drip stand: a star base and a pole with a bag."""
    w, _, h = size
    metal = paint("metal")
    return Built([*star_base(w, metal), cyl(0, 0, 0.05, 0.025, h - 0.05, metal),
                  box(0.06, 0, h - 0.25, 0.1, 0.04, 0.2, paint("glass"), 0.0, SHINE["glass"])])


def monitor(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Desk monitor or laptop facing +y (stands on a desk)."""
    w, d, h = size
    dark = paint("screen")
    if rng.random() < 0.3:  # laptop: a base and an open lid
        return Built([stand(0, 0.1, 0, w * 0.6, 0.22, 0.02, dark),
                      stand(0, -0.01, 0.02, w * 0.6, 0.01, 0.2, dark)])
    return Built([stand(0, 0, 0, 0.22, 0.16, 0.02, dark), stand(0, -0.02, 0.02, 0.05, 0.03, 0.1, dark),
                  box(0, 0, 0.1 + h / 2, w, d, h, dark, 0.0, SHINE["screen"])])


def item(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Small thing on a table or shelf: a cup, bottle or vase (cylinder), a stack of
    papers or books, a tray, a keyboard, a desk lamp."""
    w, d, h = size
    kind = rng.random()
    if kind < 0.3:
        return Built([cyl(0, 0, 0, min(w, d) * 0.6, h, paint("bright"))])
    if kind < 0.55:
        return Built([stand(0, 0, 0, w, d, max(0.02, h * 0.25), paint("paper"))])
    if kind < 0.75:
        n = int(rng.integers(1, 4))
        return Built([stand(0, 0, 0.04 * i, w * 0.9, d * 0.9, 0.04, paint("book")) for i in range(n)])
    if kind < 0.9:
        return Built([stand(0, 0, 0, max(w, 0.4), 0.15, 0.03, paint("screen"))])
    return lamp(rng, (0.15, 0.15, max(0.3, h * 1.8)), paint)


def printer(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Printer, copier or appliance standing on the floor or a cabinet."""
    w, d, h = size
    body = paint("white") if rng.random() < 0.6 else paint("metal")
    return Built([stand(0, 0, 0, w, d, h, body), stand(0, d * 0.1, h, w * 0.8, d * 0.6, 0.02, body)],
                 Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def coat_rack(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Coat stand: a base, a pole and a coat or two on it."""
    w, _, h = size
    wood = paint("wood")
    prims = [cyl(0, 0, 0, w * 0.8, 0.03, wood), cyl(0, 0, 0.03, 0.04, h - 0.03, wood)]
    if rng.random() < 0.7:
        prims.append(stand(0, 0.05, h - 1.0, w * 0.9, 0.15, 0.9, paint("fabric")))
    return Built(prims)


def stool(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Footstool or pouf (other)."""
    w, d, h = size
    if rng.random() < 0.5:
        return Built([cyl(0, 0, 0, w, h, paint("sofa"))])
    return Built([stand(0, 0, 0, w, d, h, paint("sofa"))])


def monitor_stand(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Patient monitor on a wheeled pole (hospital clutter)."""
    w, _, h = size
    metal = paint("metal")
    return Built([*star_base(w, metal), cyl(0, 0, 0.05, 0.04, h - 0.35, metal),
                  box(0, 0, h - 0.17, 0.35, 0.12, 0.28, paint("screen"), 0.0, SHINE["screen"])])


def privacy_screen(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Ward screen along y: a fabric panel on a frame with two feet."""
    w, d, h = size
    metal = paint("metal")
    return Built([box(0, 0, 0.2 + (h - 0.2) / 2, 0.02, d, h - 0.2, paint("linen")),
                  *(stand(0, sy * (d / 2 - 0.02), 0, 0.03, 0.03, h, metal) for sy in (-1, 1)),
                  *(stand(0, sy * (d / 2 - 0.02), 0, max(w, 0.3), 0.04, 0.03, metal)
                    for sy in (-1, 1))])


BUILDERS: dict[str, Builder] = {
    "cabinet": cabinet, "wall_cabinet": wall_cabinet, "counter": counter, "bin": bin_, "plant": plant, "lamp": lamp,
    "carton": carton, "cart": cart, "iv_stand": iv_stand, "monitor": monitor, "item": item,
    "printer": printer, "coat_rack": coat_rack, "stool": stool, "monitor_stand": monitor_stand,
    "privacy_screen": privacy_screen,
}

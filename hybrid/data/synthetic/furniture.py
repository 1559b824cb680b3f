"""Furniture of the synthetic rooms (beds, chairs, tables, sofas, shelves) as primitives.

Builders share the local frame and signature of :mod:`hybrid.data.synthetic.shapes`.
Each draws its variant from the generator (four-leg, sled or swivel chair with or
without arms; rectangular, round or pedestal table; 1-4-seat or corner sofa; open or
half-closed bookshelf...), and every builder reads the generator in the same order for
the same size, so one generator seed gives one furniture model (all chairs of a
conference room are alike). :data:`BUILDERS` maps every element kind of
:data:`hybrid.data.synthetic.scenes.SCENES` to its builder.
"""

from __future__ import annotations

import numpy as np

from hybrid.data.synthetic import clutter, fixtures
from hybrid.data.synthetic.shapes import (
    SHINE,
    Builder,
    Built,
    Paint,
    Prim,
    Size,
    Surface,
    cyl,
    legs,
    row_fill,
    stand,
    star_base,
)


def bed(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Bed against the wall at -y: a box base or a frame on legs, mattress, optional
    blanket, a tall, low or padded headboard and sometimes a footboard."""
    w, d, h = size
    mattress = rng.uniform(0.16, 0.26)
    base = h - mattress
    wood, linen = paint("wood"), paint("linen")
    if rng.random() < 0.5:
        prims = [stand(0, 0, 0, w, d, base, wood)]
    else:  # frame on legs: the floor shows under it
        prims = [*legs(w, d, base - 0.06, 0.06, 0.02, wood), stand(0, 0, base - 0.06, w, d, 0.06, wood)]
    prims.append(stand(0, 0.01, base, w - 0.04, d - 0.06, mattress, linen))
    head = rng.choice([0.3, 0.55, 0.9]) + rng.uniform(-0.05, 0.1)
    head_paint = paint("wood") if rng.random() < 0.6 else paint("sofa")
    prims.append(stand(0, -d / 2 + 0.04, 0, w + 0.04, 0.08, h + head, head_paint))
    if rng.random() < 0.35:
        prims.append(stand(0, d / 2 - 0.025, 0, w, 0.05, h + rng.uniform(-0.1, 0.15), wood))
    if rng.random() < 0.75:
        cover = d * rng.uniform(0.5, 0.8)
        prims.append(stand(0, d / 2 - cover / 2, h, w + 0.02, cover, 0.04, paint("blanket")))
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.1, -d / 2 + 0.55, h))


def hospital_bed(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Hospital bed: mattress on a frame with legs, head- and footboard, optional rails."""
    w, d, h = size
    mattress = rng.uniform(0.14, 0.2)
    frame_z = h - mattress - 0.08
    metal, white = paint("metal"), paint("white")
    prims = legs(w, d, frame_z, 0.05, 0.04, metal)
    prims += [stand(0, 0, frame_z, w, d, 0.08, metal),
              stand(0, 0, frame_z + 0.08, w - 0.04, d - 0.08, mattress, paint("linen")),
              stand(0, -d / 2 + 0.025, 0, w, 0.05, h + rng.uniform(0.3, 0.5), white),
              stand(0, d / 2 - 0.025, 0, w, 0.05, h + rng.uniform(0.1, 0.25), white)]
    if rng.random() < 0.7:
        rail = d * 0.5
        prims += [stand(sx * (w / 2 - 0.015), -d / 2 + 0.15 + rail / 2, h, 0.03, rail, 0.3, metal)
                  for sx in (-1, 1)]
    if rng.random() < 0.6:
        prims.append(stand(0, d / 2 - d * 0.3, h, w - 0.02, d * 0.55, 0.04, paint("blanket")))
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.08, -d / 2 + 0.5, h))


def chair(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Chair facing +y: seat and backrest on four legs, a sled frame or a swivel
    column with a five-spoke foot; arms on some; backrest low, high or slatted."""
    w, d, h = size
    seat_h = rng.uniform(0.42, 0.48)
    fabric = paint("fabric") if rng.random() < 0.7 else paint("wood")
    frame = paint("metal")
    base = rng.choice(["legs", "sled", "swivel"], p=[0.45, 0.2, 0.35])
    back_lo = seat_h + (0.08 if rng.random() < 0.4 else 0.0)
    prims = [stand(0, 0.02, seat_h - 0.06, w, d - 0.04, 0.06, fabric),
             stand(0, -d / 2 + 0.03, back_lo, w * rng.uniform(0.85, 1.0), 0.05, h - back_lo,
                   fabric)]
    if back_lo > seat_h:  # a gap between seat and backrest, bridged by two posts
        prims += [stand(sx * w * 0.35, -d / 2 + 0.03, seat_h, 0.03, 0.03, back_lo - seat_h, frame)
                  for sx in (-1, 1)]
    if base == "legs":
        prims += legs(w, d, seat_h - 0.06, 0.035, 0.02, frame)
    elif base == "sled":  # two floor runners and the uprights they bend into
        prims += [stand(sx * (w / 2 - 0.03), 0, 0, 0.025, d - 0.04, 0.025, frame) for sx in (-1, 1)]
        prims += [stand(sx * (w / 2 - 0.03), sy * (d / 2 - 0.05), 0.025, 0.025, 0.025,
                        seat_h - 0.085, frame) for sx in (-1, 1) for sy in (-1, 1)]
    else:
        prims += [cyl(0, 0, 0.05, 0.05, seat_h - 0.11, frame), *star_base(min(w, d) * 1.25, frame)]
    if rng.random() < 0.35:
        prims += [stand(sx * (w / 2 - 0.02), 0, seat_h + 0.18, 0.04, d * 0.8, 0.04, frame)
                  for sx in (-1, 1)]
        prims += [stand(sx * (w / 2 - 0.02), 0.1, seat_h, 0.03, 0.03, 0.18, frame) for sx in (-1, 1)]
    return Built(prims)


def armchair(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Upholstered armchair facing +y (labelled chair), maybe on short legs."""
    w, d, h = size
    seat_h, arm = rng.uniform(0.38, 0.45), rng.uniform(0.1, 0.18)
    back, lift = rng.uniform(0.15, 0.22), (0.1 if rng.random() < 0.4 else 0.0)
    fabric = paint("sofa")
    prims = [stand(0, back / 2, lift, w - 2 * arm, d - back, seat_h - lift, fabric),
             stand(0, -d / 2 + back / 2, lift, w, back, h - lift, fabric),
             *(stand(sx * (w / 2 - arm / 2), 0, lift, arm, d, seat_h + 0.2 - lift, fabric)
               for sx in (-1, 1))]
    if lift:
        prims += legs(w, d, lift, 0.04, 0.03, paint("wood"))
    return Built(prims)


def table(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Table: a rectangular top on four legs or a trestle frame, or (when about square,
    sometimes) a round top on a pedestal."""
    w, d, h = size
    top = rng.uniform(0.025, 0.05)
    surface, frame = paint("laminate") if rng.random() < 0.6 else paint("wood"), paint("metal")
    if abs(w - d) < 0.15 * w and rng.random() < 0.45:
        prims = [cyl(0, 0, h - top, w, top, surface), cyl(0, 0, 0.02, 0.08, h - top - 0.02, frame)]
        prims += ([cyl(0, 0, 0.0, 0.5 * w, 0.02, frame)] if rng.random() < 0.5
                  else star_base(0.6 * w, frame, spokes=4))
        r = w / (2 * np.sqrt(2))
        return Built(prims, Surface(-r, r, -r, r, h), "round")
    prims = [stand(0, 0, h - top, w, d, top, surface)]
    if w > 1.3 and rng.random() < 0.4:  # trestle: two end frames and a stretcher
        prims += [stand(sx * (w / 2 - 0.15), 0, 0, 0.06, d * 0.8, h - top, frame) for sx in (-1, 1)]
        prims.append(stand(0, 0, 0.25, w - 0.3, 0.04, 0.06, frame))
    else:
        prims += legs(w, d, h - top, rng.uniform(0.04, 0.07), 0.04, frame)
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


def desk(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Desk facing +y: top, side panels, a drawer block or a metal frame, modesty panel."""
    w, d, h = size
    top = rng.uniform(0.025, 0.04)
    surface = paint("laminate")
    body = paint("laminate") if rng.random() < 0.5 else surface
    leg_h = h - top
    prims = [stand(0, 0, leg_h, w, d, top, surface)]
    style = rng.random()
    if style < 0.35:
        prims += [stand(-w / 2 + 0.22, 0, 0, 0.4, d - 0.04, leg_h, body),
                  stand(w / 2 - 0.015, 0, 0, 0.03, d, leg_h, body)]
    elif style < 0.7:
        prims += [stand(sx * (w / 2 - 0.015), 0, 0, 0.03, d, leg_h, body) for sx in (-1, 1)]
    else:
        prims += legs(w, d, leg_h, 0.05, 0.03, paint("metal"))
    if style < 0.7 or rng.random() < 0.5:
        prims.append(stand(0, -d / 2 + 0.03, 0.3, w - 0.08, 0.02, leg_h - 0.3, body))
    return Built(prims, Surface(-w / 2 + 0.08, w / 2 - 0.08, -d / 2 + 0.05, d / 2 - 0.15, h))


def conference_table(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Long meeting table: a top on two to four box pedestals or on legs."""
    w, d, h = size
    top = rng.uniform(0.03, 0.05)
    surface, body = paint("laminate") if rng.random() < 0.6 else paint("wood"), paint("metal")
    prims = [stand(0, 0, h - top, w, d, top, surface)]
    if rng.random() < 0.6:
        n = int(np.clip(round(w / 1.6), 2, 4))
        xs = np.linspace(-w / 2 + 0.4, w / 2 - 0.4, n)
        prims += [stand(float(x), 0, 0, 0.25, d * 0.55, h - top, body) for x in xs]
    else:
        prims += legs(w, d, h - top, 0.08, 0.1, body)
    return Built(prims, Surface(-w / 2 + 0.1, w / 2 - 0.1, -d / 2 + 0.1, d / 2 - 0.1, h))


def nightstand(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Bedside table: a box with one or two drawer fronts, or an open frame (table)."""
    w, d, h = size
    wood = paint("wood")
    if rng.random() < 0.25:
        prims = [*legs(w, d, h - 0.03, 0.03, 0.0, wood), stand(0, 0, h - 0.03, w, d, 0.03, wood),
                 stand(0, 0, 0.15, w, d, 0.02, wood)]
    else:
        front = paint("wood")
        drawers = 1 + int(rng.random() < 0.5)
        prims = [stand(0, 0, 0, w, d, h, wood)]
        prims += [stand(0, d / 2 + 0.005, h * (0.15 + 0.45 * i), w * 0.85, 0.01, h * 0.35, front)
                  for i in range(drawers)]
    return Built(prims, Surface(-w / 2 + 0.04, w / 2 - 0.04, -d / 2 + 0.04, d / 2 - 0.04, h))


def sofa(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Sofa facing +y: seat block with 1-4 seat cushions (by width), backrest at -y,
    two arms; deeper than 1.4 m it is a corner sofa with a chaise at one end."""
    w, d, h = size
    seat_h, arm = rng.uniform(0.36, 0.44), rng.uniform(0.12, 0.22)
    back = rng.uniform(0.15, 0.25)
    fabric = paint("sofa")
    body_d = min(d, rng.uniform(0.85, 1.0))
    y_body = -d / 2 + body_d / 2  # the straight part sits against the back
    inner = w - 2 * arm
    prims = [stand(0, y_body + back / 2, 0, inner, body_d - back, seat_h - 0.1, fabric),
             stand(0, -d / 2 + back / 2, 0, w, back, h, fabric)]
    arm_h = seat_h + rng.uniform(0.15, 0.25)
    if d > 1.4:  # corner sofa: the chaise runs forward along one end, its arm on the outside
        side = 1 if rng.random() < 0.5 else -1
        chaise = min(0.9, inner / 2)
        cx = side * (w / 2 - arm - chaise / 2)
        prims.append(stand(cx, d / 2 - (d - body_d) / 2, 0, chaise, d - body_d, seat_h, fabric))
        prims.append(stand(side * (w / 2 - arm / 2), 0, 0, arm, d, arm_h, fabric))
        prims.append(stand(-side * (w / 2 - arm / 2), y_body, 0, arm, body_d, arm_h, fabric))
    else:
        prims += [stand(sx * (w / 2 - arm / 2), 0, 0, arm, d, arm_h, fabric) for sx in (-1, 1)]
    seats = int(np.clip(round(inner / 0.6), 1, 4))
    seat_w = inner / seats
    prims += [stand(-inner / 2 + (i + 0.5) * seat_w, y_body + back / 2, seat_h - 0.1,
                    seat_w - 0.01, body_d - back - 0.02, 0.1, fabric) for i in range(seats)]
    y0 = -d / 2 + back
    return Built(prims, Surface(-inner / 2, inner / 2, y0, y0 + 0.2, seat_h))


def cushion(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Throw cushion, standing against a backrest."""
    w, d, h = size
    return Built([stand(0, 0, 0, w, d, h, paint("bright") if rng.random() < 0.7 else paint("sofa"))])


def pillow(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Bed pillow, lying flat."""
    w, d, h = size
    return Built([stand(0, 0, 0, w, d, h, paint("linen"))])


def bookshelf(rng: np.random.Generator, size: Size, paint: Paint) -> Built:
    """Bookshelf facing +y: sides, top, plinth, back and 2-7 shelves holding rows of
    books and boxes; some have closed doors on the lower part or glass doors."""
    w, d, h = size
    wood, side = paint("wood"), 0.025
    prims = [stand(sx * (w / 2 - side / 2), 0, 0, side, d, h, wood) for sx in (-1, 1)]
    prims += [stand(0, 0, h - side, w, d, side, wood), stand(0, 0, 0, w, d, 0.08, wood),
              stand(0, -d / 2 + 0.005, 0, w, 0.01, h, wood)]
    n_shelves = max(2, int((h - 0.1) / rng.uniform(0.3, 0.4)))
    levels = np.linspace(0.08, h - side, n_shelves + 1)
    inner = w - 2 * side
    closed = int(rng.random() < 0.3) * max(1, n_shelves // 3)  # levels behind doors
    glass = rng.random() < 0.15
    fill = rng.uniform(0.5, 0.98)
    for i, (lo, hi) in enumerate(zip(levels[:-1], levels[1:], strict=True)):
        if lo > 0.08:
            prims.append(stand(0, 0, lo - 0.02, inner, d - 0.02, 0.02, wood))
        if i < closed:
            continue
        gap = hi - lo - 0.02
        xs, widths = row_fill(rng, inner, (0.03, 0.2), fill * rng.uniform(0.8, 1.0))
        for x, bw in zip(xs, widths, strict=True):
            boxed = rng.random() < 0.12  # a file box or carton among the books
            bh = min(gap - 0.02, rng.uniform(0.18, 0.3) if boxed else rng.uniform(0.16, 0.3))
            bd = d * rng.uniform(0.6, 0.9)
            prims.append(stand(float(x), -d / 2 + 0.01 + bd / 2, float(lo), float(bw) - 0.005,
                               bd, bh, paint("carton") if boxed else paint("book")))
    if closed:
        top = levels[closed] - 0.02
        door_paint = paint("wood")
        prims += [stand(sx * inner / 4, d / 2 + 0.01, 0.08, inner / 2 - 0.01, 0.02, top - 0.08,
                        door_paint) for sx in (-1, 1)]
    if glass:
        lo = levels[closed] if closed else 0.08
        prims.append(Prim("quad", (0, d / 2 + 0.012, (lo + h - side) / 2),
                          (inner, 0.0, h - side - lo), paint("glass"), 0.0, SHINE["glass"]))
    return Built(prims, Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h))


#: Builder of each element kind named in :data:`hybrid.data.synthetic.scenes.SCENES`.
BUILDERS: dict[str, Builder] = {
    "bed": bed, "hospital_bed": hospital_bed, "chair": chair, "armchair": armchair,
    "table": table, "desk": desk, "conference_table": conference_table,
    "nightstand": nightstand, "sofa": sofa, "cushion": cushion, "pillow": pillow,
    "bookshelf": bookshelf, **fixtures.BUILDERS, **clutter.BUILDERS,
}

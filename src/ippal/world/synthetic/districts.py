"""District painters: each fills a local canvas with one kind of urban or rural terrain.

A painter receives a :class:`~ippal.world.synthetic.canvas.Canvas` covering the district's bounding
box and a boolean mask of the district inside it; objects whose anchor lies outside the mask are
skipped (the compositing step clips the rest). Geometry is in metres, so layouts do not depend on the
ground sample distance.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ippal.world.synthetic.canvas import Canvas, rect_corners
from ippal.world.synthetic.materials import Material as M
from ippal.world.synthetic.noise import uniform_noise_field

CAR_LENGTH, CAR_WIDTH, CAR_HEIGHT = 4.4, 1.8, 1.5


@dataclass
class Frame:
    """A rotated street frame centred in the canvas: (u, v) -> (x, y) metres."""

    cx: float
    cy: float
    angle: float

    def xy(self, u: float, v: float) -> tuple[float, float]:
        ca, sa = math.cos(self.angle), math.sin(self.angle)
        return self.cx + u * ca - v * sa, self.cy + u * sa + v * ca


class District:
    """A canvas, its district mask and a random generator, with shared drawing helpers."""

    def __init__(self, canvas: Canvas, mask: np.ndarray, rng: np.random.Generator) -> None:
        self.c = canvas
        self.mask = mask
        self.rng = rng
        w, h = canvas.size_m
        self.frame = Frame(w / 2, h / 2, float(rng.uniform(0, math.pi)))
        self.extent = 0.5 * math.hypot(w, h) + 20.0

    def inside(self, x: float, y: float) -> bool:
        col, row = int(x / self.c.gsd), int(y / self.c.gsd)
        return 0 <= row < self.mask.shape[0] and 0 <= col < self.mask.shape[1] and bool(self.mask[row, col])

    def inside_uv(self, u: float, v: float) -> bool:
        return self.inside(*self.frame.xy(u, v))

    def grid(self, spacing: float, jitter: float) -> np.ndarray:
        """Street positions along one frame axis covering the canvas, spacing +- jitter."""
        n = int(2 * self.extent / spacing) + 2
        base = (np.arange(n) - n / 2) * spacing + self.rng.uniform(0, spacing)
        return np.sort(base + self.rng.uniform(-jitter, jitter, n))

    def rect_uv(
        self,
        u: float,
        v: float,
        len_u: float,
        len_v: float,
        material: M,
        colour: np.ndarray | None = None,
        height: float | None = None,
    ) -> None:
        x, y = self.frame.xy(u, v)
        self.c.rect(x, y, len_u, len_v, self.frame.angle, material, colour, height)

    def streets(self, us: np.ndarray, vs: np.ndarray, width: float, material: M) -> None:
        colour = self.c.colour(material, jitter=False)
        for u in us:
            self.rect_uv(float(u), 0.0, width, 2 * self.extent, material, colour, 0.0)
        for v in vs:
            self.rect_uv(0.0, float(v), 2 * self.extent, width, material, colour, 0.0)

    def blocks(self, us: np.ndarray, vs: np.ndarray, street: float):
        """Yield (u_centre, v_centre, len_u, len_v) of the blocks between streets inside the district."""
        for u0, u1 in itertools.pairwise(us):
            for v0, v1 in itertools.pairwise(vs):
                lu, lv = (u1 - u0) - street, (v1 - v0) - street
                uc, vc = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
                if lu > 6 and lv > 6 and self._block_touches(uc, vc, lu, lv):
                    yield float(uc), float(vc), float(lu), float(lv)

    def _block_touches(self, uc: float, vc: float, lu: float, lv: float) -> bool:
        """Whether the centre or one of the quarter points of a block lies inside the district."""
        return any(
            self.inside_uv(uc + a * lu, vc + b * lv)
            for a, b in ((0, 0), (-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25))
        )

    # ---------------------------------------------------------------- objects
    def car(self, x: float, y: float, angle: float) -> None:
        colour = self.c.colour(M.CAR)
        self.c.rect(x, y, CAR_LENGTH, CAR_WIDTH, angle, M.CAR, colour, CAR_HEIGHT)
        glass = colour * 0.35 + 15
        fx, fy = x + 0.55 * math.cos(angle), y + 0.55 * math.sin(angle)
        self.c.rect(fx, fy, 1.1, CAR_WIDTH * 0.8, angle, M.CAR, glass, CAR_HEIGHT)

    def tree(
        self, x: float, y: float, radius: float | None = None, height: float | None = None, conifer_share: float = 0.2
    ) -> None:
        radius = radius if radius is not None else float(self.rng.uniform(2.2, 4.8))
        height = height if height is not None else float(self.rng.uniform(6.0, 14.0))
        material = M.TREE_CONIFER if self.rng.random() < conifer_share else M.TREE_BROADLEAF
        if material == M.TREE_CONIFER:
            radius *= 0.75
        self.c.tree(x, y, radius, height, material)

    def building(self, u: float, v: float, len_u: float, len_v: float, kind: str, eave: float) -> None:
        """A building in frame coordinates; ``kind`` is 'gable', 'flat', 'metal' or 'green'."""
        x, y = self.frame.xy(u, v)
        angle = self.frame.angle
        if kind == "gable":
            if len_v > len_u:  # the ridge runs along the long side
                angle, len_u, len_v = angle + math.pi / 2, len_v, len_u
            ridge = eave + float(self.rng.uniform(0.25, 0.45)) * len_v
            self.c.gable_roof(x, y, len_u, len_v, angle, eave, ridge, M.ROOF_TILE)
            return
        material = {"flat": M.ROOF_FLAT, "metal": M.ROOF_METAL, "green": M.ROOF_GREEN}[kind]
        colour = self.c.colour(material)
        self.c.rect(x, y, len_u, len_v, angle, material, colour, eave)
        if kind == "flat" and min(len_u, len_v) > 8:
            # Parapet: a slightly darker rim, and a few roof installations.
            self.c.rect(x, y, len_u - 1.2, len_v - 1.2, angle, material, colour * 1.04, eave)
            for _ in range(int(self.rng.poisson(min(len_u, len_v) / 8))):
                du = float(self.rng.uniform(-0.35, 0.35)) * len_u
                dv = float(self.rng.uniform(-0.35, 0.35)) * len_v
                size = float(self.rng.uniform(1.5, 3.5))
                ix, iy = self.frame.xy(u + du, v + dv)
                tone = float(self.rng.choice([0.8, 1.18]))
                self.c.rect(
                    ix,
                    iy,
                    size,
                    size * float(self.rng.uniform(0.6, 1.4)),
                    angle,
                    material,
                    np.clip(colour * tone, 0, 255),
                    eave + 1.2,
                )

    def parking(self, u: float, v: float, len_u: float, len_v: float, occupancy: float) -> None:
        """An asphalt parking lot with marked stalls in rows along u."""
        self.rect_uv(u, v, len_u, len_v, M.ASPHALT, height=0.0)
        marking = self.c.colour(M.MARKING, jitter=False)
        row_depth, aisle, stall = 5.0, 6.5, 2.6
        v_pos = v - len_v / 2 + 1.0
        facing = 1
        while v_pos + row_depth <= v + len_v / 2 - 0.5:
            vc = v_pos + row_depth / 2
            n = int((len_u - 2) / stall)
            for k in range(n):
                uc = u - len_u / 2 + 1 + (k + 0.5) * stall
                x0, y0 = self.frame.xy(uc - stall / 2, vc)
                self.c.rect(x0, y0, 0.2, row_depth, self.frame.angle, M.MARKING, marking, 0.0)
                if self.rng.random() < occupancy:
                    x, y = self.frame.xy(uc, vc)
                    self.car(x, y, self.frame.angle + facing * math.pi / 2)
            v_pos += row_depth + (aisle if facing == 1 else 0.4)
            facing = -facing

    def curvy_path(self, width: float, material: M, length: float | None = None) -> None:
        w, h = self.c.size_m
        x, y = float(self.rng.uniform(0, w)), float(self.rng.uniform(0, h))
        heading = float(self.rng.uniform(0, 2 * math.pi))
        pts = [(x, y)]
        length = length or float(self.rng.uniform(0.6, 1.2)) * max(w, h)
        for _ in range(int(length / 5)):
            heading += float(self.rng.normal(0, 0.22))
            x, y = x + 5 * math.cos(heading), y + 5 * math.sin(heading)
            pts.append((x, y))
        self.c.line(np.array(pts), width, material, height=0.0)

    def blob(self, x: float, y: float, radius: float, material: M, height: float | None = None) -> None:
        """An irregular round polygon (lakes, ponds, heaps)."""
        k = 28
        theta = np.linspace(0, 2 * math.pi, k, endpoint=False)
        harmonics = self.rng.normal(0, 0.12, (3, 2))
        r = radius * (1 + sum(a * np.sin((i + 2) * theta + b * 3) for i, (a, b) in enumerate(harmonics)))
        pts = np.stack([x + r * np.cos(theta), y + r * np.sin(theta)], axis=1)
        self.c.polygon(pts, material, height=height)


# ------------------------------------------------------------------------------------ painters
def paint_suburb(d: District) -> None:
    rng = d.rng
    street = float(rng.uniform(7, 9))
    us, vs = d.grid(float(rng.uniform(75, 100)), 5.0), d.grid(float(rng.uniform(40, 50)), 2.0)
    d.streets(us, vs, street, M.ASPHALT)
    conifers = float(rng.uniform(0.05, 0.4))
    roof_mix = rng.dirichlet([6, 0.5, 0.3, 0.2])
    for uc, vc, lu, lv in d.blocks(us, vs, street):
        for side in (-1, 1):
            depth = lv / 2
            front_v = vc + side * (lv / 2)  # street edge of this row
            n = max(1, int(lu / float(rng.uniform(16, 24))))
            frontage = lu / n
            for k in range(n):
                pu = uc - lu / 2 + (k + 0.5) * frontage
                pv = front_v - side * depth / 2
                garden = M.GRASS if rng.random() < 0.85 else M.MEADOW
                d.rect_uv(pu, pv, frontage - 0.3, depth - 0.3, garden, height=0.0)
                hu = float(rng.uniform(8, min(13, frontage - 4)))
                hv = float(rng.uniform(8, min(11, depth - 6))) if depth > 14 else depth * 0.5
                setback = float(rng.uniform(3.5, 6.0))
                hcv = front_v - side * (setback + hv / 2)
                hcu = pu + float(rng.uniform(-1.5, 1.5)) - 1.2
                kind = ("gable", "flat", "metal", "green")[int(rng.choice(4, p=roof_mix))]
                # Driveway (and a car on it) beside the house.
                du = hcu + hu / 2 + 1.8
                if du + 1.5 < pu + frontage / 2:
                    dv = front_v - side * (setback + 1.5) / 2
                    d.rect_uv(du, dv, 3.0, setback + 1.5, M.CONCRETE, height=0.0)
                    if rng.random() < 0.55:
                        x, y = d.frame.xy(du, front_v - side * 2.6)
                        d.car(x, y, d.frame.angle + math.pi / 2)
                if rng.random() < 0.12:
                    d.rect_uv(
                        pu - frontage / 4,
                        front_v - side * (depth - 3.5),
                        float(rng.uniform(3, 6)),
                        2.5,
                        M.WATER,
                        height=0.0,
                    )
                d.building(hcu, hcv, hu, hv, kind, float(rng.uniform(5, 7.5)))
                if rng.random() < 0.2:
                    d.building(pu + frontage / 3, front_v - side * (depth - 2.5), 3.0, 2.5, "flat", 2.4)
                rear_lo, rear_hi = setback + hv + 1, depth - 1
                for _ in range(int(rng.poisson(1.4)) if rear_hi > rear_lo else 0):
                    tu = pu + float(rng.uniform(-0.45, 0.45)) * frontage
                    tv = front_v - side * float(rng.uniform(rear_lo, rear_hi))
                    x, y = d.frame.xy(tu, tv)
                    d.tree(x, y, conifer_share=conifers)
    _street_parking(d, us, vs, street, 0.12)


def paint_old_town(d: District) -> None:
    rng = d.rng
    street = float(rng.uniform(5.5, 8))
    us, vs = d.grid(float(rng.uniform(48, 70)), 9.0), d.grid(float(rng.uniform(42, 62)), 9.0)
    d.streets(us, vs, street, M.PAVING if rng.random() < 0.4 else M.ASPHALT)
    roof_mix = rng.dirichlet([6, 1.6, 0.4])
    for uc, vc, lu, lv in d.blocks(us, vs, street):
        depth = float(rng.uniform(9, 13))
        court_u, court_v = lu - 2 * depth, lv - 2 * depth
        if court_u > 3 and court_v > 3:
            court = (M.GRASS, M.PAVING, M.SOIL, M.CONCRETE)[int(rng.choice(4, p=[0.4, 0.3, 0.15, 0.15]))]
            d.rect_uv(uc, vc, court_u, court_v, court, height=0.0)
            for _ in range(int(rng.poisson(1.0))):
                x, y = d.frame.xy(
                    uc + float(rng.uniform(-0.3, 0.3)) * court_u, vc + float(rng.uniform(-0.3, 0.3)) * court_v
                )
                d.tree(x, y, radius=float(rng.uniform(2.5, 4.5)))
            for _ in range(int(rng.poisson(1.2))):
                x, y = d.frame.xy(
                    uc + float(rng.uniform(-0.4, 0.4)) * court_u, vc + float(rng.uniform(-0.4, 0.4)) * court_v
                )
                c = d.c.colour(M.CLUTTER_OBJECT)
                d.c.rect(
                    x,
                    y,
                    float(rng.uniform(1.5, 4)),
                    float(rng.uniform(1.5, 3)),
                    d.frame.angle,
                    M.CLUTTER_OBJECT,
                    c,
                    1.5,
                )
        sides = [
            (uc, vc - lv / 2 + depth / 2, lu, True),
            (uc, vc + lv / 2 - depth / 2, lu, True),
            (uc - lu / 2 + depth / 2, vc, lv, False),
            (uc + lu / 2 - depth / 2, vc, lv, False),
        ]
        for su, sv, length, along_u in sides:
            pos = -length / 2
            while pos < length / 2 - 3:
                f = min(float(rng.uniform(7, 15)), length / 2 - pos)
                centre = pos + f / 2
                kind = ("gable", "flat", "green")[int(rng.choice(3, p=roof_mix))]
                eave = float(rng.uniform(9, 15))
                if along_u:
                    d.building(su + centre, sv, f + 0.4, depth, kind, eave)
                else:
                    d.building(su, sv + centre, depth, f + 0.4, kind, eave)
                pos += f
    _street_parking(d, us, vs, street, 0.3)


def paint_industrial(d: District) -> None:
    rng = d.rng
    street = float(rng.uniform(10, 14))
    us, vs = d.grid(float(rng.uniform(115, 170)), 10.0), d.grid(float(rng.uniform(95, 140)), 10.0)
    d.streets(us, vs, street, M.ASPHALT)
    for uc, vc, lu, lv in d.blocks(us, vs, street):
        margin = 3.0 if rng.random() < 0.5 else 0.0
        if margin:
            d.rect_uv(uc, vc, lu, lv, M.GRASS, height=0.0)
        inner_u, inner_v = lu - 2 * margin, lv - 2 * margin
        n_lots = int(rng.integers(1, 4))
        lot_u = inner_u / n_lots
        for k in range(n_lots):
            cu = uc - inner_u / 2 + (k + 0.5) * lot_u
            use = rng.choice(["hall", "parking", "yard"], p=[0.6, 0.2, 0.2])
            if use == "parking":
                d.parking(cu, vc, lot_u - 1, inner_v, float(rng.uniform(0.3, 0.9)))
                continue
            if use == "yard":
                _yard(d, cu, vc, lot_u - 1, inner_v)
                continue
            ground = M.ASPHALT if rng.random() < 0.6 else M.CONCRETE
            d.rect_uv(cu, vc, lot_u - 1, inner_v, ground, height=0.0)
            hu, hv = lot_u * float(rng.uniform(0.5, 0.8)), inner_v * float(rng.uniform(0.45, 0.75))
            offset_v = float(rng.uniform(-0.5, 0.5)) * (inner_v - hv)
            free_v = inner_v - hv
            if free_v > 14 and ground == M.ASPHALT:
                side = -1 if offset_v > 0 else 1
                pv = vc + side * (inner_v / 2 - (free_v / 2 - abs(offset_v)) / 2 - 0.5)
                d.parking(cu, pv, hu, max(6.0, free_v / 2 - abs(offset_v) - 1), float(rng.uniform(0.2, 0.8)))
            d.building(cu, vc + offset_v, hu, hv, "flat" if rng.random() < 0.65 else "metal", float(rng.uniform(7, 14)))
    _street_parking(d, us, vs, street, 0.08)


def _yard(d: District, u: float, v: float, len_u: float, len_v: float) -> None:
    """A storage yard: concrete with rows of containers and heaps of material."""
    rng = d.rng
    d.rect_uv(u, v, len_u, len_v, M.CONCRETE, height=0.0)
    rows = int(len_v / 9)
    for r in range(rows):
        rv = v - len_v / 2 + 4.5 + r * 9
        pos = u - len_u / 2 + 2
        while pos < u + len_u / 2 - 13:
            length = 12.0 if rng.random() < 0.5 else 6.0
            if rng.random() < 0.75:
                height = 2.6 if rng.random() < 0.7 else 5.2
                d.rect_uv(pos + length / 2, rv, length, 2.4, M.CLUTTER_OBJECT, d.c.colour(M.CLUTTER_OBJECT), height)
            pos += length + float(rng.uniform(0.3, 3))
    for _ in range(int(rng.poisson(1.5))):
        x, y = d.frame.xy(u + float(rng.uniform(-0.4, 0.4)) * len_u, v + float(rng.uniform(-0.4, 0.4)) * len_v)
        d.c.tree(x, y, float(rng.uniform(3, 6)), float(rng.uniform(1.5, 3.5)), M.SOIL)


def paint_park(d: District) -> None:
    rng, c = d.rng, d.c
    w, h = c.size_m
    ground = M.GRASS if rng.random() < 0.6 else M.MEADOW
    c.material[:] = int(ground)
    c.albedo[:] = c.colour(ground, jitter=False)
    for _ in range(int(rng.integers(2, 5))):
        d.curvy_path(float(rng.uniform(2.5, 3.5)), M.PAVING if rng.random() < 0.5 else M.TRACK)
    if rng.random() < 0.75:
        for _ in range(40):
            x, y = float(rng.uniform(0.2, 0.8)) * w, float(rng.uniform(0.2, 0.8)) * h
            if d.inside(x, y):
                radius = float(rng.uniform(15, 40))
                d.blob(x, y, radius + 2.0, M.SOIL, 0.0)
                d.blob(x, y, radius, M.WATER, 0.0)
                break
    clusters = uniform_noise_field(rng, c.material.shape, 28.0 / c.gsd)
    spacing = 4.5
    conifers = float(rng.uniform(0.0, 0.35))
    for y in np.arange(spacing / 2, h, spacing):
        for x in np.arange(spacing / 2, w, spacing):
            jx, jy = x + float(rng.uniform(-1.5, 1.5)), y + float(rng.uniform(-1.5, 1.5))
            row, col = min(int(jy / c.gsd), c.material.shape[0] - 1), min(int(jx / c.gsd), c.material.shape[1] - 1)
            if row < 0 or col < 0 or not d.mask[row, col] or c.material[row, col] == M.WATER:
                continue
            if clusters[row, col] > 0.68 or rng.random() < 0.012:
                d.tree(jx, jy, conifer_share=conifers)
    if rng.random() < 0.4:
        for _ in range(10):
            x, y = float(rng.uniform(0, w)), float(rng.uniform(0, h))
            if d.inside(x, y):
                d.building(*_to_uv(d, x, y), float(rng.uniform(5, 9)), float(rng.uniform(4, 7)), "flat", 3.5)
                break


def paint_fields(d: District) -> None:
    rng, c = d.rng, d.c
    us, vs = d.grid(float(rng.uniform(80, 150)), 20.0), d.grid(float(rng.uniform(60, 110)), 15.0)
    for uc, vc, lu, lv in d.blocks(us, vs, 0.0):
        use = rng.choice(["crop", "meadow", "soil", "greenhouse"], p=[0.55, 0.2, 0.2, 0.05])
        corners = rect_corners(*d.frame.xy(uc, vc), lu, lv, d.frame.angle)
        stripe_angle = d.frame.angle + (math.pi / 2 if rng.random() < 0.5 else 0.0)
        if use == "crop":
            c.polygon(corners, M.CROP, height=0.0)
            c.stripes(corners, stripe_angle, float(rng.uniform(1.5, 3.0)), 0.12)
        elif use == "meadow":
            c.polygon(corners, M.MEADOW, height=0.0)
        elif use == "soil":
            c.polygon(corners, M.SOIL, height=0.0)
            c.stripes(corners, stripe_angle, float(rng.uniform(1.0, 2.0)), 0.1)
        else:
            c.polygon(corners, M.MEADOW, height=0.0)
            d.building(uc, vc, lu * 0.6, lv * 0.5, "flat", 4.0)
    for u in us:
        _field_border(d, u, True)
    for v in vs:
        _field_border(d, v, False)
    if rng.random() < 0.7:
        for _ in range(30):
            uc, vc = float(rng.uniform(-0.5, 0.5)) * d.extent, float(rng.uniform(-0.5, 0.5)) * d.extent
            if d.inside_uv(uc, vc):
                _farmstead(d, uc, vc)
                break


def _field_border(d: District, pos: float, along_v: bool) -> None:
    rng = d.rng
    roll = rng.random()
    if roll < 0.45:
        if along_v:
            d.rect_uv(pos, 0, 4.0, 2 * d.extent, M.TRACK, height=0.0)
        else:
            d.rect_uv(0, pos, 2 * d.extent, 4.0, M.TRACK, height=0.0)
    elif roll < 0.7:
        t = -d.extent
        while t < d.extent:
            u, v = (pos + 2.5, t) if along_v else (t, pos + 2.5)
            if d.inside_uv(u, v) and rng.random() < 0.85:
                x, y = d.frame.xy(u, v)
                d.tree(x, y, radius=float(rng.uniform(1.8, 3.2)), height=float(rng.uniform(4, 9)))
            t += float(rng.uniform(3.0, 4.5))


def _farmstead(d: District, u: float, v: float) -> None:
    rng = d.rng
    d.rect_uv(u, v, 45, 35, M.CONCRETE, height=0.0)
    for du, dv in ((-12, -9), (10, -8), (-10, 9)):
        if rng.random() < 0.85:
            kind = "gable" if rng.random() < 0.6 else "metal"
            d.building(
                u + du, v + dv, float(rng.uniform(12, 20)), float(rng.uniform(8, 12)), kind, float(rng.uniform(4, 7))
            )
    for _ in range(int(rng.integers(1, 4))):
        x, y = d.frame.xy(u + float(rng.uniform(-15, 15)), v + float(rng.uniform(8, 15)))
        d.car(x, y, d.frame.angle)
    x, y = d.frame.xy(u + 14, v + 10)
    d.c.tree(x, y, 4.0, 3.0, M.SOIL)


def paint_forest(d: District) -> None:
    rng, c = d.rng, d.c
    w, h = c.size_m
    c.material[:] = int(M.MEADOW)
    c.albedo[:] = c.colour(M.MEADOW, jitter=False)
    clearings = uniform_noise_field(rng, c.material.shape, 35.0 / c.gsd)
    d.curvy_path(3.5, M.TRACK)
    conifers = float(rng.uniform(0.2, 0.9))
    spacing = 4.2
    for y in np.arange(spacing / 2, h, spacing):
        for x in np.arange(spacing / 2, w, spacing):
            jx, jy = x + float(rng.uniform(-1.2, 1.2)), y + float(rng.uniform(-1.2, 1.2))
            row, col = min(int(jy / c.gsd), c.material.shape[0] - 1), min(int(jx / c.gsd), c.material.shape[1] - 1)
            if row < 0 or col < 0 or not d.mask[row, col] or c.material[row, col] == M.TRACK:
                continue
            if clearings[row, col] > 0.24:
                d.tree(
                    jx,
                    jy,
                    radius=float(rng.uniform(2.6, 4.6)),
                    height=float(rng.uniform(10, 22)),
                    conifer_share=conifers,
                )


def paint_construction(d: District) -> None:
    rng, c = d.rng, d.c
    w, h = c.size_m
    c.material[:] = int(M.SOIL)
    c.albedo[:] = c.colour(M.SOIL, jitter=False)
    for _ in range(int(rng.integers(1, 3))):
        d.curvy_path(5.0, M.TRACK, length=max(w, h))
    placed = 0
    for _ in range(60):
        if placed >= 4:
            break
        x, y = float(rng.uniform(0.1, 0.9)) * w, float(rng.uniform(0.1, 0.9)) * h
        if not d.inside(x, y):
            continue
        placed += 1
        u, v = _to_uv(d, x, y)
        lu, lv = float(rng.uniform(15, 35)), float(rng.uniform(12, 25))
        d.rect_uv(u, v, lu, lv, M.CONCRETE, height=0.0)
        if rng.random() < 0.6:
            d.building(
                u,
                v,
                lu * float(rng.uniform(0.4, 0.9)),
                lv * float(rng.uniform(0.4, 0.9)),
                "flat",
                float(rng.uniform(3, 9)),
            )
    for _ in range(int(rng.integers(4, 12))):
        x, y = float(rng.uniform(0, w)), float(rng.uniform(0, h))
        if not d.inside(x, y):
            continue
        roll = rng.random()
        if roll < 0.4:
            d.c.tree(x, y, float(rng.uniform(2.5, 6)), float(rng.uniform(1.5, 4)), M.SOIL)
        elif roll < 0.7:
            d.c.rect(x, y, 6.0, 2.4, d.frame.angle, M.CLUTTER_OBJECT, d.c.colour(M.CLUTTER_OBJECT), 2.6)
        elif roll < 0.85:
            d.c.rect(
                x,
                y,
                6.0,
                2.8,
                float(rng.uniform(0, math.pi)),
                M.CLUTTER_OBJECT,
                np.array([200, 170, 40], np.float32),
                3.0,
            )
        else:
            d.car(x, y, float(rng.uniform(0, math.pi)))


def _to_uv(d: District, x: float, y: float) -> tuple[float, float]:
    dx, dy = x - d.frame.cx, y - d.frame.cy
    ca, sa = math.cos(d.frame.angle), math.sin(d.frame.angle)
    return dx * ca + dy * sa, -dx * sa + dy * ca


def _street_parking(d: District, us: np.ndarray, vs: np.ndarray, street: float, probability: float) -> None:
    """Cars parked along both kerbs of every street, each slot taken with ``probability``."""
    rng = d.rng
    offset = street / 2 - 1.3
    for axis_positions, along_v in ((us, True), (vs, False)):
        for pos in axis_positions:
            t = -d.extent
            while t < d.extent:
                for side in (-1, 1):
                    u, v = (pos + side * offset, t) if along_v else (t, pos + side * offset)
                    if rng.random() < probability and d.inside_uv(u, v):
                        x, y = d.frame.xy(u, v)
                        d.car(x, y, d.frame.angle + (math.pi / 2 if along_v else 0.0))
                t += 6.0


PAINTERS: dict[str, Callable[[District], None]] = {
    "old_town": paint_old_town,
    "suburb": paint_suburb,
    "industrial": paint_industrial,
    "park": paint_park,
    "fields": paint_fields,
    "forest": paint_forest,
    "construction": paint_construction,
}

GROUND: dict[str, M] = {
    "old_town": M.PAVING,
    "suburb": M.GRASS,
    "industrial": M.CONCRETE,
    "park": M.GRASS,
    "fields": M.MEADOW,
    "forest": M.MEADOW,
    "construction": M.SOIL,
}

"""District layout: a warped power diagram of district seeds, and arterial roads along its borders."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ippal.world.synthetic.noise import value_noise
from ippal.world.synthetic.styles import Style

DISTRICT_TYPES = ("old_town", "suburb", "industrial", "park", "fields", "forest", "construction")
"""All district types the generator knows, in the order of their ids in the regions map."""

TRACK_DISTRICTS = frozenset({"fields", "forest"})
"""District types bordered by narrow unpaved tracks rather than asphalt roads."""


@dataclass
class Layout:
    """``instance`` (H, W) int32 district instance per pixel; ``types[i]`` is instance i's type."""

    instance: np.ndarray
    types: list[str]

    def type_map(self) -> np.ndarray:
        """(H, W) uint8 district type id (index into :data:`DISTRICT_TYPES`)."""
        ids = np.array([DISTRICT_TYPES.index(t) for t in self.types], np.uint8)
        return ids[self.instance]


def partition(
    shape_px: tuple[int, int], gsd_m: float, style: Style, rng: np.random.Generator, max_attempts: int = 20
) -> Layout:
    """Split a world of ``shape_px = (H, W)`` into districts of the style's types.

    District counts follow the style's area shares; every type with a positive share appears at least
    once (so rare districts exist in every world, small ones included).
    """
    h, w = shape_px
    area = h * w * gsd_m**2
    base = style.district_size_m**2
    kinds = [k for k, mix in style.districts.items() if mix.share > 0]
    unknown = [k for k in kinds if k not in DISTRICT_TYPES]
    if unknown:
        raise ValueError(f"style '{style.name}' uses unknown district types {unknown}")
    counts = {k: max(1, round(style.districts[k].share * area / (base * style.districts[k].size ** 2))) for k in kinds}
    for _ in range(max_attempts):
        layout = _attempt(h, w, gsd_m, style, counts, rng)
        present = {
            t
            for t, a in zip(
                layout.types, np.bincount(layout.instance.ravel(), minlength=len(layout.types)), strict=True
            )
            if a > 0
        }
        if present >= set(kinds):
            return layout
    raise ValueError(
        f"could not place all district types of style '{style.name}' in a {w}x{h} px world; make the world larger"
    )


def _attempt(h: int, w: int, gsd: float, style: Style, counts: dict[str, int], rng: np.random.Generator) -> Layout:
    types = [k for k, n in counts.items() for _ in range(n)]
    rng.shuffle(types)
    width_m, height_m = w * gsd, h * gsd
    seeds = _spread_points(len(types), width_m, height_m, rng)
    radius = 0.5 * style.district_size_m
    weights = np.array([(style.districts[t].size * radius) ** 2 for t in types])
    cell = 4.0  # metres per cell of the coarse assignment grid
    gh, gw = max(2, math.ceil(height_m / cell)), max(2, math.ceil(width_m / cell))
    warp = 0.18 * style.district_size_m
    wx = value_noise(rng, (gh, gw), 0.6 * style.district_size_m / cell, octaves=2) * warp
    wy = value_noise(rng, (gh, gw), 0.6 * style.district_size_m / cell, octaves=2) * warp
    ys, xs = np.mgrid[0:gh, 0:gw].astype(np.float32)
    px = (xs + 0.5) * cell + wx
    py = (ys + 0.5) * cell + wy
    best = np.full((gh, gw), np.inf, np.float32)
    coarse = np.zeros((gh, gw), np.int32)
    for i, (sx, sy) in enumerate(seeds):
        d = (px - sx) ** 2 + (py - sy) ** 2 - weights[i]
        better = d < best
        best[better] = d[better]
        coarse[better] = i
    instance = cv2.resize(coarse.astype(np.float32), (w, h), interpolation=cv2.INTER_NEAREST).astype(np.int32)
    return Layout(instance, types)


def _spread_points(n: int, width: float, height: float, rng: np.random.Generator, candidates: int = 16) -> np.ndarray:
    """Mitchell's best-candidate sampling: ``n`` points spread evenly over the rectangle."""
    points = np.zeros((n, 2))
    for i in range(n):
        cand = rng.uniform((0, 0), (width, height), size=(candidates, 2))
        if i == 0:
            points[0] = cand[0]
            continue
        d = np.min(np.linalg.norm(cand[:, None, :] - points[None, :i, :], axis=2), axis=1)
        points[i] = cand[int(np.argmax(d))]
    return points


def road_band(layout: Layout, gsd_m: float, style: Style) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arterial roads along district borders.

    Returns:
        road: (H, W) bool, pixels of the road band.
        track: (H, W) bool, the part of ``road`` that is an unpaved track (fields, forests).
        centre: (H, W) bool, the border line itself (for lane markings).
    """
    inst = layout.instance
    border = np.zeros(inst.shape, bool)
    border[:, 1:] |= inst[:, 1:] != inst[:, :-1]
    border[1:, :] |= inst[1:, :] != inst[:-1, :]
    dist_px = cv2.distanceTransform((~border).astype(np.uint8), cv2.DIST_L2, 5)
    is_track_type = np.array([t in TRACK_DISTRICTS for t in layout.types])
    half_width_m = np.where(is_track_type, 2.0, 0.5 * style.arterial_width_m)[inst]
    road = dist_px * gsd_m <= half_width_m
    track = road & is_track_type[inst]
    return road, track, border

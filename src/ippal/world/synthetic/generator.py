"""Generate a synthetic world: layout, districts, roads, rendering, labels."""

from __future__ import annotations

import numpy as np

from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from ippal.world.synthetic.canvas import Canvas
from ippal.world.synthetic.districts import GROUND, PAINTERS, District
from ippal.world.synthetic.layout import DISTRICT_TYPES, partition, road_band
from ippal.world.synthetic.materials import Material, class_lut
from ippal.world.synthetic.render import render
from ippal.world.synthetic.styles import STYLES, Style
from ippal.world.world import World

SYNTHETIC_CLASSES = ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)


def generate_world(
    style: str | Style, size_px: tuple[int, int], gsd_m: float, seed: int, name: str = "synthetic"
) -> World:
    """Generate a Potsdam-like world.

    Args:
        style: a style name from :data:`~ippal.world.synthetic.styles.STYLES` or a :class:`Style`.
        size_px: (width, height) in pixels.
        gsd_m: ground sample distance in metres per pixel.
        seed: fixes every random choice; the same arguments give byte-identical arrays.
        name: stored in the world's metadata.

    Returns:
        A :class:`World` whose ``regions`` map holds the district type of every pixel.
    """
    if isinstance(style, str):
        if style not in STYLES:
            raise ValueError(f"unknown synthetic style '{style}', expected one of {sorted(STYLES)}")
        style = STYLES[style]
    width, height = int(size_px[0]), int(size_px[1])
    root = np.random.default_rng([int(seed), 0])
    layout = partition((height, width), gsd_m, style, root)

    material = np.full((height, width), int(Material.GRASS), np.uint8)
    albedo = np.zeros((height, width, 3), np.float32)
    surface = np.zeros((height, width), np.float32)
    objects = np.bincount(layout.instance.ravel(), minlength=len(layout.types))
    for index, kind in enumerate(layout.types):
        if objects[index] == 0:
            continue
        rows = np.flatnonzero(np.any(layout.instance == index, axis=1))
        cols = np.flatnonzero(np.any(layout.instance == index, axis=0))
        y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        mask = layout.instance[y0:y1, x0:x1] == index
        rng = np.random.default_rng([int(seed), 1, index])
        canvas = Canvas(y1 - y0, x1 - x0, gsd_m, style, rng, GROUND[kind])
        # A per-district brightness and a smaller hue shift: the same material looks different
        # from one district to the next.
        canvas.tone = (1.0 + rng.normal(0.0, 0.35 * style.district_tone, 3)).astype(np.float32)
        canvas.tone *= float(1.0 + rng.normal(0.0, style.district_tone))
        canvas.dryness = float(rng.uniform(*style.vegetation_dryness))
        canvas.district = kind
        canvas.albedo[:] = canvas.colour(GROUND[kind], jitter=False)
        PAINTERS[kind](District(canvas, mask, rng))
        material[y0:y1, x0:x1][mask] = canvas.material[mask]
        albedo[y0:y1, x0:x1][mask] = canvas.albedo[mask]
        surface[y0:y1, x0:x1][mask] = canvas.height[mask]

    road, track, centre = road_band(layout, gsd_m, style)
    road_rng = np.random.default_rng([int(seed), 2])
    paint = Canvas(1, 1, gsd_m, style, road_rng)
    paved = road & ~track
    material[paved] = int(Material.ASPHALT)
    albedo[paved] = paint.colour(Material.ASPHALT, jitter=False)
    material[track] = int(Material.TRACK)
    albedo[track] = paint.colour(Material.TRACK, jitter=False)
    ys, xs = np.nonzero(centre & paved)
    dashed = ((xs + ys) // 6) % 2 == 0
    material[ys[dashed], xs[dashed]] = int(Material.MARKING)
    albedo[ys[dashed], xs[dashed]] = paint.colour(Material.MARKING, jitter=False)
    surface[road] = 0.0

    image = render(material, albedo, surface, gsd_m, style, np.random.default_rng([int(seed), 3]))
    labels = class_lut()[material]
    regions = layout.type_map()
    meta = {
        "generator": "ippal.world.synthetic",
        "style": style.name,
        "seed": int(seed),
        "districts": _district_summary(layout.types, objects),
    }
    return World(image, labels, float(gsd_m), SYNTHETIC_CLASSES, name, regions, DISTRICT_TYPES, meta)


def _district_summary(types: list[str], pixels: np.ndarray) -> dict[str, dict[str, int]]:
    summary: dict[str, dict[str, int]] = {}
    for kind, count in zip(types, pixels, strict=True):
        entry = summary.setdefault(kind, {"instances": 0, "pixels": 0})
        entry["instances"] += int(count > 0)
        entry["pixels"] += int(count)
    return summary

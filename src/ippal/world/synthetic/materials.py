"""Surface materials: each has one semantic class and a texture; styles give their colours."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

# Class indices of the Potsdam-like class set (see ippal.world.classes.POTSDAM_CLASSES).
IMPERVIOUS, BUILDING, LOW_VEGETATION, TREE, CAR, CLUTTER = range(6)


class Material(IntEnum):
    ASPHALT = 0
    CONCRETE = 1
    PAVING = 2
    TRACK = 3
    MARKING = 4
    ROOF_TILE = 5
    ROOF_FLAT = 6
    ROOF_METAL = 7
    ROOF_GREEN = 8
    GRASS = 9
    MEADOW = 10
    CROP = 11
    TREE_BROADLEAF = 12
    TREE_CONIFER = 13
    CAR = 14
    WATER = 15
    SOIL = 16
    CLUTTER_OBJECT = 17


MATERIAL_CLASS = {
    Material.ASPHALT: IMPERVIOUS,
    Material.CONCRETE: IMPERVIOUS,
    Material.PAVING: IMPERVIOUS,
    Material.TRACK: IMPERVIOUS,
    Material.MARKING: IMPERVIOUS,
    Material.ROOF_TILE: BUILDING,
    Material.ROOF_FLAT: BUILDING,
    Material.ROOF_METAL: BUILDING,
    Material.ROOF_GREEN: BUILDING,
    Material.GRASS: LOW_VEGETATION,
    Material.MEADOW: LOW_VEGETATION,
    Material.CROP: LOW_VEGETATION,
    Material.TREE_BROADLEAF: TREE,
    Material.TREE_CONIFER: TREE,
    Material.CAR: CAR,
    Material.WATER: CLUTTER,
    Material.SOIL: CLUTTER,
    Material.CLUTTER_OBJECT: CLUTTER,
}

# Texture of each material: (relative amplitude, grain) with grain 0 = fine (~1.5 px),
# 1 = medium (~4 px), 2 = coarse (~12 px).
MATERIAL_TEXTURE = {
    Material.ASPHALT: (0.05, 0),
    Material.CONCRETE: (0.05, 1),
    Material.PAVING: (0.08, 0),
    Material.TRACK: (0.08, 1),
    Material.MARKING: (0.03, 0),
    Material.ROOF_TILE: (0.07, 0),
    Material.ROOF_FLAT: (0.04, 1),
    Material.ROOF_METAL: (0.03, 0),
    Material.ROOF_GREEN: (0.10, 1),
    Material.GRASS: (0.08, 1),
    Material.MEADOW: (0.10, 2),
    Material.CROP: (0.06, 1),
    Material.TREE_BROADLEAF: (0.16, 1),
    Material.TREE_CONIFER: (0.18, 0),
    Material.CAR: (0.02, 0),
    Material.WATER: (0.03, 2),
    Material.SOIL: (0.10, 1),
    Material.CLUTTER_OBJECT: (0.08, 0),
}

NUM_MATERIALS = len(Material)


def class_lut() -> np.ndarray:
    """Lookup table material id -> class index, ``(NUM_MATERIALS,)`` uint8."""
    lut = np.zeros(NUM_MATERIALS, np.uint8)
    for material, cls in MATERIAL_CLASS.items():
        lut[int(material)] = cls
    return lut


def texture_luts() -> tuple[np.ndarray, np.ndarray]:
    """Lookup tables material id -> texture amplitude (float32) and grain (uint8)."""
    amp = np.zeros(NUM_MATERIALS, np.float32)
    grain = np.zeros(NUM_MATERIALS, np.uint8)
    for material, (a, g) in MATERIAL_TEXTURE.items():
        amp[int(material)] = a
        grain[int(material)] = g
    return amp, grain

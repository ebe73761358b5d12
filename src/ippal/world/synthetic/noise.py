"""Smooth random fields (value noise), the raw material of textures, boundaries and lighting."""

from __future__ import annotations

import math

import cv2
import numpy as np


def value_noise(
    rng: np.random.Generator, shape: tuple[int, int], cell_px: float, octaves: int = 1, persistence: float = 0.5
) -> np.ndarray:
    """Fractal value noise of approximately zero mean and unit standard deviation.

    Args:
        rng: random generator (consumed deterministically).
        shape: (height, width) of the output.
        cell_px: feature size of the first octave in pixels (each octave halves it).
        octaves: number of octaves summed.
        persistence: amplitude factor between octaves.

    Returns:
        ``(H, W)`` float32.
    """
    h, w = shape
    out = np.zeros((h, w), np.float32)
    amplitude, total = 1.0, 0.0
    cell = float(cell_px)
    for _ in range(octaves):
        cell = max(cell, 1.0)
        gh, gw = math.ceil(h / cell) + 3, math.ceil(w / cell) + 3
        grid = rng.standard_normal((gh, gw)).astype(np.float32)
        up_w, up_h = round(gw * cell), round(gh * cell)
        up = cv2.resize(grid, (up_w, up_h), interpolation=cv2.INTER_CUBIC)
        oy = int(rng.integers(0, max(1, up_h - h)))
        ox = int(rng.integers(0, max(1, up_w - w)))
        out += amplitude * up[oy : oy + h, ox : ox + w]
        total += amplitude**2
        amplitude *= persistence
        cell /= 2.0
    out /= math.sqrt(total)
    # Cubic interpolation of unit-variance grid values has a smaller variance; renormalise.
    std = float(out.std())
    if std > 1e-6:
        out /= std
    return out


def uniform_noise_field(
    rng: np.random.Generator, shape: tuple[int, int], cell_px: float, octaves: int = 1
) -> np.ndarray:
    """Value noise squashed to (0, 1) with a roughly uniform distribution (for thresholding)."""
    field = value_noise(rng, shape, cell_px, octaves)
    return (0.5 * (1.0 + np.tanh(field * 0.9))).astype(np.float32)

"""Resampling of images and label maps.

Images are resampled with area interpolation when shrinking (anti-aliased) and bilinear when growing.
Labels are only ever resampled nearest-neighbour, so every output value is a value of the input: no
blended, non-existent class ids appear at class borders (a bug of the upstream research code).
"""

from __future__ import annotations

import cv2
import numpy as np


def resize_image(image: np.ndarray, size_wh: tuple[int, int]) -> np.ndarray:
    """Resize an ``(H, W[, C])`` image to ``size_wh = (width, height)``; dtype is preserved."""
    w, h = int(size_wh[0]), int(size_wh[1])
    if w <= 0 or h <= 0:
        raise ValueError(f"target size must be positive, got {size_wh}")
    if image.shape[1] == w and image.shape[0] == h:
        return image.copy()
    shrinking = w < image.shape[1] or h < image.shape[0]
    interp = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return cv2.resize(image, (w, h), interpolation=interp)


def resize_labels(labels: np.ndarray, size_wh: tuple[int, int]) -> np.ndarray:
    """Resize an ``(H, W)`` uint8 label map nearest-neighbour to ``(width, height)``."""
    w, h = int(size_wh[0]), int(size_wh[1])
    if labels.ndim != 2:
        raise ValueError(f"labels must be 2-D, got shape {labels.shape}")
    if w <= 0 or h <= 0:
        raise ValueError(f"target size must be positive, got {size_wh}")
    if labels.shape == (h, w):
        return labels.copy()
    # Pixel-centre aligned nearest sampling, done by index arithmetic: exact and dtype-agnostic.
    rows = np.minimum(((np.arange(h) + 0.5) * labels.shape[0] / h).astype(np.int64), labels.shape[0] - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * labels.shape[1] / w).astype(np.int64), labels.shape[1] - 1)
    return labels[rows[:, None], cols[None, :]]


def scale_world_arrays(
    image: np.ndarray,
    labels: np.ndarray,
    factor: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Scale an image and its labels by ``factor`` (< 1 shrinks) with the interpolations above."""
    h, w = labels.shape
    size = (max(1, round(w * factor)), max(1, round(h * factor)))
    return resize_image(image, size), resize_labels(labels, size)

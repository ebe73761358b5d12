"""Reading raster files (PNG, JPEG, TIFF/GeoTIFF) and stitching grids of parts, with clear errors."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from ippal.core.errors import DataError

RASTER_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


def read_raster(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a raster unchanged: ``(H, W)`` or ``(H, W, C)``, channels in RGB(A) order.

    GeoTIFFs are read as plain TIFF rasters: the geo-referencing tags are not used, the ground sample
    distance comes from the dataset config.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(path, "file not found")
    if path.suffix.lower() not in RASTER_SUFFIXES:
        raise DataError(path, f"unsupported raster format '{path.suffix}', expected one of {RASTER_SUFFIXES}")
    data = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if data is None:
        raise DataError(path, "unreadable raster (corrupt file or unsupported encoding)")
    if data.ndim == 3:
        if data.shape[2] == 3:
            data = data[:, :, ::-1]
        elif data.shape[2] == 4:
            data = data[:, :, [2, 1, 0, 3]]
    return np.ascontiguousarray(data)


def read_rgb(
    path: str | os.PathLike[str], value_range: Sequence[float] | None = None, bands: Sequence[int] | None = None
) -> np.ndarray:
    """Read an RGB image as ``(H, W, 3)`` uint8.

    Args:
        path: PNG, JPEG or (Geo)TIFF file.
        value_range: ``[low, high]`` raw values mapped to 0..255, required for non-8-bit rasters.
        bands: which three channels to use (0-based, file order after RGB conversion); default the first 3.
    """
    data = read_raster(path)
    if data.ndim == 2:
        data = np.repeat(data[:, :, None], 3, axis=2)
    if bands is not None:
        if len(bands) != 3 or max(bands) >= data.shape[2] or min(bands) < 0:
            raise DataError(path, f"bands {list(bands)} invalid for a raster with {data.shape[2]} channels")
        data = data[:, :, list(bands)]
    elif data.shape[2] > 3:
        data = data[:, :, :3]
    if data.dtype != np.uint8:
        if value_range is None:
            raise DataError(
                path, f"raster has dtype {data.dtype}; set the dataset's value_range [low, high] to map it to 8 bits"
            )
        lo, hi = float(value_range[0]), float(value_range[1])
        if hi <= lo:
            raise DataError(path, f"value_range {list(value_range)} must have high > low")
        data = np.clip((data.astype(np.float32) - lo) * (255.0 / (hi - lo)), 0, 255).round().astype(np.uint8)
    return np.ascontiguousarray(data)


def stitch_grid(parts: Sequence[Sequence[np.ndarray]], names: Sequence[Sequence[str]]) -> np.ndarray:
    """Stitch a row-major grid of rasters: parts of a row share a height, rows share a total width."""
    rows = []
    for r, (row, row_names) in enumerate(zip(parts, names, strict=True)):
        heights = {p.shape[0] for p in row}
        if len(heights) != 1:
            sizes = ", ".join(f"{n} ({p.shape[1]}x{p.shape[0]})" for p, n in zip(row, row_names, strict=True))
            raise DataError(row_names[0], f"parts of grid row {r} do not stitch: heights differ: {sizes}")
        channels = {p.shape[2:] for p in row}
        if len(channels) != 1:
            raise DataError(row_names[0], f"parts of grid row {r} have different channel counts")
        rows.append(np.concatenate(list(row), axis=1))
    widths = {row.shape[1] for row in rows}
    if len(widths) != 1:
        sizes = ", ".join(
            f"row {r} starting {n[0]}: {row.shape[1]} px" for r, (row, n) in enumerate(zip(rows, names, strict=True))
        )
        raise DataError(names[0][0], f"grid rows do not stitch: total widths differ: {sizes}")
    return np.ascontiguousarray(np.concatenate(rows, axis=0))

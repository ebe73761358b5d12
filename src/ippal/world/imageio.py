"""Reading raster files (PNG, JPEG, TIFF/GeoTIFF) and stitching grids of parts, with clear errors.

OpenCV decodes a truncated JPEG (an interrupted copy or download) with only a warning on stderr and
fills the missing rows with grey, so every file is checked for completeness before it is decoded:

* JPEG: the file must end with the end-of-image marker ``FF D9``; PNG: with the ``IEND`` chunk. Reading
  the last bytes costs nothing. Files with data after the marker (camera "motion photo" trailers) are
  legal, so when the marker is not at the very end, Pillow (installed with matplotlib) decodes the file
  strictly and decides: a truncated file makes it stop with "image file is truncated".
* TIFF: the end of the last strip or tile (offsets plus byte counts from the first IFD, read by
  Pillow without decoding) must lie inside the file. A TIFF layout Pillow cannot parse is left to
  OpenCV.

This catches truncation, the common failure; a file damaged in the middle with its end intact is not
detected.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from ippal.core.errors import DataError

RASTER_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")

logger = logging.getLogger(__name__)

_JPEG_EOI = b"\xff\xd9"
_PNG_IEND = b"IEND\xaeB`\x82"
_TIFF_OFFSETS = ((273, 279, "strip"), (324, 325, "tile"))  # (offsets tag, byte counts tag, kind)


def _decodes_strictly(path: Path) -> str | None:
    """Why Pillow cannot decode ``path`` completely, or None (decoded, or not even recognised).

    Pillow refuses truncated data unless ``PIL.ImageFile.LOAD_TRUNCATED_IMAGES`` is set (never here).
    A file Pillow does not recognise at all is left to OpenCV ("unreadable raster").
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            image.load()
    except UnidentifiedImageError:
        return None
    except Exception as exc:  # Pillow raises OSError, SyntaxError, ValueError... for damaged files
        return str(exc) or type(exc).__name__
    return None


def _tiff_data_end(path: Path) -> tuple[int, str] | None:
    """Where the image data of a TIFF's first IFD ends (bytes) and whether strips or tiles; None if unknown."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            tags = getattr(image, "tag_v2", None)
            if tags is None:
                return None
            for offsets_tag, counts_tag, kind in _TIFF_OFFSETS:
                offsets, counts = tags.get(offsets_tag), tags.get(counts_tag)
                if offsets is not None and counts is not None:
                    offsets = offsets if isinstance(offsets, tuple) else (offsets,)
                    counts = counts if isinstance(counts, tuple) else (counts,)
                    return max(int(o) + int(c) for o, c in zip(offsets, counts, strict=False)), kind
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        logger.debug("%s: TIFF layout not checked (%s)", path, exc)
    return None


def check_complete(path: Path) -> None:
    """Raise :class:`DataError` when the raster file at ``path`` is truncated (see the module docstring)."""
    suffix = path.suffix.lower()
    size = path.stat().st_size
    if suffix in (".jpg", ".jpeg", ".png"):
        kind, marker = ("JPEG", _JPEG_EOI) if suffix != ".png" else ("PNG", _PNG_IEND)
        with path.open("rb") as f:
            f.seek(max(0, size - len(marker)))
            if f.read() == marker:
                return
        reason = _decodes_strictly(path)
        if reason is not None:
            what = "end-of-image marker FF D9" if kind == "JPEG" else "IEND chunk"
            raise DataError(
                path,
                f"truncated or damaged {kind} file ({size} bytes): it does not end with the {what} and a strict "
                f"decoder stops early ({reason}); the file was probably cut short by an interrupted copy or "
                "download: copy it again",
            )
    elif suffix in (".tif", ".tiff"):
        end = _tiff_data_end(path)
        if end is not None and end[0] > size:
            raise DataError(
                path,
                f"truncated TIFF file: its image data ({end[1]}s) end at byte {end[0]} but the file has only "
                f"{size} bytes; the file was probably cut short by an interrupted copy or download: copy it again",
            )


def read_raster(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a raster unchanged: ``(H, W)`` or ``(H, W, C)``, channels in RGB(A) order.

    GeoTIFFs are read as plain TIFF rasters: the geo-referencing tags are not used, the ground sample
    distance comes from the dataset config. A truncated file raises :class:`DataError` naming it.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(path, "file not found")
    if path.suffix.lower() not in RASTER_SUFFIXES:
        raise DataError(path, f"unsupported raster format '{path.suffix}', expected one of {RASTER_SUFFIXES}")
    check_complete(path)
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

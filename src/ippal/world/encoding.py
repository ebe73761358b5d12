"""Label encodings: colour-coded RGB masks and index masks, decoded to class indices.

Both decoders are table lookups (no per-pixel Python), and both refuse values they do not know:
the error names the file, each unknown colour or index and how many pixels carry it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ippal.core.errors import DataError
from ippal.world.classes import IGNORE_INDEX

_UNKNOWN = 254  # internal marker, never a valid class (class sets are smaller than 254)


@dataclass(frozen=True)
class ColourEncoding:
    """Class ``i`` is coded by ``colours[i]`` (RGB); ``ignore_colours`` decode to the ignore index."""

    colours: tuple[tuple[int, int, int], ...]
    ignore_colours: tuple[tuple[int, int, int], ...] = ()

    def decode(self, rgb: np.ndarray, source: object) -> np.ndarray:
        """``(H, W, 3)`` uint8 RGB mask -> ``(H, W)`` uint8 class indices (255 = ignore)."""
        if rgb.ndim != 3 or rgb.shape[2] < 3:
            raise DataError(source, f"colour-coded label mask must have 3 channels, got shape {rgb.shape}")
        rgb = rgb[:, :, :3]
        if rgb.dtype != np.uint8:
            raise DataError(source, f"colour-coded label mask must be 8-bit, got {rgb.dtype}")
        keys = _colour_keys(rgb)
        lut = np.full(1 << 24, _UNKNOWN, np.uint8)
        for colour in self.ignore_colours:
            lut[_key(colour)] = IGNORE_INDEX
        for index, colour in enumerate(self.colours):
            lut[_key(colour)] = index
        labels = lut[keys]
        unknown = labels == _UNKNOWN
        if unknown.any():
            values, counts = np.unique(keys[unknown], return_counts=True)
            order = np.argsort(-counts)[:8]
            listing = ", ".join(
                f"RGB({v >> 16},{(v >> 8) & 255},{v & 255}) x {c} px"
                for v, c in zip(values[order], counts[order], strict=True)
            )
            more = f" and {len(values) - len(order)} more" if len(values) > len(order) else ""
            raise DataError(
                source,
                f"unknown label colour(s): {listing}{more}; add them to the dataset's label colours or ignore colours",
            )
        return labels

    def encode(self, labels: np.ndarray, ignore_colour: tuple[int, int, int] | None = None) -> np.ndarray:
        """Inverse of :meth:`decode`: class indices -> RGB mask (ignore -> first ignore colour)."""
        if ignore_colour is None:
            ignore_colour = self.ignore_colours[0] if self.ignore_colours else (0, 0, 0)
        lut = np.zeros((256, 3), np.uint8)
        lut[:] = ignore_colour
        lut[: len(self.colours)] = np.asarray(self.colours, np.uint8)
        return lut[labels]


@dataclass(frozen=True)
class IndexEncoding:
    """Raw mask values map to classes through ``mapping`` (raw -> class index); identity if empty.

    ``ignore_values`` decode to the ignore index. Masks may be 8- or 16-bit single channel.
    """

    num_classes: int
    mapping: Mapping[int, int] = field(default_factory=dict)
    ignore_values: tuple[int, ...] = ()

    def decode(self, raw: np.ndarray, source: object) -> np.ndarray:
        if raw.ndim == 3:
            if not (np.all(raw[:, :, 0] == raw[:, :, 1]) and np.all(raw[:, :, 1] == raw[:, :, 2])):
                raise DataError(
                    source,
                    "index label mask has 3 differing channels: is it colour-coded? "
                    "Set the dataset's label encoding to 'colour'",
                )
            raw = raw[:, :, 0]
        if raw.dtype not in (np.uint8, np.uint16):
            raise DataError(source, f"index label mask must be 8- or 16-bit, got {raw.dtype}")
        size = 256 if raw.dtype == np.uint8 else 65536
        lut = np.full(size, _UNKNOWN, np.uint8)
        if self.mapping:
            for raw_value, index in self.mapping.items():
                if not (0 <= int(index) < self.num_classes or int(index) == IGNORE_INDEX):
                    raise DataError(
                        source,
                        f"index mapping {raw_value} -> {index} is not a class in "
                        f"[0, {self.num_classes}) or {IGNORE_INDEX}",
                    )
                if 0 <= int(raw_value) < size:
                    lut[int(raw_value)] = int(index)
        else:
            lut[: self.num_classes] = np.arange(self.num_classes, dtype=np.uint8)
        for value in self.ignore_values:
            if 0 <= int(value) < size:
                lut[int(value)] = IGNORE_INDEX
        labels = lut[raw]
        unknown = labels == _UNKNOWN
        if unknown.any():
            values, counts = np.unique(raw[unknown], return_counts=True)
            listing = ", ".join(f"{v} x {c} px" for v, c in zip(values[:8], counts[:8], strict=True))
            raise DataError(
                source,
                f"unknown label index value(s): {listing}; expected class indices "
                f"0..{self.num_classes - 1}, a mapped raw value or an ignore value",
            )
        return labels


def _key(colour: Sequence[int]) -> int:
    r, g, b = (int(c) for c in colour)
    return (r << 16) | (g << 8) | b


def _colour_keys(rgb: np.ndarray) -> np.ndarray:
    rgb32 = rgb.astype(np.uint32)
    return (rgb32[:, :, 0] << 16) | (rgb32[:, :, 1] << 8) | rgb32[:, :, 2]

"""A (K, H, W) stack of map layers stored as lazily allocated tiles.

A tile of ``tile`` x ``tile`` cells (smaller at the grid's right and bottom edges) holds all K layers
of its cells, (K, th, tw). Tiles are allocated, filled with ``fill``, the first time a rectangle that
touches them is added to; every cell of a tile that was never allocated reads as ``fill``. Memory is
therefore proportional to the observed area (rounded out to whole tiles), not to the grid: at paper
scale (6000 x 6000 cells, 7 classes) the dense float32 stack is 1.0 GB whatever was observed.

Reading never allocates. Values are exactly those of a dense array updated with the same additions in
the same order: each cell's arithmetic is unchanged, only where it is stored differs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from ippal.mapping.grid import CellRect

TILE_CELLS = 128
"""Default tile side in cells, about 1/3 of a paper-scale footprint (400 cells): the allocated area
exceeds the observed area by 1.34x after 200 random footprints (docs/benchmarks.md) while a footprint
touches 16 tiles (25 at most)."""


class TiledLayers:
    """``layers`` x ``height`` x ``width`` values of ``dtype``, ``fill`` where never written."""

    def __init__(
        self,
        layers: int,
        shape: tuple[int, int],
        fill: float,
        dtype: np.dtype | type = np.float32,
        tile: int = TILE_CELLS,
    ) -> None:
        if layers < 1 or shape[0] < 1 or shape[1] < 1:
            raise ValueError(f"need at least one layer and one cell, got {layers} layers of {shape}")
        if tile < 1:
            raise ValueError(f"tile side must be >= 1 cell, got {tile}")
        self.layers = int(layers)
        self.height, self.width = int(shape[0]), int(shape[1])
        self.dtype = np.dtype(dtype)
        self.fill = self.dtype.type(fill)
        self.tile = int(tile)
        self.tiles_y = math.ceil(self.height / self.tile)
        self.tiles_x = math.ceil(self.width / self.tile)
        self._tiles: dict[tuple[int, int], np.ndarray] = {}

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int, int]:
        return self.layers, self.height, self.width

    @property
    def ndim(self) -> int:
        return 3

    @property
    def nbytes(self) -> int:
        """Bytes held by the allocated tiles."""
        return sum(t.nbytes for t in self._tiles.values())

    @property
    def tiles_allocated(self) -> int:
        return len(self._tiles)

    def tile_rect(self, ty: int, tx: int) -> CellRect:
        """The cells of tile (ty, tx)."""
        t = self.tile
        return CellRect(tx * t, ty * t, min((tx + 1) * t, self.width), min((ty + 1) * t, self.height))

    def allocated(self) -> Iterator[tuple[CellRect, np.ndarray]]:
        """(cells, values (K, th, tw)) of every allocated tile, in row-major tile order."""
        for key in sorted(self._tiles):
            yield self.tile_rect(*key), self._tiles[key]

    def _pieces(self, rect: CellRect) -> Iterator[tuple[tuple[int, int], CellRect]]:
        """Tile keys overlapping ``rect`` (clipped to the grid) with the overlap's cells."""
        t = self.tile
        x0, y0 = max(rect.x0, 0), max(rect.y0, 0)
        x1, y1 = min(rect.x1, self.width), min(rect.y1, self.height)
        if x1 <= x0 or y1 <= y0:
            return
        for ty in range(y0 // t, (y1 - 1) // t + 1):
            for tx in range(x0 // t, (x1 - 1) // t + 1):
                yield (ty, tx), CellRect(max(x0, tx * t), max(y0, ty * t), min(x1, (tx + 1) * t), min(y1, (ty + 1) * t))

    def _tile(self, key: tuple[int, int]) -> np.ndarray:
        tile = self._tiles.get(key)
        if tile is None:
            r = self.tile_rect(*key)
            tile = self._tiles[key] = np.full((self.layers, r.height, r.width), self.fill, self.dtype)
        return tile

    # ------------------------------------------------------------------ writing
    def add(self, rect: CellRect, values: np.ndarray) -> None:
        """``self[:, rows, cols] += values`` for the cells of ``rect`` (values (K, h, w), any float dtype).

        The sum is computed in the wider of the two dtypes and rounded to ``dtype`` once per call.
        """
        expected = (self.layers, rect.height, rect.width)
        if values.shape != expected:
            raise ValueError(f"values of shape {values.shape} for {rect} (expected {expected})")
        if rect.x0 < 0 or rect.y0 < 0 or rect.x1 > self.width or rect.y1 > self.height:
            raise ValueError(f"{rect} lies outside the {self.width} x {self.height} grid")
        t = self.tile
        for key, piece in self._pieces(rect):
            tile = self._tile(key)
            oy, ox = key[0] * t, key[1] * t
            dst = tile[:, piece.y0 - oy : piece.y1 - oy, piece.x0 - ox : piece.x1 - ox]
            src = values[:, piece.y0 - rect.y0 : piece.y1 - rect.y0, piece.x0 - rect.x0 : piece.x1 - rect.x0]
            self._accumulate(dst, src)

    def _accumulate(self, dst: np.ndarray, src: np.ndarray) -> None:
        """``dst += src`` in place, rounding once to ``dst.dtype``."""
        rows_contiguous = dst.strides[-1] == dst.itemsize and src.strides[-1] == src.itemsize
        if dst.dtype != np.float16 or src.dtype != np.float32 or not rows_contiguous:
            np.add(dst, src, out=dst, casting="same_kind")
            return
        # NumPy converts float16 element by element (about 4 ns a value here); OpenCV's conversion is
        # vectorised and rounds the same way (to nearest even), so the result is identical, 7x faster.
        for d, s in zip(dst, src, strict=True):
            out = cv2.add(d, s, dst=d, dtype=cv2.CV_16F)
            if out is not d:  # OpenCV allocated a new array instead of writing into d
                d[...] = out

    # ------------------------------------------------------------------ reading
    def read(self, rect: CellRect, dtype: np.dtype | type | None = None) -> np.ndarray:
        """A dense copy (K, h, w) of the cells of ``rect`` (clipped to the grid)."""
        x0, y0 = min(max(rect.x0, 0), self.width), min(max(rect.y0, 0), self.height)
        x1, y1 = min(max(rect.x1, x0), self.width), min(max(rect.y1, y0), self.height)
        out = np.full((self.layers, y1 - y0, x1 - x0), self.fill, dtype or self.dtype)
        t = self.tile
        for key, piece in self._pieces(CellRect(x0, y0, x1, y1)):
            tile = self._tiles.get(key)
            if tile is not None:
                oy, ox = key[0] * t, key[1] * t
                out[:, piece.y0 - y0 : piece.y1 - y0, piece.x0 - x0 : piece.x1 - x0] = tile[
                    :, piece.y0 - oy : piece.y1 - oy, piece.x0 - ox : piece.x1 - ox
                ]
        return out

    def to_array(self, dtype: np.dtype | type | None = None) -> np.ndarray:
        """The whole stack as a dense (K, H, W) array (K * H * W values: large at paper scale)."""
        return self.read(CellRect(0, 0, self.width, self.height), dtype)

    def __array__(self, dtype: np.dtype | None = None, copy: bool | None = None) -> np.ndarray:
        return self.to_array(dtype)

    def __getitem__(self, key: object) -> np.ndarray:
        """NumPy basic indexing ``[layer, rows, cols]`` with integers and slices; returns a copy."""
        key = key if isinstance(key, tuple) else (key,)
        if len(key) > 3 or any(not isinstance(k, int | slice | np.integer) for k in key):
            raise TypeError(f"TiledLayers supports [layer, rows, cols] with integers and slices, got {key!r}")
        key = key + (slice(None),) * (3 - len(key))
        picks = [np.arange(size)[k] for k, size in zip(key[1:], (self.height, self.width), strict=True)]
        (r0, r1), (c0, c1) = ((int(p.min()), int(p.max()) + 1) if p.size else (0, 0) for p in picks)
        block = self.read(CellRect(c0, r0, c1, r1))
        block = np.take(block, picks[0] - r0, axis=1)
        block = np.take(block, picks[1] - c0, axis=block.ndim - 1)
        return block[key[0]]

    def argmax(self) -> np.ndarray:
        """(H, W) index of the largest layer per cell (0 in unallocated tiles: all layers equal)."""
        out = np.zeros((self.height, self.width), np.intp)
        for rect, tile in self.allocated():
            out[rect.slices] = np.argmax(tile, axis=0)
        return out

    # ------------------------------------------------------------------ persistence
    def save_npy(self, path: str | os.PathLike[str], dtype: np.dtype | type) -> None:
        """Write the dense stack as a ``.npy`` file of ``dtype``, byte for byte what ``np.save`` writes
        for ``self.to_array().astype(dtype)``, streaming one band of tile rows at a time."""
        dtype = np.dtype(dtype)
        header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": self.shape}
        with Path(path).open("wb") as fp:
            np.lib.format.write_array_header_1_0(fp, header)
            for k in range(self.layers):
                for ty in range(self.tiles_y):
                    y0, y1 = ty * self.tile, min((ty + 1) * self.tile, self.height)
                    band = np.full((y1 - y0, self.width), self.fill, self.dtype)
                    for tx in range(self.tiles_x):
                        tile = self._tiles.get((ty, tx))
                        if tile is not None:
                            band[:, tx * self.tile : tx * self.tile + tile.shape[2]] = tile[k]
                    fp.write(band.astype(dtype, copy=False).tobytes())

    @classmethod
    def from_array(
        cls, values: np.ndarray, fill: float, dtype: np.dtype | type = np.float32, tile: int = TILE_CELLS
    ) -> TiledLayers:
        """Tiles of a dense (K, H, W) array (e.g. a memory-mapped file): only tiles with a value
        other than ``fill`` (after conversion to ``dtype``) are allocated."""
        stack = cls(values.shape[0], values.shape[1:], fill, dtype, tile)
        for ty in range(stack.tiles_y):
            for tx in range(stack.tiles_x):
                rect = stack.tile_rect(ty, tx)
                block = np.asarray(values[:, rect.y0 : rect.y1, rect.x0 : rect.x1], dtype=stack.dtype)
                if np.any(block != stack.fill):
                    stack._tiles[(ty, tx)] = np.ascontiguousarray(block)
        return stack

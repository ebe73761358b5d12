"""The map grid: square cells over the world, and the cell rectangle under a camera footprint."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ippal.config.schema import check
from ippal.core.rect import Rect


@dataclass(frozen=True)
class MappingConfig:
    """The ``mapping`` config section."""

    cell_m: float = 1.0
    """Cell side in metres; may be coarser than the world's pixels (predictions are area-averaged)."""
    informed_prior: bool = True
    """Before each mission, re-fuse every earlier collected image with the current model (the paper's
    informed map prior), each counted in the training-count map T; false starts every mission from an
    empty map: uniform semantics, no acquisition scores and T = 0 everywhere (the paper's ablation)."""
    sensor_rate_hz: float = 0.0
    """Continuous sensor stream: images taken at this rate between waypoints are mapped (not kept for
    training). 0 disables the stream (the paper's default)."""
    store_dtype: str = "float16"
    """dtype of the semantic log-odds written to disk (float16 halves the DVC cache; planning uses float32)."""
    logodds_dtype: str = "float32"
    """dtype the semantic log-odds are accumulated in. float16 halves the largest map layer (0.5 GB instead
    of 1.0 GB for 7 classes at paper scale, 6000 x 6000 cells, where observed) but rounds after every
    fused image: measured errors in docs/benchmarks.md. Planners read only the float32 acquisition and
    count layers, so missions fly the same paths either way."""

    def __post_init__(self) -> None:
        check(self.cell_m > 0, self, "cell_m", "a positive cell size in metres")
        check(self.sensor_rate_hz >= 0, self, "sensor_rate_hz", "a rate >= 0 Hz (0 disables the stream)")
        check(self.store_dtype in ("float16", "float32"), self, "store_dtype", "float16 or float32")
        check(self.logodds_dtype in ("float16", "float32"), self, "logodds_dtype", "float16 or float32")


CellRect = Rect
"""Cells [x0, x1) x [y0, y1) of the grid (column = x, row = y)."""


@dataclass(frozen=True)
class Grid:
    """``width`` x ``height`` cells of ``cell_m`` metres covering a world of ``size_m``."""

    cell_m: float
    width: int
    height: int

    @classmethod
    def for_world(cls, size_m: tuple[float, float], cell_m: float) -> Grid:
        return cls(cell_m, max(1, math.ceil(size_m[0] / cell_m - 1e-9)), max(1, math.ceil(size_m[1] / cell_m - 1e-9)))

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return self.height, self.width

    def rect_m(self, x_min: float, y_min: float, x_max: float, y_max: float) -> CellRect:
        """Cells covered by a metric rectangle (rounded to the nearest cell edge, clipped to the grid)."""
        c = self.cell_m
        x0 = min(max(round(x_min / c), 0), self.width)
        y0 = min(max(round(y_min / c), 0), self.height)
        x1 = min(max(round(x_max / c), x0), self.width)
        y1 = min(max(round(y_max / c), y0), self.height)
        return CellRect(x0, y0, x1, y1)

    def footprint(self, x: float, y: float, size_m: tuple[float, float]) -> CellRect:
        """Cells under a footprint of ``size_m`` (width, height) centred at (x, y) metres."""
        return self.rect_m(x - size_m[0] / 2, y - size_m[1] / 2, x + size_m[0] / 2, y + size_m[1] / 2)

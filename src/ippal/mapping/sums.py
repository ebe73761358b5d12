"""Summed-area tables: the sum of a layer under any axis-aligned rectangle in O(1).

Every planner asks "how much uncertainty (or training data) lies under a camera at this pose?"
thousands of times per decision; with a table built once per decision each answer is four lookups.
This is the one implementation: the planners' objective (``ippal.planning.objective``) builds its
tables over block sums with it and looks footprints up at fractional block coordinates.

Rectangles are given by corner coordinates in table units (cells, or blocks of cells): integer corners
give exact sums; fractional corners interpolate the table bilinearly, which is exact for layers that
are constant within each unit.
"""

from __future__ import annotations

import numpy as np

from ippal.mapping.grid import CellRect


class SummedArea:
    """``table[r, c]`` = sum of ``layer[:r, :c]`` (float64, shape (H + 1, W + 1)) for a layer (H, W)."""

    def __init__(self, layer: np.ndarray) -> None:
        self.height, self.width = int(layer.shape[0]), int(layer.shape[1])
        self.table = np.zeros((self.height + 1, self.width + 1), np.float64)
        np.cumsum(np.cumsum(layer, axis=0, dtype=np.float64), axis=1, out=self.table[1:, 1:])

    def sum(self, rect: CellRect) -> float:
        """Exact sum of the layer over ``rect`` (integer cell corners)."""
        t = self.table
        return float(t[rect.y1, rect.x1] - t[rect.y0, rect.x1] - t[rect.y1, rect.x0] + t[rect.y0, rect.x0])

    def sums(self, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`sum` over arrays of integer rectangle corners."""
        t = self.table
        return t[y1, x1] - t[y0, x1] - t[y1, x0] + t[y0, x0]

    def interpolate(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The table interpolated bilinearly at fractional coordinates ``x``, ``y`` (clipped to the layer)."""
        h, w = self.height, self.width
        table = self.table
        x = np.clip(x, 0.0, w)
        y = np.clip(y, 0.0, h)
        x0 = np.minimum(np.floor(x).astype(np.int64), w - 1)
        y0 = np.minimum(np.floor(y).astype(np.int64), h - 1)
        fx, fy = x - x0, y - y0
        t00, t01 = table[y0, x0], table[y0, x0 + 1]
        t10, t11 = table[y0 + 1, x0], table[y0 + 1, x0 + 1]
        return (t00 * (1 - fx) + t01 * fx) * (1 - fy) + (t10 * (1 - fx) + t11 * fx) * fy

    def area_sums(self, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> np.ndarray:
        """Sums over rectangles with fractional corners (arrays of any matching shape)."""
        f = self.interpolate
        return f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0)

    def _interpolate_scalar(self, x: float, y: float) -> float:
        h, w = self.height, self.width
        x = min(max(x, 0.0), float(w))
        y = min(max(y, 0.0), float(h))
        x0, y0 = min(int(x), w - 1), min(int(y), h - 1)
        fx, fy = x - x0, y - y0
        row0, row1 = self.table[y0], self.table[y0 + 1]
        top = row0[x0] * (1 - fx) + row0[x0 + 1] * fx
        bottom = row1[x0] * (1 - fx) + row1[x0 + 1] * fx
        return float(top * (1 - fy) + bottom * fy)

    def area_sum(self, x0: float, y0: float, x1: float, y1: float) -> float:
        """Scalar :meth:`area_sums` without NumPy dispatch overhead (for tree search)."""
        f = self._interpolate_scalar
        return f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0)

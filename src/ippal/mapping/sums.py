"""Summed-area tables: the sum of a map layer under any axis-aligned footprint in O(1).

Every planner asks "how much uncertainty (or training data) lies under a camera at this pose?"
thousands of times per decision; with a table built once per decision each answer is four lookups.
"""

from __future__ import annotations

import numpy as np

from ippal.mapping.grid import CellRect


class SummedArea:
    """``table[r, c]`` = sum of ``layer[:r, :c]`` (float64, shape (H + 1, W + 1))."""

    def __init__(self, layer: np.ndarray) -> None:
        self.table = np.zeros((layer.shape[0] + 1, layer.shape[1] + 1), np.float64)
        np.cumsum(np.cumsum(layer, axis=0, dtype=np.float64), axis=1, out=self.table[1:, 1:])

    def sum(self, rect: CellRect) -> float:
        t = self.table
        return float(t[rect.y1, rect.x1] - t[rect.y0, rect.x1] - t[rect.y1, rect.x0] + t[rect.y0, rect.x0])

    def sums(self, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`sum` over arrays of rectangle corners (cell indices)."""
        t = self.table
        return t[y1, x1] - t[y0, x1] - t[y1, x0] + t[y0, x0]

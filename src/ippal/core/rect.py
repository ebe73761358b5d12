"""Integer axis-aligned rectangles: a footprint in world pixels, a footprint in map cells."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Rect:
    """Columns [x0, x1) and rows [y0, y1) of a 2-D array."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0

    @property
    def slices(self) -> tuple[slice, slice]:
        """(rows, cols) slices for indexing an array ``a[rect.slices]``."""
        return slice(self.y0, self.y1), slice(self.x0, self.x1)

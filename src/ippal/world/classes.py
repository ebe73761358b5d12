"""The semantic class set of a world: names, display colours and the ignore value."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

IGNORE_INDEX = 255
"""Label value of pixels that carry no class (unlabelled, boundaries); skipped by losses and metrics."""

POTSDAM_CLASSES = ("impervious", "building", "low_vegetation", "tree", "car", "clutter")
"""Class order of the ISPRS Potsdam benchmark (and of the synthetic default world)."""

POTSDAM_COLOURS = ((255, 255, 255), (0, 0, 255), (0, 255, 255), (0, 255, 0), (255, 255, 0), (255, 0, 0))
"""ISPRS colour coding (RGB) of :data:`POTSDAM_CLASSES`."""


@dataclass(frozen=True)
class ClassSet:
    """Class names in index order, an RGB display colour per class, and the ignore value."""

    names: tuple[str, ...]
    colours: tuple[tuple[int, int, int], ...]
    ignore_index: int = IGNORE_INDEX

    def __post_init__(self) -> None:
        if len(self.names) < 2:
            raise ValueError(f"a class set needs at least two classes, got {list(self.names)}")
        if len(self.colours) != len(self.names):
            raise ValueError(f"{len(self.colours)} colours for {len(self.names)} classes")
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"class names must be unique, got {list(self.names)}")
        if not (len(self.names) <= self.ignore_index <= 255):
            raise ValueError(f"ignore index {self.ignore_index} must lie in [{len(self.names)}, 255]")

    @property
    def num_classes(self) -> int:
        return len(self.names)

    @classmethod
    def from_config(
        cls, names: Sequence[str], colours: Sequence[Sequence[int]] | None, ignore_index: int = IGNORE_INDEX
    ) -> ClassSet:
        if colours is None:
            colours = default_palette(len(names))
        return cls(
            tuple(str(n) for n in names), tuple(tuple(int(c) for c in col) for col in colours), int(ignore_index)
        )

    def colourise(self, labels: np.ndarray, ignore_colour: tuple[int, int, int] = (0, 0, 0)) -> np.ndarray:
        """Map an index image ``(H, W)`` to an RGB image ``(H, W, 3)`` uint8 with the class colours."""
        lut = np.zeros((256, 3), np.uint8)
        lut[:] = ignore_colour
        lut[: self.num_classes] = np.asarray(self.colours, np.uint8)
        return lut[labels]

    def to_dict(self) -> dict:
        return {
            "names": list(self.names),
            "colours": [list(c) for c in self.colours],
            "ignore_index": self.ignore_index,
        }

    @classmethod
    def from_dict(cls, data: dict) -> ClassSet:
        return cls.from_config(data["names"], data.get("colours"), data.get("ignore_index", IGNORE_INDEX))


def default_palette(n: int) -> list[tuple[int, int, int]]:
    """``n`` well separated colours (HSV wheel) for class sets without configured colours."""
    import colorsys

    out = []
    for i in range(n):
        r, g, b = colorsys.hsv_to_rgb(i / max(n, 1), 0.75, 0.95)
        out.append((int(r * 255), int(g * 255), int(b * 255)))
    return out

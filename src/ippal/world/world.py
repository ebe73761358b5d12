"""The world: an orthomosaic RGB image, its label image, its ground sample distance and class set."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ippal.core.atomic import atomic_output_dir
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json
from ippal.world.classes import ClassSet


@dataclass
class World:
    """An orthomosaic with labels.

    Attributes:
        image: ``(H, W, 3)`` uint8 RGB; row index = y (down), column index = x (right).
        labels: ``(H, W)`` uint8 class indices, ``classes.ignore_index`` where unlabelled.
        gsd_m: ground sample distance in metres per pixel (square pixels).
        classes: the class set of ``labels``.
        name: a short identifier.
        regions: optional ``(H, W)`` uint8 map of named regions (districts of the synthetic world).
        region_names: names of the values in ``regions``.
        meta: free-form provenance (generator parameters, source files).
    """

    image: np.ndarray
    labels: np.ndarray
    gsd_m: float
    classes: ClassSet
    name: str = "world"
    regions: np.ndarray | None = None
    region_names: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.image.ndim != 3 or self.image.shape[2] != 3 or self.image.dtype != np.uint8:
            raise ValueError(f"world image must be (H, W, 3) uint8, got {self.image.shape} {self.image.dtype}")
        if self.labels.shape != self.image.shape[:2]:
            raise ValueError(f"labels {self.labels.shape} do not match image {self.image.shape[:2]}")
        if self.gsd_m <= 0:
            raise ValueError(f"gsd must be positive, got {self.gsd_m}")
        if self.regions is not None and self.regions.shape != self.labels.shape:
            raise ValueError("regions map does not match the labels")

    @property
    def size_px(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return int(self.image.shape[1]), int(self.image.shape[0])

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) in metres."""
        return self.image.shape[1] * self.gsd_m, self.image.shape[0] * self.gsd_m

    def crop_px(self, x0: int, y0: int, x1: int, y1: int, name: str | None = None) -> World:
        """The sub-world of pixel columns [x0, x1) and rows [y0, y1)."""
        regions = None if self.regions is None else self.regions[y0:y1, x0:x1].copy()
        return World(
            self.image[y0:y1, x0:x1].copy(),
            self.labels[y0:y1, x0:x1].copy(),
            self.gsd_m,
            self.classes,
            name or self.name,
            regions,
            self.region_names,
            {**self.meta, "crop_px": [x0, y0, x1, y1]},
        )

    def class_fractions(self) -> dict[str, float]:
        counts = np.bincount(self.labels.ravel(), minlength=256)
        total = max(int(counts.sum()), 1)
        out = {n: counts[i] / total for i, n in enumerate(self.classes.names)}
        out["ignore"] = counts[self.classes.ignore_index] / total
        return out

    def metadata(self) -> dict[str, Any]:
        w, h = self.size_px
        return {
            "name": self.name,
            "gsd_m": self.gsd_m,
            "size_px": [w, h],
            "size_m": [w * self.gsd_m, h * self.gsd_m],
            "classes": self.classes.to_dict(),
            "class_fractions": self.class_fractions(),
            "region_names": list(self.region_names),
            "meta": self.meta,
        }

    def save(self, folder: str | os.PathLike[str]) -> None:
        """Write ``image.png``, ``labels.png``, ``regions.png`` (if any) and ``meta.json`` atomically."""
        with atomic_output_dir(folder) as tmp:
            self.write_into(tmp)

    def write_into(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        _write_png(folder / "image.png", self.image[:, :, ::-1])
        _write_png(folder / "labels.png", self.labels)
        if self.regions is not None:
            _write_png(folder / "regions.png", self.regions)
        write_json(folder / "meta.json", self.metadata())

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> World:
        folder = Path(folder)
        if not folder.is_dir():
            raise DataError(folder, "world folder not found (run the tile_dataset stage first)")
        meta = read_json(folder / "meta.json")
        image = _read_png(folder / "image.png", cv2.IMREAD_COLOR)[:, :, ::-1]
        labels = _read_png(folder / "labels.png", cv2.IMREAD_UNCHANGED)
        regions_path = folder / "regions.png"
        regions = _read_png(regions_path, cv2.IMREAD_UNCHANGED) if regions_path.exists() else None
        try:
            return cls(
                np.ascontiguousarray(image),
                labels,
                float(meta["gsd_m"]),
                ClassSet.from_dict(meta["classes"]),
                meta.get("name", folder.name),
                regions,
                tuple(meta.get("region_names", ())),
                meta.get("meta", {}),
            )
        except (KeyError, ValueError) as exc:
            raise DataError(folder, f"inconsistent world files: {exc}") from None


def _write_png(path: Path, array: np.ndarray) -> None:
    ok, buffer = cv2.imencode(".png", array, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise DataError(path, "PNG encoding failed")
    path.write_bytes(buffer.tobytes())


def _read_png(path: Path, flags: int) -> np.ndarray:
    if not path.exists():
        raise DataError(path, "file not found")
    data = cv2.imread(str(path), flags)
    if data is None:
        raise DataError(path, "unreadable PNG")
    return data

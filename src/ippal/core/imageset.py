"""A set of equally sized RGB images with optional label images and per-image records.

On disk an image set is a folder::

    images.npy     (N, H, W, 3) uint8, RGB
    labels.npy     (N, H, W) uint8 class indices (absent for unlabelled sets)
    pseudo_labels.npy  (N, H, W) uint8 pseudo labels (optional; never human labels: from the terrain map,
                   the ignore index where there is none)
    manifest.json  {"meta": {...}, "records": [{"pose": [x, y, z], ...}, ...]}

Arrays are stored uncompressed: ``.npy`` files are byte-identical for identical content, which keeps
DVC hashes stable, and a few hundred small images load in milliseconds.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ippal.core.atomic import atomic_output_dir
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json


@dataclass
class ImageSet:
    """Images ``(N, H, W, 3)`` uint8, labels ``(N, H, W)`` uint8 or ``None``, one record per image, and
    optional pseudo labels ``(N, H, W)`` uint8 kept apart from the (human) labels."""

    images: np.ndarray
    labels: np.ndarray | None = None
    records: list[dict[str, Any]] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    pseudo_labels: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.images.ndim != 4 or self.images.shape[-1] != 3 or self.images.dtype != np.uint8:
            raise ValueError(f"images must be (N, H, W, 3) uint8, got {self.images.shape} {self.images.dtype}")
        n = len(self.images)
        if self.labels is not None and (self.labels.shape != self.images.shape[:3] or self.labels.dtype != np.uint8):
            raise ValueError(
                f"labels must be (N, H, W) uint8 matching images {self.images.shape[:3]}, "
                f"got {self.labels.shape} {self.labels.dtype}"
            )
        if self.pseudo_labels is not None and (
            self.pseudo_labels.shape != self.images.shape[:3] or self.pseudo_labels.dtype != np.uint8
        ):
            raise ValueError(
                f"pseudo labels must be (N, H, W) uint8 matching images {self.images.shape[:3]}, "
                f"got {self.pseudo_labels.shape} {self.pseudo_labels.dtype}"
            )
        if not self.records:
            self.records = [{} for _ in range(n)]
        if len(self.records) != n:
            raise ValueError(f"{len(self.records)} records for {n} images")

    def __len__(self) -> int:
        return len(self.images)

    @property
    def image_size(self) -> tuple[int, int]:
        """(height, width) in pixels."""
        return int(self.images.shape[1]), int(self.images.shape[2])

    @property
    def poses(self) -> np.ndarray:
        """(N, 3) poses in metres (x, y, z); NaN where a record has no pose."""
        out = np.full((len(self), 3), np.nan)
        for i, record in enumerate(self.records):
            if "pose" in record:
                out[i] = record["pose"]
        return out

    @classmethod
    def empty(cls, image_size: tuple[int, int], labelled: bool = True, meta: dict | None = None) -> ImageSet:
        h, w = image_size
        images = np.zeros((0, h, w, 3), np.uint8)
        labels = np.zeros((0, h, w), np.uint8) if labelled else None
        return cls(images, labels, [], dict(meta or {}))

    @property
    def ignore_index(self) -> int:
        """The ignore value of the set's classes (``meta["classes"]``; 255 when the meta has none)."""
        return int(self.meta.get("classes", {}).get("ignore_index", 255))

    def concatenate(self, other: ImageSet) -> ImageSet:
        """A new set with ``other`` appended; both must be labelled alike and have one image size.

        Pseudo labels are kept when either set has them (the other's images get the ignore index).
        """
        if len(self) and len(other) and self.image_size != other.image_size:
            raise ValueError(f"image sizes differ: {self.image_size} vs {other.image_size}")
        if (self.labels is None) != (other.labels is None):
            raise ValueError("cannot concatenate a labelled and an unlabelled image set")
        images = np.concatenate([self.images, other.images]) if len(self) else other.images.copy()
        labels = None
        if self.labels is not None and other.labels is not None:
            labels = np.concatenate([self.labels, other.labels]) if len(self) else other.labels.copy()
        pseudo = None
        if self.pseudo_labels is not None or other.pseudo_labels is not None:
            pseudo = np.concatenate([self._pseudo_or_ignore(), other._pseudo_or_ignore(self.ignore_index)])
        return ImageSet(images, labels, [*self.records, *other.records], dict(self.meta), pseudo)

    def _pseudo_or_ignore(self, ignore_index: int | None = None) -> np.ndarray:
        if self.pseudo_labels is not None:
            return self.pseudo_labels
        fill = self.ignore_index if ignore_index is None else ignore_index
        return np.full(self.images.shape[:3], fill, np.uint8)

    def subset(self, indices: np.ndarray | list[int]) -> ImageSet:
        idx = np.asarray(indices, dtype=np.int64)
        labels = None if self.labels is None else self.labels[idx]
        pseudo = None if self.pseudo_labels is None else self.pseudo_labels[idx]
        return ImageSet(self.images[idx], labels, [self.records[i] for i in idx], dict(self.meta), pseudo)

    def save(self, folder: str | os.PathLike[str]) -> None:
        """Write the set atomically to ``folder`` (replacing an existing one)."""
        with atomic_output_dir(folder) as tmp:
            self.write_into(tmp)

    def write_into(self, folder: Path) -> None:
        """Write the set's files into an existing folder (used inside a larger atomic output)."""
        folder.mkdir(parents=True, exist_ok=True)
        np.save(folder / "images.npy", np.ascontiguousarray(self.images), allow_pickle=False)
        if self.labels is not None:
            np.save(folder / "labels.npy", np.ascontiguousarray(self.labels), allow_pickle=False)
        if self.pseudo_labels is not None:
            np.save(folder / "pseudo_labels.npy", np.ascontiguousarray(self.pseudo_labels), allow_pickle=False)
        write_json(folder / "manifest.json", {"meta": self.meta, "count": len(self), "records": self.records})

    @classmethod
    def load(cls, folder: str | os.PathLike[str], require_labels: bool = False) -> ImageSet:
        """Read a set written by :meth:`save`; missing or inconsistent files raise :class:`DataError`."""
        folder = Path(folder)
        if not folder.is_dir():
            raise DataError(folder, "image set folder not found (was the stage that writes it run?)")
        manifest = read_json(folder / "manifest.json")
        images = _load_array(folder / "images.npy")
        labels_path = folder / "labels.npy"
        labels = _load_array(labels_path) if labels_path.exists() else None
        if require_labels and labels is None:
            raise DataError(folder, "labels.npy missing: this image set has not been labelled")
        pseudo_path = folder / "pseudo_labels.npy"
        pseudo = _load_array(pseudo_path) if pseudo_path.exists() else None
        try:
            return cls(images, labels, list(manifest.get("records", [])), dict(manifest.get("meta", {})), pseudo)
        except ValueError as exc:
            raise DataError(folder, f"inconsistent image set: {exc}") from None


def _load_array(path: Path) -> np.ndarray:
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise DataError(path, "file not found") from None
    except (OSError, ValueError) as exc:
        raise DataError(path, f"not a readable .npy array ({exc})") from None

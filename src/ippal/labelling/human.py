"""Human labelling: export collected images with a manifest, import label PNGs, validate them.

Folder layout (one per mission), ``<labelling.folder>/mission_03/``::

    images/000.png ...       the collected images (RGB)
    labels/000.png ...       put the label images here (same size; see manifest.json)
    manifest.json            image ids, poses, classes, colours and the expected label format

The label stage exports (once) and then imports; while labels are missing it stops with the list of
what is still missing, and running it again after labelling continues.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ippal.core.errors import DataError, IppalError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.world.classes import ClassSet
from ippal.world.encoding import ColourEncoding, IndexEncoding
from ippal.world.imageio import read_raster


class LabelsMissing(IppalError):
    """Some exported images have no label file yet."""


def image_id(index: int) -> str:
    return f"{index:03d}"


def export(collected: ImageSet, folder: Path, classes: ClassSet, label_format: str) -> None:
    """Write the images and the manifest (images that are already there are left as they are)."""
    (folder / "images").mkdir(parents=True, exist_ok=True)
    (folder / "labels").mkdir(exist_ok=True)
    h, w = collected.image_size
    for i, image in enumerate(collected.images):
        path = folder / "images" / f"{image_id(i)}.png"
        if not path.exists():
            cv2.imwrite(str(path), image[:, :, ::-1])
    write_json(
        folder / "manifest.json",
        {
            "images": [
                {
                    "id": image_id(i),
                    "image": f"images/{image_id(i)}.png",
                    "label": f"labels/{image_id(i)}.png",
                    "pose": r.get("pose"),
                }
                for i, r in enumerate(collected.records)
            ],
            "size_px": [w, h],
            "label_format": label_format,
            "classes": [
                {"index": k, "name": n, "colour": list(c)}
                for k, (n, c) in enumerate(zip(classes.names, classes.colours, strict=True))
            ],
            "ignore": {"colour": [0, 0, 0], "index": classes.ignore_index},
            "instructions": (
                "Save one PNG per image in labels/ with the same file name and size. "
                + (
                    "Paint each pixel in its class colour; black (0, 0, 0) means 'do not know'."
                    if label_format == "colour"
                    else "Store each pixel's class index as an 8-bit grey value; 255 means 'do not know'."
                )
            ),
        },
    )


def import_labels(collected: ImageSet, folder: Path, classes: ClassSet, label_format: str) -> ImageSet:
    """Read and validate every label file; raise :class:`LabelsMissing` listing absent ones."""
    h, w = collected.image_size
    missing = [
        f"labels/{image_id(i)}.png"
        for i in range(len(collected))
        if not (folder / "labels" / f"{image_id(i)}.png").exists()
    ]
    if missing:
        shown = ", ".join(missing[:12]) + (f" and {len(missing) - 12} more" if len(missing) > 12 else "")
        raise LabelsMissing(
            f"{len(missing)} of {len(collected)} label files missing in {folder}: {shown}. "
            f"Label the images in {folder / 'images'} (see {folder / 'manifest.json'}), "
            "then run the stage again (dvc repro)"
        )
    if label_format == "colour":
        decoder = ColourEncoding(classes.colours, ignore_colours=((0, 0, 0),))
    else:
        decoder = IndexEncoding(classes.num_classes, ignore_values=(classes.ignore_index,))
    labels = np.zeros((len(collected), h, w), np.uint8)
    for i in range(len(collected)):
        path = folder / "labels" / f"{image_id(i)}.png"
        raw = read_raster(path)
        if raw.shape[:2] != (h, w):
            raise DataError(path, f"label is {raw.shape[1]}x{raw.shape[0]} px but its image is {w}x{h} px")
        if label_format == "colour" and raw.ndim == 3 and raw.shape[2] == 4:
            raw = raw[:, :, :3]
        labels[i] = decoder.decode(raw, path)
    return ImageSet(
        collected.images, labels, [{**r, "labelled_by": "human"} for r in collected.records], dict(collected.meta)
    )

"""Human labelling: export collected images with a manifest, import label PNGs, validate them.

Folder layout (one per mission), ``<labelling.folder>/mission_03/``::

    images/000.png ...       the collected images (RGB)
    labels/000.png ...       put the label images here (same size; see manifest.json)
    requested/000.png ...    sparse annotators only: the pixels to label (white); others are not used
    manifest.json            image ids, poses, SHA-256 of each image's pixels, classes, colours and
                             the expected label format
    stale/                   labels (and the images they were drawn on) moved aside because the
                             mission's image under that id changed

A label is tied to the pixels of the image it was drawn on: ``labels/003.png`` belongs to the image in
``images/003.png``. Every export compares the images already in the folder with the mission's
collected images; an image that differs (the mission was flown again with another planner or seed)
is re-exported and its label moved to ``stale/``, so an old label is never paired with new pixels.
Import checks the manifest's hashes against the collected images and the files on disk again, and
refuses a label whose image changed since it was exported. While labels are missing the stage stops
with the list of what is still missing; running it again after labelling continues.
"""

from __future__ import annotations

import hashlib
import logging
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ippal.core.atomic import atomic_write_bytes
from ippal.core.errors import DataError, IppalError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import read_json, write_json
from ippal.world.classes import ClassSet
from ippal.world.encoding import ColourEncoding, IndexEncoding
from ippal.world.imageio import read_raster

logger = logging.getLogger(__name__)

_ID = re.compile(r"^\d+$")


class LabelsMissing(IppalError):
    """Some exported images have no label file yet."""


def image_id(index: int) -> str:
    return f"{index:03d}"


def image_digest(image: np.ndarray) -> str:
    """SHA-256 (hex) of an image's pixels, its shape and dtype: the identity a label is tied to."""
    image = np.ascontiguousarray(image)
    h = hashlib.sha256(f"{image.dtype.str}{image.shape}".encode())
    h.update(image.tobytes())
    return h.hexdigest()


@dataclass
class ExportReport:
    """What an export did to a folder that already held files (paths relative to the folder)."""

    written: list[str] = field(default_factory=list)
    """Images written (new ids, or re-exported because the file differed from the mission's image)."""
    moved_aside: list[tuple[str, str]] = field(default_factory=list)
    """(label, where it went in stale/) for labels whose image changed."""
    unexpected: list[str] = field(default_factory=list)
    """Files in images/ or labels/ that belong to no image of the mission, with the reason."""


def _file_digest(path: Path) -> str | None:
    """Digest of the pixels of an exported image file, or None when it is unreadable."""
    try:
        return image_digest(read_raster(path))
    except DataError:
        return None


def _unexpected_files(folder: Path, sub: str, count: int, known: set[str]) -> list[str]:
    """Files in ``folder/sub`` that are not ``NNN.png`` for an image id of the mission, with why."""
    out = []
    directory = folder / sub
    if not directory.is_dir():
        return out
    last = image_id(count - 1) if count else None
    for path in sorted(directory.iterdir()):
        name = f"{sub}/{path.name}"
        if path.name.startswith(".") or name in known:
            continue
        if path.is_dir():
            out.append(f"{name} (a folder)")
        elif not _ID.match(path.stem):
            out.append(f"{name} (not named after an image id 000..{last})" if last else f"{name} (no images)")
        elif path.suffix != ".png":
            out.append(f"{name} (wrong extension: expected {sub}/{path.stem}.png)")
        elif path.stem != image_id(int(path.stem)):
            out.append(f"{name} (misnamed: ids have three digits, expected {sub}/{image_id(int(path.stem))}.png)")
        else:
            span = f"{count} images 000..{last}" if last else "no images"
            out.append(f"{name} (no such image: the mission has {span})")
    return out


def _move_aside(folder: Path, label: Path, old_digest: str | None, image: Path | None) -> str:
    """Move a stale label (and the image it was drawn on) to ``stale/``; its new relative path."""
    stale = folder / "stale"
    stale.mkdir(exist_ok=True)
    tag = (old_digest or hashlib.sha256(label.read_bytes()).hexdigest())[:12]
    target = stale / f"{label.stem}_{tag}.png"
    shutil.move(str(label), str(target))
    if image is not None and image.exists():
        shutil.move(str(image), str(stale / f"{label.stem}_{tag}_image.png"))
    return target.relative_to(folder).as_posix()


def _previous_digests(folder: Path) -> dict[str, str]:
    """Image digests recorded by the previous export (empty for none, or a manifest without hashes)."""
    path = folder / "manifest.json"
    if not path.exists():
        return {}
    try:
        manifest = read_json(path)
        return {e["id"]: e["sha256"] for e in manifest.get("images", []) if "sha256" in e}
    except (DataError, AttributeError, KeyError, TypeError):
        return {}


def export(
    collected: ImageSet, folder: Path, classes: ClassSet, label_format: str, requested: np.ndarray | None = None
) -> ExportReport:
    """Write the images and the manifest, keeping the labels that still match their images.

    ``requested`` (N, H, W) bool, from a sparse annotator: written as ``requested/NNN.png`` masks
    (white = label this pixel); only those pixels of a label are used. None: label every pixel.

    An image already in the folder is kept when its pixels equal the mission's image of that id;
    otherwise it is re-exported and its label (if any) moved to ``stale/`` together with the old
    image. Images and labels of ids beyond the mission's images go to ``stale/`` too. Other files in
    ``images/`` or ``labels/`` are reported (logged and returned), not touched.
    """
    images_dir, labels_dir = folder / "images", folder / "labels"
    images_dir.mkdir(parents=True, exist_ok=True)
    labels_dir.mkdir(exist_ok=True)
    report = ExportReport()
    previous = _previous_digests(folder)
    digests = [image_digest(image) for image in collected.images]
    for i, (image, digest) in enumerate(zip(collected.images, digests, strict=True)):
        iid = image_id(i)
        path, label = images_dir / f"{iid}.png", labels_dir / f"{iid}.png"
        on_disk = _file_digest(path) if path.exists() else previous.get(iid)
        if path.exists() and on_disk == digest:
            continue
        if label.exists() and on_disk != digest:
            report.moved_aside.append((f"labels/{iid}.png", _move_aside(folder, label, on_disk, path)))
        ok, encoded = cv2.imencode(".png", image[:, :, ::-1])
        if not ok:
            raise DataError(path, "could not encode the image as PNG")
        atomic_write_bytes(path, encoded.tobytes())
        report.written.append(f"images/{iid}.png")
    # Images (and their labels) of an earlier, larger collected set.
    for path in sorted(images_dir.glob("*.png")):
        if _ID.match(path.stem) and path.stem == image_id(int(path.stem)) and int(path.stem) >= len(collected):
            label = labels_dir / path.name
            if label.exists():
                report.moved_aside.append((f"labels/{path.name}", _move_aside(folder, label, _file_digest(path), path)))
            else:
                (folder / "stale").mkdir(exist_ok=True)
                shutil.move(str(path), str(folder / "stale" / f"{path.stem}_image.png"))
    known = {f"{sub}/{image_id(i)}.png" for sub in ("images", "labels") for i in range(len(collected))}
    report.unexpected = [
        *_unexpected_files(folder, "images", len(collected), known),
        *_unexpected_files(folder, "labels", len(collected), known),
    ]
    h, w = collected.image_size
    if requested is not None:
        (folder / "requested").mkdir(exist_ok=True)
        for i, mask in enumerate(requested):
            ok, encoded = cv2.imencode(".png", np.where(mask, 255, 0).astype(np.uint8))
            if not ok:
                raise DataError(folder / "requested", "could not encode a request mask as PNG")
            atomic_write_bytes(folder / "requested" / f"{image_id(i)}.png", encoded.tobytes())
    write_json(
        folder / "manifest.json",
        {
            "images": [
                {
                    "id": image_id(i),
                    "image": f"images/{image_id(i)}.png",
                    "label": f"labels/{image_id(i)}.png",
                    "pose": r.get("pose"),
                    "sha256": digests[i],
                    **({"requested": f"requested/{image_id(i)}.png"} if requested is not None else {}),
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
                + (
                    " Only the pixels marked white in requested/ (same file name) are used: label at least those."
                    if requested is not None
                    else ""
                )
                + " A label belongs to the exact pixels of its image (sha256 here): if the mission's images"
                " change, labels of changed images are moved to stale/ and the images re-exported."
            ),
        },
    )
    for label, target in report.moved_aside:
        logger.warning(
            "%s: %s changed since it was labelled (the mission's image of this id is different now or "
            "gone); the label was moved to %s and the mission's image exported: label it again",
            folder / label,
            label.replace("labels/", "images/"),
            folder / target,
        )
    for name in report.unexpected:
        logger.warning("%s: file does not belong to any image of the mission: %s", folder, name)
    return report


def _check_images(collected: ImageSet, folder: Path) -> None:
    """Refuse labels whose image is not the mission's image: manifest hashes and exported files."""
    manifest = read_json(folder / "manifest.json")
    recorded = {e.get("id"): e.get("sha256") for e in manifest.get("images", []) if isinstance(e, dict)}
    for i, image in enumerate(collected.images):
        iid = image_id(i)
        label = folder / "labels" / f"{iid}.png"
        digest = image_digest(image)
        image_path = folder / "images" / f"{iid}.png"
        if recorded.get(iid) is None:
            problem = "the manifest records no image hash for it (exported by an older version)"
        elif recorded[iid] != digest:
            problem = f"images/{iid}.png changed since it was labelled (the manifest's image is not the mission's)"
        elif not image_path.exists():
            problem = f"its image images/{iid}.png is gone"
        elif _file_digest(image_path) != digest:
            problem = f"images/{iid}.png changed since it was labelled (the file's pixels differ from the manifest's)"
        else:
            continue
        raise DataError(
            label,
            f"label refused: {problem}, so it may belong to another image. Run the label stage again "
            "(dvc repro): it re-exports the mission's images and moves labels of changed images to "
            f"{folder / 'stale'}; then label the re-exported images",
        )


def import_labels(collected: ImageSet, folder: Path, classes: ClassSet, label_format: str) -> ImageSet:
    """Read and validate every label file; raise :class:`LabelsMissing` listing absent ones.

    Each label must belong to the exported image of its id whose pixels equal the mission's image
    (checked through the manifest's SHA-256 and the file on disk); otherwise :class:`DataError`.
    """
    h, w = collected.image_size
    count = len(collected)
    missing = [
        f"labels/{image_id(i)}.png" for i in range(count) if not (folder / "labels" / f"{image_id(i)}.png").exists()
    ]
    known = {f"labels/{image_id(i)}.png" for i in range(count)}
    unexpected = _unexpected_files(folder, "labels", count, known)
    if missing:
        shown = ", ".join(missing[:12]) + (f" and {len(missing) - 12} more" if len(missing) > 12 else "")
        stale = [m for m in missing if any((folder / "stale").glob(f"{Path(m).stem}_*.png"))]
        notes = ""
        if stale:
            notes += (
                f" {len(stale)} of them have an older label in {folder / 'stale'}, moved aside because the "
                "mission's image under that id changed since it was labelled (reuse it only if it fits the new image)."
            )
        if unexpected:
            notes += " Files that belong to no image: " + ", ".join(unexpected) + "."
        raise LabelsMissing(
            f"{len(missing)} of {count} label files missing in {folder}: {shown}. "
            f"Label the images in {folder / 'images'} (see {folder / 'manifest.json'}), "
            f"then run the stage again (dvc repro).{notes}"
        )
    for name in unexpected:
        logger.warning("%s: file does not belong to any image of the mission: %s", folder, name)
    _check_images(collected, folder)
    if label_format == "colour":
        decoder = ColourEncoding(classes.colours, ignore_colours=((0, 0, 0),))
    else:
        decoder = IndexEncoding(classes.num_classes, ignore_values=(classes.ignore_index,))
    labels = np.zeros((count, h, w), np.uint8)
    for i in range(count):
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

"""Human labelling through Label Studio: export a mission as a Label Studio project, import its JSON export.

Folder layout (one per mission), ``<labelling.folder>/mission_03/``::

    images/000.png ...     the collected images (RGB), for reference
    label_config.xml       the labelling interface: a brush per class (our names and colours) and the
                           ``requested`` layer
    tasks.json             Label Studio's import format: one task per image, the image embedded as a PNG
                           data URI, its id and the SHA-256 of its pixels; pre-annotations when given
    export.json            put Label Studio's export here (Export > JSON), then run the stage again

Every task is tied to its image: ``data.ippal_id`` (``000``...) and ``data.ippal_sha256``
(:func:`ippal.labelling.human.image_digest`). Import refuses a task whose digest, or embedded image,
is not the mission's image of that id (the mission was flown again since the export).

Pre-annotations (Label Studio "predictions", model version ``ippal``):

* ``predictions`` ``(N, H, W)`` uint8 class indices: one brush region per predicted class, control
  ``label``; a labeller corrects them instead of painting from scratch. With ``requested`` given, only
  the requested pixels are pre-annotated, so that accepting a pre-annotation never turns the network's
  guesses for unrequested pixels into human labels.
* ``requested`` ``(N, H, W)`` bool (the pixels a sparse annotator asks for; ``None``: the whole image):
  one brush region of the label ``requested`` of its own control ``requested`` (drawn in magenta), so
  the labeller sees where to label. Import ignores this layer.

Import (:func:`import_labels`) reads every task's brush regions of the control ``label``: pixels of one
class get its index, unpainted pixels the ignore index ("do not know"), pixels painted with two
different classes the ignore index too (with a warning naming the task). Validated: the file is
Label Studio's JSON export, each of the mission's images has exactly one task, tasks belong to the
mission's images, the label names are the class set's, the masks have the image's size.
Nothing is written; the caller saves the returned set.
"""

from __future__ import annotations

import base64
import json
import logging
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.errors import DataError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import read_json
from ippal.labelling.brush_rle import mask_to_rle, rle_to_mask
from ippal.labelling.human import LabelsMissing, image_digest, image_id
from ippal.world.classes import ClassSet

logger = logging.getLogger(__name__)

IMAGE = "image"
"""Name of the ``Image`` tag (``to_name`` of every result); the task's image is ``data.image``."""
LABEL = "label"
"""Name of the ``BrushLabels`` control with one label per class."""
REQUESTED = "requested"
"""Name of the ``BrushLabels`` control (and its one label) marking the requested pixels."""
REQUESTED_COLOUR = "#ff00ff"
MODEL_VERSION = "ippal"
"""``model_version`` of the pre-annotations."""
TASKS = "tasks.json"
CONFIG = "label_config.xml"
EXPORT = "export.json"


def _hex(colour: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*colour)


def label_config(classes: ClassSet) -> str:
    """The labelling interface (XML): the image, a brush label per class, the ``requested`` layer."""
    view = ET.Element("View")
    ET.SubElement(view, "Image", name=IMAGE, value=f"${IMAGE}", zoom="true", zoomControl="true")
    ET.SubElement(view, "Header", value="Paint each pixel you know in its class (unpainted: do not know)")
    brush = ET.SubElement(view, "BrushLabels", name=LABEL, toName=IMAGE)
    for name, colour in zip(classes.names, classes.colours, strict=True):
        ET.SubElement(brush, "Label", value=name, background=_hex(colour))
    ET.SubElement(view, "Header", value="Pixels requested by the annotator (not read on import)")
    marker = ET.SubElement(view, "BrushLabels", name=REQUESTED, toName=IMAGE)
    ET.SubElement(marker, "Label", value=REQUESTED, background=REQUESTED_COLOUR)
    ET.indent(view)
    return ET.tostring(view, encoding="unicode") + "\n"


def _png(image: np.ndarray, where: object) -> bytes:
    ok, encoded = cv2.imencode(".png", np.ascontiguousarray(image[:, :, ::-1]))
    if not ok:
        raise DataError(where, "could not encode the image as PNG")
    return encoded.tobytes()


def brush_region(region_id: str, control: str, label: str, mask: np.ndarray) -> dict[str, Any]:
    """One Label Studio brush result: ``mask`` ``(H, W)`` bool painted with ``label`` of ``control``."""
    h, w = mask.shape
    return {
        "id": region_id,
        "from_name": control,
        "to_name": IMAGE,
        "type": "brushlabels",
        "original_width": w,
        "original_height": h,
        "image_rotation": 0,
        "value": {"format": "rle", "rle": mask_to_rle(mask), "brushlabels": [label]},
    }


def _check_array(name: str, array: np.ndarray | None, shape: tuple[int, ...], dtype: type) -> None:
    if array is not None and (array.shape != shape or array.dtype != dtype):
        raise ValueError(f"{name} must be {shape} {np.dtype(dtype)}, got {array.shape} {array.dtype}")


def export(
    collected: ImageSet,
    folder: Path,
    classes: ClassSet,
    predictions: np.ndarray | None = None,
    requested: np.ndarray | None = None,
) -> Path:
    """Write the Label Studio project folder of one mission; the path of ``tasks.json``.

    ``predictions``: ``(N, H, W)`` uint8 predicted class indices (pre-annotations), or None.
    ``requested``: ``(N, H, W)`` bool pixels to label, or None (the whole image). Every file is
    written atomically; an ``export.json`` already in the folder is left alone (import checks it).
    """
    n, (h, w) = len(collected), collected.image_size
    _check_array("predictions", predictions, (n, h, w), np.uint8)
    _check_array("requested", requested, (n, h, w), np.bool_)
    tasks = []
    for i, image in enumerate(collected.images):
        iid = image_id(i)
        png = _png(image, folder / "images" / f"{iid}.png")
        atomic_write_bytes(folder / "images" / f"{iid}.png", png)
        task: dict[str, Any] = {
            "data": {
                IMAGE: "data:image/png;base64," + base64.b64encode(png).decode("ascii"),
                "ippal_id": iid,
                "ippal_sha256": image_digest(image),
                "ippal_file": f"images/{iid}.png",
            }
        }
        result = []
        if predictions is not None:
            shown = predictions[i] if requested is None else np.where(requested[i], predictions[i], 255)
            for k, name in enumerate(classes.names):
                if (mask := shown == k).any():
                    result.append(brush_region(f"{iid}-class{k}", LABEL, name, mask))
        if requested is not None and requested[i].any():
            result.append(brush_region(f"{iid}-requested", REQUESTED, REQUESTED, requested[i]))
        if result:
            task["predictions"] = [{"model_version": MODEL_VERSION, "result": result}]
        tasks.append(task)
    atomic_write_text(folder / CONFIG, label_config(classes))
    path = folder / TASKS
    atomic_write_text(path, json.dumps(tasks, sort_keys=True, separators=(",", ":")) + "\n")
    logger.info(
        "%s: %d Label Studio tasks written (%s; pre-annotations: %s, requested pixels: %s)",
        path,
        n,
        folder / CONFIG,
        "predicted classes" if predictions is not None else "none",
        "marked" if requested is not None else "the whole image",
    )
    return path


def instructions(folder: Path) -> str:
    """What a labeller does next (appears in the stage's message while ``export.json`` is missing)."""
    return (
        f"In Label Studio, create a project with the labelling interface {folder / CONFIG} and import "
        f"{folder / TASKS} (or: python -m ippal.labelling.labelstudio_api upload {folder} --url URL "
        "--token TOKEN); label every task; export it as JSON into "
        f"{folder / EXPORT} (or: python -m ippal.labelling.labelstudio_api download {folder} ...); "
        "then run the stage again (dvc repro). See docs/labelling.md#label-studio"
    )


def _task_name(index: int, task: dict) -> str:
    data = task.get("data") if isinstance(task.get("data"), dict) else {}
    return f"task {task.get('id', f'#{index}')} (image {data.get('ippal_id', '?')})"


def _choose_annotation(task: dict, name: str, path: Path) -> dict | None:
    """The task's annotation to use: ground truth first, then the latest; None if it has none."""
    annotations = task.get("annotations")
    if not isinstance(annotations, list):
        raise DataError(path, f"{name} has no 'annotations' list: expected Label Studio's JSON export (not JSON-MIN)")
    done = [a for a in annotations if isinstance(a, dict) and not a.get("was_cancelled")]
    if not done:
        return None
    done.sort(key=lambda a: (bool(a.get("ground_truth")), str(a.get("updated_at") or ""), a.get("id") or 0))
    if len(done) > 1:
        logger.info("%s: %s has %d annotations; using annotation %s", path, name, len(done), done[-1].get("id"))
    return done[-1]


def _decode_annotation(
    annotation: dict, name: str, path: Path, classes: ClassSet, size: tuple[int, int]
) -> tuple[np.ndarray, int]:
    """Labels ``(H, W)`` uint8 of one annotation, and the number of pixels painted with two classes."""
    h, w = size
    where = f"{path}: {name}, annotation {annotation.get('id', '?')}"
    results = annotation.get("result")
    if not isinstance(results, list):
        raise DataError(path, f"{name}, annotation {annotation.get('id', '?')}: 'result' is not a list")
    painted = np.zeros((classes.num_classes, h, w), bool)
    for r, result in enumerate(results):
        if not isinstance(result, dict):
            raise DataError(where, f"result {r} is not an object")
        control, kind = result.get("from_name"), result.get("type")
        if control == REQUESTED:
            continue
        if control != LABEL or kind != "brushlabels":
            raise DataError(
                where,
                f"result {r} is a {kind!r} of control {control!r}; expected brush labels of control {LABEL!r} "
                f"(the labelling interface of {path.parent / CONFIG})",
            )
        if (result.get("original_width"), result.get("original_height")) != (w, h):
            raise DataError(
                where,
                f"result {r} was drawn on a {result.get('original_width')}x{result.get('original_height')} px "
                f"image but the mission's image is {w}x{h} px",
            )
        value = result.get("value") if isinstance(result.get("value"), dict) else {}
        labels = value.get("brushlabels")
        if value.get("format") != "rle" or "rle" not in value:
            raise DataError(where, f'result {r}: expected a brush mask with "format": "rle"')
        if not isinstance(labels, list) or len(labels) != 1:
            raise DataError(where, f"result {r}: expected exactly one label name in 'brushlabels', got {labels!r}")
        if labels[0] not in classes.names:
            raise DataError(
                where, f"result {r}: unknown label {labels[0]!r}; the classes are {', '.join(classes.names)}"
            )
        painted[classes.names.index(labels[0])] |= rle_to_mask(value["rle"], h, w, f"{where}, result {r}")
    count = painted.sum(axis=0)
    labels = np.full((h, w), classes.ignore_index, np.uint8)
    single = count == 1
    labels[single] = np.argmax(painted, axis=0)[single].astype(np.uint8)
    return labels, int((count > 1).sum())


def _check_image(task: dict, name: str, path: Path, image: np.ndarray) -> None:
    """Refuse a task whose recorded digest or embedded image is not the mission's image."""
    data = task["data"]
    digest = image_digest(image)
    problem = None
    if data.get("ippal_sha256") != digest:
        problem = "its image's SHA-256 is not the mission's image of this id"
    elif isinstance(src := data.get(IMAGE), str) and src.startswith("data:image/"):
        try:
            raw = base64.b64decode(src.split(",", 1)[1], validate=True)
            decoded = cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)
        except (ValueError, IndexError, cv2.error):
            decoded = None
        if decoded is None or image_digest(np.ascontiguousarray(decoded[:, :, ::-1])) != digest:
            problem = "the image embedded in the task is not the mission's image of this id"
    if problem:
        raise DataError(
            path,
            f"{name}: label refused: {problem}, so the labels may belong to another image (the mission was "
            f"flown again since the export?). Import the new {path.parent / TASKS} into a new Label Studio "
            "project, label it and export it again",
        )


def import_labels(collected: ImageSet, folder: Path, classes: ClassSet, export_file: str = EXPORT) -> ImageSet:
    """The collected images labelled from Label Studio's JSON export ``folder/export_file``.

    Raises :class:`~ippal.labelling.human.LabelsMissing` while the export is absent or some images have
    no (submitted, not skipped) annotation, and :class:`~ippal.core.errors.DataError` naming the file,
    the task and what was expected for anything else wrong. Labels are ``(N, H, W)`` uint8 with the
    class set's ignore index where nobody painted.
    """
    path = folder / export_file
    count, size = len(collected), collected.image_size
    if count == 0:  # nothing was collected: nothing to label
        return ImageSet(collected.images, np.zeros((0, *size), np.uint8), [], dict(collected.meta))
    if not path.exists():
        raise LabelsMissing(f"{path} not found: no Label Studio export yet. {instructions(folder)}")
    tasks = read_json(path)
    if not isinstance(tasks, list):
        raise DataError(path, "expected Label Studio's JSON export: a list of tasks")
    ids = {image_id(i): i for i in range(count)}
    by_image: dict[int, tuple[str, dict]] = {}
    for t, task in enumerate(tasks):
        if not isinstance(task, dict) or not isinstance(task.get("data"), dict):
            raise DataError(path, f"task #{t} is not an object with 'data': expected Label Studio's JSON export")
        name = _task_name(t, task)
        iid = task["data"].get("ippal_id")
        if iid not in ids:
            raise DataError(
                path,
                f"{name}: no image of this mission has the id {iid!r} (expected ids "
                f"{image_id(0)}..{image_id(count - 1)} from {folder / TASKS})",
            )
        if ids[iid] in by_image:
            raise DataError(
                path,
                f"{name}: image {iid} has a second task ({by_image[ids[iid]][0]}): import "
                f"{folder / TASKS} into one project once",
            )
        _check_image(task, name, path, collected.images[ids[iid]])
        by_image[ids[iid]] = (name, task)
    absent = [image_id(i) for i in range(count) if i not in by_image]
    if absent:
        raise DataError(
            path,
            f"{len(absent)} of {count} images have no task: {', '.join(absent[:12])}"
            f"{' ...' if len(absent) > 12 else ''}; expected one task per image of {folder / TASKS} "
            "(export the whole project)",
        )
    labels = np.zeros((count, *size), np.uint8)
    records = []
    unlabelled = []
    for i in range(count):
        name, task = by_image[i]
        annotation = _choose_annotation(task, name, path)
        if annotation is None:
            unlabelled.append(name)
            continue
        labels[i], overlap = _decode_annotation(annotation, name, path, classes, size)
        if overlap:
            logger.warning(
                "%s: %s: %d px are painted with two or more classes; they are kept as 'do not know'",
                path,
                name,
                overlap,
            )
        if (labels[i] == classes.ignore_index).all():
            logger.warning("%s: %s: the annotation labels no pixel (all 'do not know')", path, name)
        records.append(
            {
                **collected.records[i],
                "labelled_by": "human",
                "labelstudio": {"task": task.get("id"), "annotation": annotation.get("id")},
            }
        )
    if unlabelled:
        shown = ", ".join(unlabelled[:12]) + (f" and {len(unlabelled) - 12} more" if len(unlabelled) > 12 else "")
        raise LabelsMissing(
            f"{path}: {len(unlabelled)} of {count} tasks have no submitted annotation: {shown}. Label them "
            f"(skipped tasks count as unlabelled), export the project as JSON into {path} again and run the "
            "stage again (dvc repro)"
        )
    return ImageSet(collected.images, labels, records, dict(collected.meta))

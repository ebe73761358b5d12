"""World pictures: downscaled orthomosaic and labels side by side, with a colour legend.

Drawn with OpenCV only (no plotting library at import time), so stages that make pictures stay fast.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import cv2
import numpy as np

from ippal.core.atomic import atomic_write_bytes
from ippal.world.classes import default_palette
from ippal.world.world import World

_FONT = cv2.FONT_HERSHEY_SIMPLEX


def downscale(image: np.ndarray, max_side: int, nearest: bool = False) -> np.ndarray:
    """Shrink so that the longer side is at most ``max_side`` (area, or nearest for label colours)."""
    h, w = image.shape[:2]
    factor = min(1.0, max_side / max(h, w))
    if factor >= 1.0:
        return image
    size = (max(1, round(w * factor)), max(1, round(h * factor)))
    return cv2.resize(image, size, interpolation=cv2.INTER_NEAREST if nearest else cv2.INTER_AREA)


def legend(names: Sequence[str], colours: Sequence[Sequence[int]], width: int, title: str | None = None) -> np.ndarray:
    """An RGB strip ``(h, width, 3)`` with one coloured box and name per entry, wrapped into rows."""
    box, pad, scale = 14, 8, 0.45
    entries = [(str(n), tuple(int(c) for c in col)) for n, col in zip(names, colours, strict=True)]
    widths = [box + 6 + cv2.getTextSize(n, _FONT, scale, 1)[0][0] + 2 * pad for n, _ in entries]
    rows: list[list[int]] = [[]]
    used = pad
    for i, w in enumerate(widths):
        if rows[-1] and used + w > width:
            rows.append([])
            used = pad
        rows[-1].append(i)
        used += w
    top = 22 if title else 0
    strip = np.full((top + len(rows) * (box + pad) + pad, width, 3), 255, np.uint8)
    if title:
        cv2.putText(strip, title, (pad, 16), _FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    for r, row in enumerate(rows):
        x = pad
        y = top + pad + r * (box + pad)
        for i in row:
            name, colour = entries[i]
            cv2.rectangle(strip, (x, y), (x + box, y + box), colour, -1)
            cv2.rectangle(strip, (x, y), (x + box, y + box), (0, 0, 0), 1)
            cv2.putText(strip, name, (x + box + 6, y + box - 2), _FONT, scale, (0, 0, 0), 1, cv2.LINE_AA)
            x += widths[i]
    return strip


def titled(image: np.ndarray, title: str) -> np.ndarray:
    bar = np.full((24, image.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, title, (6, 17), _FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([bar, image], axis=0)


def hstack(images: Sequence[np.ndarray], gap: int = 6) -> np.ndarray:
    h = max(im.shape[0] for im in images)
    parts = []
    for k, im in enumerate(images):
        if im.shape[0] < h:
            im = np.concatenate([im, np.full((h - im.shape[0], im.shape[1], 3), 255, np.uint8)])
        parts.append(im)
        if k < len(images) - 1:
            parts.append(np.full((h, gap, 3), 255, np.uint8))
    return np.concatenate(parts, axis=1)


def pad_to_width(image: np.ndarray, width: int) -> np.ndarray:
    """Pad an RGB image on the right with white to ``width`` pixels (or crop it to that width)."""
    if image.shape[1] >= width:
        return image[:, :width]
    pad = np.full((image.shape[0], width - image.shape[1], 3), 255, np.uint8)
    return np.concatenate([image, pad], axis=1)


def world_picture(world: World, max_side: int = 700) -> np.ndarray:
    """RGB picture: orthomosaic | labels (| districts), titled, with legends below."""
    w_m, h_m = world.size_m
    panels = [
        titled(downscale(world.image, max_side), f"{world.name}: {w_m:.0f} x {h_m:.0f} m, {world.gsd_m:g} m/px"),
        titled(downscale(world.classes.colourise(world.labels), max_side, nearest=True), "labels"),
    ]
    legends = [
        legend([*world.classes.names, "ignore"], [*world.classes.colours, (0, 0, 0)], 2 * panels[0].shape[1], "classes")
    ]
    if world.regions is not None and world.region_names:
        palette = default_palette(len(world.region_names))
        lut = np.zeros((256, 3), np.uint8)
        lut[: len(palette)] = palette
        panels.append(titled(downscale(lut[world.regions], max_side, nearest=True), "districts"))
        present = [i for i in np.unique(world.regions).tolist() if i < len(world.region_names)]
        legends.append(
            legend(
                [world.region_names[i] for i in present],
                [palette[i] for i in present],
                panels[-1].shape[1],
                "districts",
            )
        )
    picture = hstack(panels)
    return np.concatenate([picture, pad_to_width(hstack(legends), picture.shape[1])], axis=0)


def write_png(path: str | os.PathLike[str], rgb: np.ndarray) -> None:
    """Write an RGB image as PNG, atomically and deterministically."""
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    atomic_write_bytes(path, buffer.tobytes())


def image_grid(
    images: np.ndarray, labels: np.ndarray | None, colourise, columns: int = 8, scale: int = 2
) -> np.ndarray:
    """A contact sheet of image tiles (and their label colours below each row)."""
    n = len(images)
    if n == 0:
        return np.full((16, 16, 3), 255, np.uint8)
    h, w = images.shape[1:3]
    rows = []
    for start in range(0, n, columns):
        chunk = list(images[start : start + columns])
        chunk += [np.full((h, w, 3), 255, np.uint8)] * (columns - len(chunk))
        rows.append(np.concatenate(chunk, axis=1))
        if labels is not None:
            lab = [colourise(x) for x in labels[start : start + columns]]
            lab += [np.full((h, w, 3), 255, np.uint8)] * (columns - len(lab))
            rows.append(np.concatenate(lab, axis=1))
    sheet = np.concatenate(rows, axis=0)
    return cv2.resize(sheet, (sheet.shape[1] * scale, sheet.shape[0] * scale), interpolation=cv2.INTER_NEAREST)

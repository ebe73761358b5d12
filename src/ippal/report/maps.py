"""Pictures of missions: the flown path over the orthomosaic, and every map layer."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from ippal.mapping.terrain import TerrainMap
from ippal.report.pictures import downscale, hstack, legend, pad_to_width, titled
from ippal.world.classes import ClassSet
from ippal.world.world import World

UNOBSERVED = np.array([200, 200, 200], np.uint8)


def heatmap(values: np.ndarray, observed: np.ndarray | None = None, vmax: float | None = None) -> np.ndarray:
    """RGB heat map (viridis) of a 2-D layer; cells not ``observed`` in light grey."""
    v = values.astype(np.float32)
    if vmax is None:
        finite = v[observed] if observed is not None and observed.any() else v
        vmax = float(np.percentile(finite, 99)) if finite.size else 1.0
    scaled = np.clip(v / max(vmax, 1e-12), 0, 1)
    rgb = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[:, :, ::-1].copy()
    if observed is not None:
        rgb[~observed] = UNOBSERVED
    return rgb


def _scale_bar(image: np.ndarray, label: str) -> np.ndarray:
    bar = np.full((18, image.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, label, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    return np.concatenate([image, bar])


def path_picture(
    world: World,
    poses: np.ndarray,
    footprint_m: tuple[float, float],
    earlier_poses: np.ndarray | None = None,
    title: str = "path",
    max_side: int = 800,
) -> np.ndarray:
    """The orthomosaic with earlier training footprints (shaded), this mission's path and footprints."""
    base = downscale(world.image, max_side).copy()
    scale = base.shape[1] / world.size_m[0]  # pixels per metre in the picture
    fw, fh = footprint_m[0] * scale / 2, footprint_m[1] * scale / 2

    def box(p):
        x, y = p[0] * scale, p[1] * scale
        return (round(x - fw), round(y - fh)), (round(x + fw), round(y + fh))

    if earlier_poses is not None and len(earlier_poses):
        shade = base.copy()
        for p in earlier_poses:
            cv2.rectangle(shade, *box(p), (40, 40, 40), -1)
        base = cv2.addWeighted(base, 0.55, shade, 0.45, 0)
    for p in poses:
        cv2.rectangle(base, *box(p), (255, 255, 255), 1)
    pts = np.round(np.asarray(poses)[:, :2] * scale).astype(np.int32)
    if len(pts) > 1:
        cv2.polylines(base, [pts.reshape(-1, 1, 2)], False, (255, 140, 0), 2, cv2.LINE_AA)
    if len(pts):
        cv2.circle(base, tuple(int(v) for v in pts[0]), 6, (0, 220, 0), -1)
        cv2.circle(base, tuple(int(v) for v in pts[-1]), 6, (230, 0, 0), -1)
    picture = titled(base, f"{title}: {len(poses)} images")
    keys = legend(
        ["path", "footprint", "start", "end", "earlier training images"],
        [(255, 140, 0), (255, 255, 255), (0, 220, 0), (230, 0, 0), (90, 90, 90)],
        picture.shape[1],
    )
    return np.concatenate([picture, keys])


def map_picture(
    tmap: TerrainMap, classes: ClassSet, title: str, max_side: int = 400, score_names: Sequence[str] | None = None
) -> np.ndarray:
    """Panels: semantic map (most probable class), each acquisition layer, hit map, training counts."""
    observed = tmap.hits > 0
    semantic = classes.colourise(tmap.semantics())
    semantic[~observed] = UNOBSERVED
    panels = [titled(downscale(semantic, max_side, nearest=True), "semantics (argmax)")]
    for name in score_names or sorted(tmap.means):
        layer = heatmap(tmap.means[name], observed)
        vmax = float(np.percentile(tmap.means[name][observed], 99)) if observed.any() else 0.0
        panels.append(
            _scale_bar(titled(downscale(layer, max_side, nearest=True), f"{name} (mean)"), f"0 .. {vmax:.3g}")
        )
    panels.append(
        _scale_bar(
            titled(downscale(heatmap(tmap.hits, observed), max_side, nearest=True), "hits H"),
            f"0 .. {int(tmap.hits.max(initial=0))}",
        )
    )
    counts = tmap.train_counts
    panels.append(
        _scale_bar(
            titled(downscale(heatmap(counts, counts > 0), max_side, nearest=True), "training counts T"),
            f"0 .. {int(counts.max(initial=0))}",
        )
    )
    picture = hstack(panels)
    header = titled(np.zeros((0, picture.shape[1], 3), np.uint8), title)
    keys = legend(
        [*classes.names, "unobserved"], [*classes.colours, tuple(int(v) for v in UNOBSERVED)], picture.shape[1]
    )
    return np.concatenate([header, picture, pad_to_width(keys, picture.shape[1])])

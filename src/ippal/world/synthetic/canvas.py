"""A drawing surface in metres: material ids, albedo colours and surface heights.

Painters place objects (roofs, trees, cars, stripes) with the methods below; the renderer later turns
the three layers into an RGB image with lighting, and the material layer into the label image.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from ippal.world.synthetic.materials import Material
from ippal.world.synthetic.styles import Style

_SHIFT = 3  # fixed-point bits for sub-pixel polygon coordinates
_SCALE = 1 << _SHIFT


class Canvas:
    """Layers ``material`` (H, W) uint8, ``albedo`` (H, W, 3) float32 and ``height`` (H, W) float32 (m).

    Coordinates passed to the drawing methods are metres in the canvas frame (x right, y down).
    """

    def __init__(
        self,
        height_px: int,
        width_px: int,
        gsd_m: float,
        style: Style,
        rng: np.random.Generator,
        ground: Material = Material.GRASS,
    ) -> None:
        self.gsd = float(gsd_m)
        self.style = style
        self.rng = rng
        self.tone = np.ones(3, np.float32)
        self.dryness = 0.0
        self.district: str | None = None
        self.material = np.full((height_px, width_px), int(ground), np.uint8)
        self.albedo = np.empty((height_px, width_px, 3), np.float32)
        self.albedo[:] = self.colour(ground, jitter=False)
        self.height = np.zeros((height_px, width_px), np.float32)

    @property
    def size_m(self) -> tuple[float, float]:
        return self.material.shape[1] * self.gsd, self.material.shape[0] * self.gsd

    # ----------------------------------------------------------------------------- colours
    def colour(self, material: Material, jitter: bool = True) -> np.ndarray:
        """Sample an RGB albedo for one object of ``material`` from the style's palette."""
        options = self.style.palette(material, self.district)
        weights = np.array([w for _, w in options], np.float64)
        choice = int(self.rng.choice(len(options), p=weights / weights.sum()))
        rgb = np.array(options[choice][0], np.float32)
        if (
            material
            in (
                Material.GRASS,
                Material.MEADOW,
                Material.CROP,
                Material.TREE_BROADLEAF,
                Material.TREE_CONIFER,
                Material.ROOF_GREEN,
            )
            and self.dryness > 0
        ):
            dry = np.array([150, 135, 90], np.float32)
            rgb = (1 - self.dryness) * rgb + self.dryness * dry
        if material != Material.CAR:
            rgb = rgb * self.tone
        if jitter:
            rgb = rgb + self.rng.normal(0.0, self.style.jitter, 3).astype(np.float32)
        return np.clip(rgb, 0, 255).astype(np.float32)

    # ----------------------------------------------------------------------------- geometry
    def _px(self, pts_m: np.ndarray) -> np.ndarray:
        return np.round(np.asarray(pts_m, np.float64) / self.gsd * _SCALE).astype(np.int32)

    def polygon(
        self,
        pts_m: Sequence[Sequence[float]] | np.ndarray,
        material: Material,
        colour: np.ndarray | None = None,
        height: float | None = None,
    ) -> None:
        """Fill a polygon given by its corners in metres."""
        pts = self._px(pts_m).reshape(-1, 1, 2)
        if colour is None:
            colour = self.colour(material)
        cv2.fillPoly(self.material, [pts], int(material), cv2.LINE_8, _SHIFT)
        cv2.fillPoly(self.albedo, [pts], tuple(float(c) for c in colour), cv2.LINE_8, _SHIFT)
        if height is not None:
            cv2.fillPoly(self.height, [pts], float(height), cv2.LINE_8, _SHIFT)

    def rect(
        self,
        cx: float,
        cy: float,
        length: float,
        width: float,
        angle: float,
        material: Material,
        colour: np.ndarray | None = None,
        height: float | None = None,
    ) -> None:
        """Fill a rectangle centred at (cx, cy), ``length`` along direction ``angle`` (radians)."""
        self.polygon(rect_corners(cx, cy, length, width, angle), material, colour, height)

    def line(
        self,
        pts_m: Sequence[Sequence[float]] | np.ndarray,
        width: float,
        material: Material,
        colour: np.ndarray | None = None,
        height: float | None = None,
    ) -> None:
        """Draw a polyline of ``width`` metres."""
        pts = self._px(pts_m).reshape(-1, 1, 2)
        thickness = max(1, round(width / self.gsd))
        if colour is None:
            colour = self.colour(material)
        cv2.polylines(self.material, [pts], False, int(material), thickness, cv2.LINE_8, _SHIFT)
        cv2.polylines(self.albedo, [pts], False, tuple(float(c) for c in colour), thickness, cv2.LINE_8, _SHIFT)
        if height is not None:
            cv2.polylines(self.height, [pts], False, float(height), thickness, cv2.LINE_8, _SHIFT)

    def _window(self, cx: float, cy: float, radius_m: float):
        """Pixel window around a point and the metre coordinates of its pixel centres."""
        h, w = self.material.shape
        r = radius_m / self.gsd
        x0, x1 = max(0, int(cx / self.gsd - r) - 1), min(w, int(cx / self.gsd + r) + 2)
        y0, y1 = max(0, int(cy / self.gsd - r) - 1), min(h, int(cy / self.gsd + r) + 2)
        if x0 >= x1 or y0 >= y1:
            return None
        xs = (np.arange(x0, x1, dtype=np.float32) + 0.5) * self.gsd - cx
        ys = (np.arange(y0, y1, dtype=np.float32) + 0.5) * self.gsd - cy
        return (slice(y0, y1), slice(x0, x1)), xs[None, :], ys[:, None]

    def gable_roof(
        self,
        cx: float,
        cy: float,
        length: float,
        width: float,
        angle: float,
        eave: float,
        ridge: float,
        material: Material,
        colour: np.ndarray | None = None,
    ) -> None:
        """A pitched roof: height rises linearly from the eaves to a ridge along the long axis."""
        win = self._window(cx, cy, 0.5 * math.hypot(length, width))
        if win is None:
            return
        sl, dx, dy = win
        ca, sa = math.cos(angle), math.sin(angle)
        u = dx * ca + dy * sa
        v = -dx * sa + dy * ca
        inside = (np.abs(u) <= length / 2) & (np.abs(v) <= width / 2)
        if not inside.any():
            return
        if colour is None:
            colour = self.colour(material)
        roof_h = eave + (ridge - eave) * (1.0 - np.abs(v) / (width / 2))
        self.material[sl][inside] = int(material)
        self.albedo[sl][inside] = colour
        self.height[sl][inside] = roof_h[inside]

    def tree(
        self, cx: float, cy: float, radius: float, height: float, material: Material, colour: np.ndarray | None = None
    ) -> None:
        """A tree crown: a dome of ``height`` metres with a slightly irregular outline."""
        win = self._window(cx, cy, radius * 1.2)
        if win is None:
            return
        sl, dx, dy = win
        lobes = self.rng.uniform(0, 2 * math.pi, 2)
        theta = np.arctan2(dy, dx)
        edge = radius * (1.0 + 0.12 * np.sin(3 * theta + lobes[0]) + 0.08 * np.sin(5 * theta + lobes[1]))
        d2 = dx * dx + dy * dy
        inside = d2 <= edge * edge
        if not inside.any():
            return
        if colour is None:
            colour = self.colour(material)
        dome = height * np.sqrt(np.clip(1.0 - d2 / (edge * edge), 0.0, 1.0)) ** 0.7
        region_h = self.height[sl]
        higher = inside & (dome >= region_h * 0.98)
        self.material[sl][higher] = int(material)
        self.albedo[sl][higher] = colour
        region_h[higher] = np.maximum(region_h[higher], dome[higher])

    def stripes(self, corners_m: np.ndarray, angle: float, period_m: float, amplitude: float) -> None:
        """Modulate the albedo inside a polygon with stripes across direction ``angle`` (field rows)."""
        mask = np.zeros(self.material.shape, np.uint8)
        cv2.fillPoly(mask, [self._px(corners_m).reshape(-1, 1, 2)], 1, cv2.LINE_8, _SHIFT)
        ys, xs = np.nonzero(mask)
        if len(xs) == 0:
            return
        u = ((xs + 0.5) * math.cos(angle) + (ys + 0.5) * math.sin(angle)) * self.gsd
        phase = float(self.rng.uniform(0, 2 * math.pi))
        factor = 1.0 + amplitude * np.sin(2 * math.pi * u / period_m + phase).astype(np.float32)
        self.albedo[ys, xs] *= factor[:, None]


def rect_corners(cx: float, cy: float, length: float, width: float, angle: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle with ``length`` along ``angle`` and ``width`` across it."""
    ca, sa = math.cos(angle), math.sin(angle)
    hl, hw = length / 2, width / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    rot = np.array([[ca, -sa], [sa, ca]])
    return local @ rot.T + np.array([cx, cy])

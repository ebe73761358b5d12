"""From material, albedo and height layers to an aerial RGB image.

Lighting is a Lambertian sun plus a bluish sky term; surfaces above the ground cast shadows along the
sun direction; each material gets its own texture grain; a smooth illumination field and a gradient
mimic exposure changes across the mosaic; optics blur and Gaussian sensor noise come last.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ippal.world.synthetic.materials import texture_luts
from ippal.world.synthetic.noise import value_noise
from ippal.world.synthetic.styles import Style


def sun_vector(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector toward the sun in (x right, y down, z up); azimuth clockwise from north (-y)."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)])


def cast_shadows(height: np.ndarray, gsd_m: float, azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Boolean (H, W): pixels that a taller surface hides from the sun.

    A pixel p is shadowed if for some distance t along the sun direction the surface at p + t rises
    above the sun ray through p: ``h(p + t) - t * tan(elevation) > h(p)``.
    """
    h, w = height.shape
    tan_el = math.tan(math.radians(elevation_deg))
    sun = sun_vector(azimuth_deg, elevation_deg)
    direction = sun[:2] / max(np.linalg.norm(sun[:2]), 1e-9)
    max_len_px = math.ceil(float(height.max()) / (tan_el * gsd_m)) if height.size else 0
    horizon = np.full((h, w), -np.inf, np.float32)
    for t in range(1, max_len_px + 1):
        dx, dy = round(t * direction[0]), round(t * direction[1])
        drop = t * gsd_m * tan_el
        src_y = slice(max(dy, 0), h + min(dy, 0))
        dst_y = slice(max(-dy, 0), h + min(-dy, 0))
        src_x = slice(max(dx, 0), w + min(dx, 0))
        dst_x = slice(max(-dx, 0), w + min(-dx, 0))
        np.maximum(horizon[dst_y, dst_x], height[src_y, src_x] - drop, out=horizon[dst_y, dst_x])
    return horizon > height + 0.25


def render(
    material: np.ndarray, albedo: np.ndarray, height: np.ndarray, gsd_m: float, style: Style, rng: np.random.Generator
) -> np.ndarray:
    """Render an ``(H, W, 3)`` uint8 RGB image from the layers of a painted world."""
    h, w = material.shape
    sun = sun_vector(style.sun_azimuth_deg, style.sun_elevation_deg)
    gy, gx = np.gradient(height.astype(np.float32), gsd_m)
    normal_z = 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)
    lambert = (-gx * sun[0] - gy * sun[1] + sun[2]) * normal_z / sun[2]
    lambert = np.clip(lambert, 0.0, 1.6)
    shadow = cast_shadows(height, gsd_m, style.sun_azimuth_deg, style.sun_elevation_deg).astype(np.float32)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 0.8)
    direct = lambert * (1.0 - shadow)
    ambient = np.asarray(style.ambient, np.float32)
    light = ambient[None, None, :] + (1.0 - ambient)[None, None, :] * direct[:, :, None]

    amp_lut, grain_lut = texture_luts()
    grains = [value_noise(rng, (h, w), cell, octaves=2) for cell in (1.5, 4.0, 12.0)]
    grain = grain_lut[material]
    texture = np.choose(grain, grains)
    texture *= amp_lut[material]
    chroma = value_noise(rng, (h, w), 6.0)[:, :, None] * np.array([0.015, -0.01, 0.012], np.float32)

    illumination = 1.0 + style.illumination_amplitude * value_noise(rng, (h, w), 300.0 / gsd_m)
    ramp_angle = float(rng.uniform(0, 2 * math.pi))
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = (xs / max(w, 1) - 0.5) * math.cos(ramp_angle) + (ys / max(h, 1) - 0.5) * math.sin(ramp_angle)
    illumination += 0.08 * ramp

    if style.cloud_cover > 0:
        clouds = value_noise(rng, (h, w), 140.0 / gsd_m, octaves=3)
        threshold = float(np.quantile(clouds[::8, ::8], 1.0 - style.cloud_cover))
        cover = 1.0 / (1.0 + np.exp(-(clouds - threshold) * 6.0))
        illumination *= 1.0 - style.cloud_darkening * cover

    rgb = albedo * light * (1.0 + texture)[:, :, None] * (1.0 + chroma) * illumination[:, :, None]
    rgb = cv2.GaussianBlur(rgb, (0, 0), 0.6)
    rgb += rng.normal(0.0, style.sensor_noise, rgb.shape).astype(np.float32)
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)

"""Random camera poses inside a region, for sampling training, validation and test images."""

from __future__ import annotations

import numpy as np

from ippal.core.errors import IppalError
from ippal.uav.camera import Camera


def sample_poses(
    camera: Camera, region_m: tuple[float, float, float, float], count: int, rng: np.random.Generator
) -> np.ndarray:
    """``count`` poses (N, 3) uniformly at random whose footprints lie inside ``region_m``.

    Args:
        region_m: (x_min, y_min, x_max, y_max) of the allowed ground area in metres.
    """
    fw, fh = camera.footprint_size_m()
    x0, y0, x1, y1 = region_m
    lo_x, hi_x = x0 + fw / 2, x1 - fw / 2
    lo_y, hi_y = y0 + fh / 2, y1 - fh / 2
    if hi_x < lo_x or hi_y < lo_y:
        raise IppalError(
            f"region {x1 - x0:.1f} x {y1 - y0:.1f} m is smaller than one camera footprint "
            f"({fw:.1f} x {fh:.1f} m); use a larger world or a lower altitude"
        )
    xs = rng.uniform(lo_x, hi_x, count)
    ys = rng.uniform(lo_y, hi_y, count)
    return np.stack([xs, ys, np.full(count, camera.config.altitude_m)], axis=1)

"""A nadir camera over a flat world: footprint geometry and image capture.

Conventions (used everywhere in ippal):

* A pose is ``(x, y, z)`` in metres: x along the world image's columns (right), y along its rows
  (down), origin at the top-left corner of the orthomosaic, z the altitude above ground.
* ``fov_deg`` are the camera's *full* field-of-view angles (horizontal, vertical). The footprint side
  is ``2 z tan(fov / 2)``. (The upstream research code used its "angle" as a half angle.)
* A footprint covers a fixed number of world pixels for a given altitude, ``round(side / gsd)``, so every
  captured image is resampled from an equally sized crop: no 400-vs-401 pixel jitter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ippal.config.schema import check
from ippal.core.errors import IppalError
from ippal.core.rect import Rect
from ippal.world.resample import resize_image, resize_labels
from ippal.world.world import World


class PoseOutOfBounds(IppalError):
    """A camera footprint leaves the world and the configured policy is ``reject``."""


@dataclass(frozen=True)
class CameraConfig:
    """Camera and altitude (config section ``uav.camera``)."""

    altitude_m: float = 16.0
    """Metres above ground (footprint 32 m with 90 degrees: 64 px at the world's 0.5 m/px)."""
    fov_deg: tuple[float, float] = (90.0, 90.0)
    """Full field-of-view angles (horizontal, vertical) in degrees."""
    resolution_px: tuple[int, int] = (64, 64)
    """Sensor width, height in pixels; multiples of 8."""
    out_of_bounds: Literal["clip", "reject"] = "clip"
    """clip: shift a pose whose footprint leaves the world inside; reject: error."""

    def __post_init__(self) -> None:
        check(self.altitude_m > 0, self, "altitude_m", "a positive altitude in metres")
        check(all(0 < a < 180 for a in self.fov_deg), self, "fov_deg", "two full angles in (0, 180) degrees")
        check(
            all(r >= 8 and r % 8 == 0 for r in self.resolution_px),
            self,
            "resolution_px",
            "[width, height] in pixels, each a multiple of 8 (the networks downsample by 8)",
        )


Footprint = Rect
"""An axis-aligned footprint in world pixels: columns [x0, x1), rows [y0, y1)."""


class Camera:
    """Footprints and captures of :class:`CameraConfig` over worlds of a given ground sample distance."""

    def __init__(self, config: CameraConfig) -> None:
        self.config = config

    @property
    def resolution(self) -> tuple[int, int]:
        """(width, height) of captured images in pixels."""
        return self.config.resolution_px

    def footprint_size_m(self, altitude_m: float | None = None) -> tuple[float, float]:
        """(width, height) of the ground area seen from ``altitude_m`` (default: the configured one)."""
        z = self.config.altitude_m if altitude_m is None else altitude_m
        fx, fy = (math.radians(a) for a in self.config.fov_deg)
        return 2 * z * math.tan(fx / 2), 2 * z * math.tan(fy / 2)

    def footprint_size_px(self, gsd_m: float, altitude_m: float | None = None) -> tuple[int, int]:
        w, h = self.footprint_size_m(altitude_m)
        return max(1, round(w / gsd_m)), max(1, round(h / gsd_m))

    def pose_bounds(
        self,
        world_size_m: tuple[float, float],
        altitude_m: float | None = None,
    ) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of poses whose footprint lies inside the world (metres)."""
        fw, fh = self.footprint_size_m(altitude_m)
        return fw / 2, fh / 2, world_size_m[0] - fw / 2, world_size_m[1] - fh / 2

    def check_fits(self, world: World) -> None:
        """Raise if one footprint is larger than the world."""
        fw, fh = self.footprint_size_px(world.gsd_m)
        ww, wh = world.size_px
        if fw > ww or fh > wh:
            raise IppalError(
                f"camera footprint {fw}x{fh} px ({self.footprint_size_m()[0]:.1f} m wide at altitude "
                f"{self.config.altitude_m} m) is larger than world '{world.name}' ({ww}x{wh} px at "
                f"{world.gsd_m} m/px); lower uav.camera.altitude_m or use a larger world"
            )

    def footprint(
        self,
        pose: np.ndarray | tuple[float, ...],
        gsd_m: float,
        world_size_px: tuple[int, int],
    ) -> tuple[Footprint, np.ndarray]:
        """Pixel footprint of ``pose`` and the pose actually imaged (clipped into bounds if allowed).

        Raises:
            PoseOutOfBounds: if the footprint leaves the world and ``out_of_bounds`` is ``reject``.
        """
        x, y, z = (float(v) for v in pose)
        fw, fh = self.footprint_size_px(gsd_m, z)
        ww, wh = world_size_px
        if fw > ww or fh > wh:
            raise PoseOutOfBounds(f"footprint {fw}x{fh} px at altitude {z} m exceeds the world ({ww}x{wh} px)")
        x0 = round(x / gsd_m - fw / 2)
        y0 = round(y / gsd_m - fh / 2)
        inside = x0 >= 0 and x0 + fw <= ww and y0 >= 0 and y0 + fh <= wh
        if not inside:
            if self.config.out_of_bounds == "reject":
                raise PoseOutOfBounds(
                    f"pose ({x:.2f}, {y:.2f}, {z:.2f}) m puts the footprint [{x0}, {x0 + fw}) x [{y0}, {y0 + fh}) "
                    f"px outside the world (0..{ww}, 0..{wh}); uav.camera.out_of_bounds is 'reject'"
                )
            x0 = min(max(x0, 0), ww - fw)
            y0 = min(max(y0, 0), wh - fh)
            x, y = (x0 + fw / 2) * gsd_m, (y0 + fh / 2) * gsd_m
        return Footprint(x0, y0, x0 + fw, y0 + fh), np.array([x, y, z])

    def capture(
        self,
        world: World,
        pose: np.ndarray | tuple[float, ...],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Image ``(h, w, 3)`` uint8, ground-truth labels ``(h, w)`` uint8 and the imaged pose.

        The crop is resampled to the sensor resolution with area interpolation (image) and
        nearest-neighbour (labels).
        """
        fp, used = self.footprint(pose, world.gsd_m, world.size_px)
        crop = world.image[fp.y0 : fp.y1, fp.x0 : fp.x1]
        labels = world.labels[fp.y0 : fp.y1, fp.x0 : fp.x1]
        size = self.config.resolution_px
        return resize_image(crop, size), resize_labels(labels, size), used

    def capture_many(self, world: World, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked captures at ``poses`` (N, 3): images (N, h, w, 3), labels (N, h, w), poses (N, 3)."""
        w, h = self.config.resolution_px
        images = np.zeros((len(poses), h, w, 3), np.uint8)
        labels = np.zeros((len(poses), h, w), np.uint8)
        used = np.zeros((len(poses), 3))
        for i, pose in enumerate(poses):
            images[i], labels[i], used[i] = self.capture(world, pose)
        return images, labels, used

"""Random surveys: images captured at random poses over regions of one or more worlds.

Used to cut the pre-training, validation and test sets. Images have the camera's resolution and are
captured exactly like mission images, so the network sees one kind of image everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.uav.camera import Camera
from ippal.uav.sampling import sample_poses
from ippal.world.world import World


@dataclass(frozen=True)
class Region:
    """A rectangle ``(x_min, y_min, x_max, y_max)`` in metres of ``world`` to sample poses in."""

    world: World
    bounds_m: tuple[float, float, float, float]

    def valid_area(self, camera: Camera) -> float:
        fw, fh = camera.footprint_size_m()
        x0, y0, x1, y1 = self.bounds_m
        return max(0.0, x1 - x0 - fw) * max(0.0, y1 - y0 - fh)


def split_region(world: World, fraction: float) -> tuple[Region, Region]:
    """Cut a world across its longer side: (first ``fraction``, the rest), non-overlapping."""
    w, h = world.size_m
    if w >= h:
        cut = w * fraction
        return Region(world, (0.0, 0.0, cut, h)), Region(world, (cut, 0.0, w, h))
    cut = h * fraction
    return Region(world, (0.0, 0.0, w, cut)), Region(world, (0.0, cut, w, h))


def checkerboard(
    world: World,
    block_m: float,
    fraction: float,
    rng: np.random.Generator,
) -> tuple[list[Region], list[Region]]:
    """Tile a world into square blocks and assign ``fraction`` of them (at random) to the first list.

    Both lists then spread over the whole world, so validation and test images see the same mix of
    terrain, yet no footprint straddles two blocks (footprints stay inside their block).
    """
    w, h = world.size_m
    nx, ny = max(1, round(w / block_m)), max(1, round(h / block_m))
    xs, ys = np.linspace(0.0, w, nx + 1), np.linspace(0.0, h, ny + 1)
    blocks = [
        Region(world, (float(xs[i]), float(ys[j]), float(xs[i + 1]), float(ys[j + 1])))
        for j in range(ny)
        for i in range(nx)
    ]
    order = rng.permutation(len(blocks))
    k = min(len(blocks) - 1, max(1, round(fraction * len(blocks))))
    first = sorted(order[:k].tolist())
    rest = sorted(order[k:].tolist())
    return [blocks[i] for i in first], [blocks[i] for i in rest]


def whole(world: World) -> Region:
    w, h = world.size_m
    return Region(world, (0.0, 0.0, w, h))


def allocate(weights: np.ndarray, total: int) -> np.ndarray:
    """Split ``total`` into integer counts proportional to ``weights`` (largest remainders)."""
    if total <= 0 or weights.sum() <= 0:
        return np.zeros(len(weights), np.int64)
    share = weights / weights.sum() * total
    counts = np.floor(share).astype(np.int64)
    rest = total - int(counts.sum())
    order = np.argsort(-(share - counts), kind="stable")
    counts[order[:rest]] += 1
    return counts


def survey(regions: list[Region], camera: Camera, count: int, rng: np.random.Generator, set_name: str) -> ImageSet:
    """Capture ``count`` images at uniformly random poses over ``regions`` (area-weighted)."""
    areas = np.array([r.valid_area(camera) for r in regions])
    if not np.any(areas > 0):
        fw, fh = camera.footprint_size_m()
        sizes = ", ".join(
            f"{r.world.name} {r.bounds_m[2] - r.bounds_m[0]:.0f}x{r.bounds_m[3] - r.bounds_m[1]:.0f} m"
            for r in regions[:4]
        )
        raise IppalError(
            f"set '{set_name}': no terrain larger than one camera footprint ({fw:.1f} x {fh:.1f} m) "
            f"to sample from ({sizes}); lower uav.camera.altitude_m or use larger worlds"
        )
    counts = allocate(areas, count)
    w, h = camera.resolution
    images = np.zeros((count, h, w, 3), np.uint8)
    labels = np.zeros((count, h, w), np.uint8)
    records: list[dict] = []
    k = 0
    for region, n in zip(regions, counts, strict=True):
        if n == 0:
            continue
        poses = sample_poses(camera, region.bounds_m, int(n), rng)
        imgs, labs, used = camera.capture_many(region.world, poses)
        images[k : k + n], labels[k : k + n] = imgs, labs
        records.extend({"pose": [round(float(v), 4) for v in p], "world": region.world.name} for p in used)
        k += int(n)
    return ImageSet(images, labels, records)

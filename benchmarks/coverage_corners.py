"""Which classes coverage would label from each start corner, on any world, from one coverage run.

Coverage's lawnmower does not depend on the network (``ippal.planning.coverage``): it is laid out evenly
between the world's bounds and starts at the corner nearest the UAV, so the same run from another corner
flies the mirror image of its path. From a finished coverage run that started at ``top_left`` this script
mirrors the poses of its labelled images to every corner and reads the run's world labels
(``data/world``) under the footprints: per corner, each class's share of the pixels under the union of
the footprints of the first mission's images and of all missions' images (ignore pixels left out).

Usage:
    python benchmarks/coverage_corners.py --run <coverage run> --json docs/benchmarks/coverage_corners/<world>.json
    python benchmarks/coverage_corners.py --json docs/benchmarks/coverage_corners/<world>.json   # the table only
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

logger = logging.getLogger("coverage_corners")

MIRRORS = {
    "top_left": (False, False),
    "top_right": (True, False),
    "bottom_right": (True, True),
    "bottom_left": (False, True),
}
"""Each start corner as the mirror of ``top_left`` in (x, y)."""


def coverage_run(run: Path):
    """The run's params, checked to be a coverage run from ``top_left`` (whose mirror images are the others)."""
    from omegaconf import OmegaConf

    if not (run / "params.yaml").is_file():
        raise SystemExit(f"{run / 'params.yaml'}: not found (--run must be a finished run's folder)")
    params = OmegaConf.load(run / "params.yaml")
    if params.planner.name != "coverage" or params.mission.start != "top_left":
        raise SystemExit(
            f"{run}: planner '{params.planner.name}' from '{params.mission.start}': --corners needs a coverage run "
            "from top_left (its path does not depend on the network, so the other corners are its mirror images)"
        )
    return params


def mirrored(poses: np.ndarray, size_m: tuple[float, float], corner: str) -> np.ndarray:
    """(N, 3) poses (x, y, z in metres) of a ``top_left`` run mirrored to ``corner`` in a world of ``size_m``."""
    flip_x, flip_y = MIRRORS[corner]
    out = np.array(poses, float)
    if flip_x:
        out[:, 0] = size_m[0] - out[:, 0]
    if flip_y:
        out[:, 1] = size_m[1] - out[:, 1]
    return out


def seen(poses: np.ndarray, camera, world) -> np.ndarray:
    """(H, W) bool: the world pixels under the union of the footprints of ``poses``."""
    mask = np.zeros(world.labels.shape, bool)
    for pose in poses:
        fp, _ = camera.footprint(pose, world.gsd_m, world.size_px)
        mask[fp.y0 : fp.y1, fp.x0 : fp.x1] = True
    return mask


def class_shares(labels: np.ndarray, names: list[str], ignore: int) -> dict[str, float]:
    """Each class's share of ``labels`` (ignore pixels left out); every class, 0 where absent."""
    known = labels[labels != ignore]
    counts = np.bincount(known.ravel(), minlength=len(names))[: len(names)]
    return {n: float(c / max(known.size, 1)) for n, c in zip(names, counts, strict=True)}


def measure(run: Path) -> dict[str, object]:
    """Per corner: class shares under the first mission's footprints and under all missions' (see above)."""
    from ippal.config.params import typed_section
    from ippal.core.imageset import ImageSet
    from ippal.pipeline.layout import Layout
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.world import World

    params = coverage_run(run)
    layout = Layout(run)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    world = World.load(layout.world)
    names, ignore = list(world.classes.names), int(world.classes.ignore_index)
    first = np.array(ImageSet.load(layout.labelled(0), require_labels=True).poses, float)
    every = np.array(ImageSet.load(layout.labelled(len(params.iterations) - 1), require_labels=True).poses, float)
    out: dict[str, object] = {
        "run": run.name,
        "dataset": str(params.dataset.name),
        "images": {"first_mission": len(first), "all": len(every)},
        "world": class_shares(world.labels, names, ignore),
    }
    for corner in MIRRORS:
        out[corner] = {
            name: class_shares(world.labels[seen(mirrored(poses, world.size_m, corner), camera, world)], names, ignore)
            for name, poses in (("first_mission", first), ("all", every))
        }
        logger.info(f"{corner}: done")
    return out


def table(result: dict) -> str:
    """Markdown: per corner, each class's share (%) under the first mission's and all missions' footprints."""
    names = list(result["world"])
    lines = [
        f"{result['dataset']}, from coverage run {result['run']} ({result['images']['first_mission']} images in "
        f"its first mission, {result['images']['all']} in all):",
        "",
        "| corner | footprints | " + " | ".join(names) + " |",
        "|---|---" + "|---" * len(names) + "|",
    ]
    for corner in MIRRORS:
        for part in ("first_mission", "all"):
            shares = result[corner][part]
            lines.append(
                f"| {corner} | {part.replace('_', ' ')} | " + " | ".join(f"{100 * shares[n]:.2f}" for n in names) + " |"
            )
    lines.append("| the world | | " + " | ".join(f"{100 * result['world'][n]:.2f}" for n in names) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, help="a finished coverage run from top_left (params.yaml, data/)")
    parser.add_argument("--json", type=Path, required=True, help="results file: written with --run, read without")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    if args.run is not None:
        from ippal.core.atomic import atomic_write_text

        args.json.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.json, json.dumps(measure(args.run.resolve()), indent=2) + "\n")
    elif not args.json.is_file():
        raise SystemExit(f"{args.json}: not found (measure it first with --run)")
    sys.stdout.write(table(json.loads(args.json.read_text())) + "\n")


if __name__ == "__main__":
    main()

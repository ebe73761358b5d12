"""Build worlds from the dataset config: generate synthetic ones, load, decode and stitch rasters."""

from __future__ import annotations

import glob
import os
from pathlib import Path

import numpy as np

from ippal.core.errors import DataError, IppalError
from ippal.world.classes import ClassSet
from ippal.world.config import (
    DatasetConfig,
    HoldoutSource,
    LabelEncodingConfig,
    RasterSource,
    StripHoldout,
    SyntheticSource,
    WorldSource,
)
from ippal.world.encoding import ColourEncoding, IndexEncoding
from ippal.world.imageio import read_raster, read_rgb, stitch_grid
from ippal.world.resample import scale_world_arrays
from ippal.world.world import World


def dataset_classes(cfg: DatasetConfig) -> ClassSet:
    colours = cfg.colours
    if colours is None and cfg.encoding.kind == "colour" and cfg.encoding.colours is not None:
        colours = cfg.encoding.colours
    return ClassSet.from_config(cfg.classes, colours, cfg.ignore_index)


def make_encoding(cfg: DatasetConfig) -> ColourEncoding | IndexEncoding:
    enc: LabelEncodingConfig = cfg.encoding
    if enc.kind == "colour":
        colours = enc.colours if enc.colours is not None else cfg.colours
        if colours is None or len(colours) != len(cfg.classes):
            raise IppalError(
                f"config key 'dataset.encoding.colours': the colour encoding needs one [r, g, b] per class "
                f"({len(cfg.classes)} classes), got {colours!r}"
            )
        return ColourEncoding(tuple(tuple(c) for c in colours), tuple(tuple(c) for c in enc.ignore_colours))
    return IndexEncoding(len(cfg.classes), dict(enc.index_map), tuple(enc.ignore_values))


def build_synthetic(source: SyntheticSource, dataset_seed: int, name: str) -> World:
    """Generate a synthetic source; its seed is ``1000 * dataset.seed + source.seed``."""
    from ippal.world.synthetic.generator import generate_world

    return generate_world(source.style, source.size_px, source.gsd_m, 1000 * dataset_seed + source.seed, name)


def _resolve(root: Path, spec: str | list[str], key: str) -> list[Path]:
    """Paths named by a config value: a path, a glob pattern (sorted matches) or a list of paths."""
    if isinstance(spec, list):
        return [p for item in spec for p in _resolve(root, item, key)]
    path = Path(os.path.expandvars(os.path.expanduser(spec)))
    if not path.is_absolute():
        path = root / path
    if any(ch in spec for ch in "*?["):
        matches = sorted(Path(p) for p in glob.glob(str(path)))
        if not matches:
            raise DataError(path, f"no file matches the pattern of config key '{key}'")
        return matches
    if not path.exists():
        raise DataError(path, f"file not found (config key '{key}')")
    return [path]


def load_raster_worlds(source: RasterSource, cfg: DatasetConfig, root: Path, name: str, key: str) -> list[World]:
    """Load the world(s) of a raster source: one stitched world with ``grid``, else one per file pair."""
    images = _resolve(root, source.image, f"{key}.image")
    labels = _resolve(root, source.labels, f"{key}.labels")
    if len(images) != len(labels):
        raise DataError(
            images[0].parent,
            f"{len(images)} images but {len(labels)} label masks match '{key}.image' and '{key}.labels'",
        )
    for image_path, label_path in zip(images, labels, strict=True):
        if _stem_key(image_path) != _stem_key(label_path):
            raise DataError(
                label_path,
                f"label mask does not pair with image {image_path.name} "
                f"(configs '{key}.image' and '{key}.labels' must list them in the same order)",
            )
    classes = dataset_classes(cfg)
    encoding = make_encoding(cfg)
    gsd = source.gsd_m / source.scale

    def load_pair(image_path: Path, label_path: Path) -> tuple[np.ndarray, np.ndarray]:
        rgb = read_rgb(image_path, source.value_range, source.bands)
        raw = read_raster(label_path)
        if raw.shape[:2] != rgb.shape[:2]:
            raise DataError(
                label_path,
                f"label mask is {raw.shape[1]}x{raw.shape[0]} px but image "
                f"{image_path.name} is {rgb.shape[1]}x{rgb.shape[0]} px",
            )
        return rgb, encoding.decode(raw, label_path)

    if source.grid is not None:
        rows, cols = source.grid
        if len(images) != rows * cols:
            raise DataError(
                images[0].parent,
                f"grid {rows}x{cols} needs {rows * cols} parts, found {len(images)} matching '{key}.image'",
            )
        pairs = [load_pair(i, lab) for i, lab in zip(images, labels, strict=True)]
        names = [[str(images[r * cols + c]) for c in range(cols)] for r in range(rows)]
        label_names = [[str(labels[r * cols + c]) for c in range(cols)] for r in range(rows)]
        image = stitch_grid([[pairs[r * cols + c][0] for c in range(cols)] for r in range(rows)], names)
        label = stitch_grid(
            [[pairs[r * cols + c][1][:, :, None] for c in range(cols)] for r in range(rows)], label_names
        )[:, :, 0]
        worlds = [(image, label, [str(p) for p in images])]
    else:
        worlds = []
        for image_path, label_path in zip(images, labels, strict=True):
            rgb, lab = load_pair(image_path, label_path)
            worlds.append((rgb, lab, [str(image_path)]))
    out = []
    for index, (image, label, files) in enumerate(worlds):
        if source.scale != 1.0:
            image, label = scale_world_arrays(image, label, source.scale)
        world_name = name if len(worlds) == 1 else f"{name}_{index:03d}"
        out.append(
            World(
                image,
                label,
                gsd,
                classes,
                world_name,
                meta={"source_files": [_display_path(f, root) for f in files], "scale": source.scale},
            )
        )
    return out


def _stem_key(path: Path) -> str:
    """A file's stem without common image/label suffixes, to check that images and masks pair up."""
    stem = path.stem.lower()
    for suffix in ("_rgb", "_label", "_labels", "_mask", "_anno", "_gt", "_ortho", "_irrg"):
        stem = stem.removesuffix(suffix)
    for prefix in ("rgb_", "anno_", "label_", "mask_"):
        stem = stem.removeprefix(prefix)
    return stem


def _display_path(path: str, root: Path) -> str:
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return Path(path).name


def build_source(source: WorldSource, cfg: DatasetConfig, root: Path, name: str, key: str) -> list[World]:
    if source.synthetic is not None:
        world = build_synthetic(source.synthetic, cfg.seed, name)
        return [world]
    assert source.raster is not None
    return load_raster_worlds(source.raster, cfg, root, name, key)


def split_strip(world: World, strip: StripHoldout) -> tuple[World, World]:
    """Cut ``strip.fraction`` of ``world`` off its ``strip.side``: (remaining flight world, holdout)."""
    w, h = world.size_px
    if strip.side in ("left", "right"):
        cut = round(w * strip.fraction)
        if strip.side == "right":
            return world.crop_px(0, 0, w - cut, h, world.name), world.crop_px(w - cut, 0, w, h, "holdout")
        return world.crop_px(cut, 0, w, h, world.name), world.crop_px(0, 0, cut, h, "holdout")
    cut = round(h * strip.fraction)
    if strip.side == "bottom":
        return world.crop_px(0, 0, w, h - cut, world.name), world.crop_px(0, h - cut, w, h, "holdout")
    return world.crop_px(0, cut, w, h, world.name), world.crop_px(0, 0, w, cut, "holdout")


def build_worlds(cfg: DatasetConfig, root: Path) -> tuple[World, World | None, list[World]]:
    """(flight world, holdout world or None, pre-training worlds) of a dataset config."""
    data_root = Path(os.path.expandvars(os.path.expanduser(cfg.root)))
    if not data_root.is_absolute():
        data_root = root / data_root
    uses_raster = any(s is not None and s.raster is not None for s in (cfg.world, cfg.pretrain, cfg.holdout))
    if uses_raster and not data_root.is_dir():
        raise DataError(
            data_root,
            f"dataset root folder not found (config key 'dataset.root'). The path is fixed in params.yaml "
            f"when composing: point dataset.root, or the environment variable conf/dataset/{cfg.name}.yaml "
            f"reads (IPPAL_REALDATA for the bundled real data), at the data and run "
            f"`ippal compose dataset={cfg.name}` again; setting the variable only for `dvc repro` has no effect",
        )
    worlds = build_source(cfg.world, cfg, data_root, "world", "dataset.world")
    if len(worlds) != 1:
        raise DataError(
            data_root,
            f"the flight world must be one raster (or a grid of parts), found "
            f"{len(worlds)} files; set dataset.world.raster.grid to stitch them",
        )
    flight = worlds[0]
    holdout: World | None = None
    if cfg.holdout is not None:
        hs: HoldoutSource = cfg.holdout
        if hs.strip is not None:
            flight, holdout = split_strip(flight, hs.strip)
        else:
            source = WorldSource(synthetic=hs.synthetic, raster=hs.raster)
            built = build_source(source, cfg, data_root, "holdout", "dataset.holdout")
            if len(built) != 1:
                raise DataError(data_root, "dataset.holdout must describe one world")
            holdout = built[0]
    # Synthetic pre-training worlds carry the Potsdam class set, whatever the target's classes are;
    # learning replaces the classifier head when they differ (as Cityscapes -> Potsdam in the paper).
    pretrain = build_source(cfg.pretrain, cfg, data_root, "pretrain", "dataset.pretrain")
    return flight, holdout, pretrain

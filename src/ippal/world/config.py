"""Dataset configuration (the ``dataset`` section): where worlds come from and how sets are cut."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ippal.config.schema import check
from ippal.world.classes import IGNORE_INDEX


@dataclass(frozen=True)
class SyntheticSource:
    """A generated world: style name, size (width, height) in pixels, ground sample distance."""

    style: str
    size_px: tuple[int, int]
    gsd_m: float = 0.5
    seed: int = 0
    """Added to ``dataset.seed``; different sources of one dataset use different offsets."""

    def __post_init__(self) -> None:
        from ippal.world.synthetic.styles import STYLES

        check(self.style in STYLES, self, "style", f"one of the synthetic styles {sorted(STYLES)}")
        check(all(s >= 64 for s in self.size_px), self, "size_px", "[width, height] of at least 64 px each")
        check(self.gsd_m > 0, self, "gsd_m", "a positive ground sample distance in metres per pixel")


@dataclass(frozen=True)
class LabelEncodingConfig:
    """How label masks code classes: ``colour`` (one RGB colour per class) or ``index`` (grey values)."""

    kind: Literal["colour", "index"] = "colour"
    colours: list[tuple[int, int, int]] | None = None
    """Colour of each class (``colour`` kind), in class order; defaults to ``dataset.colours``."""
    ignore_colours: list[tuple[int, int, int]] = field(default_factory=list)
    index_map: dict[int, int] = field(default_factory=dict)
    """Raw mask value -> class index (``index`` kind); empty means raw values are class indices.
    Map a raw value to 255 to ignore it."""
    ignore_values: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class RasterSource:
    """An orthomosaic on disk: one image and mask, a grid of parts to stitch, or many separate files.

    ``image`` and ``labels`` are paths, lists of paths or glob patterns relative to ``dataset.root``
    (lists and matches are taken in sorted order for patterns, as given for lists). With ``grid``
    ``[rows, cols]`` the sorted matches are stitched row-major into one world; without it every match
    is a world of its own (used for pre-training sets made of many images).
    """

    image: str | list[str]
    labels: str | list[str]
    gsd_m: float
    grid: tuple[int, int] | None = None
    scale: float = 1.0
    """Resampling factor applied after loading (0.5 halves the size); world gsd = gsd_m / scale."""
    value_range: tuple[float, float] | None = None
    bands: tuple[int, int, int] | None = None

    def __post_init__(self) -> None:
        check(self.gsd_m > 0, self, "gsd_m", "a positive ground sample distance in metres per pixel")
        check(0 < self.scale <= 4, self, "scale", "a resampling factor in (0, 4]")
        check(self.grid is None or min(self.grid) >= 1, self, "grid", "[rows, cols] of at least 1 each")


@dataclass(frozen=True)
class StripHoldout:
    """Hold out a strip of the flight world's mosaic (``side`` of it, ``fraction`` of its extent)."""

    side: Literal["left", "right", "top", "bottom"] = "right"
    fraction: float = 0.25

    def __post_init__(self) -> None:
        check(0 < self.fraction < 0.9, self, "fraction", "a fraction in (0, 0.9)")


@dataclass(frozen=True)
class WorldSource:
    """Exactly one of ``synthetic`` or ``raster``."""

    synthetic: SyntheticSource | None = None
    raster: RasterSource | None = None

    def __post_init__(self) -> None:
        check(
            (self.synthetic is None) != (self.raster is None),
            self,
            "synthetic",
            "exactly one of 'synthetic' or 'raster' to be set",
        )


@dataclass(frozen=True)
class HoldoutSource:
    """Terrain for validation and test images that missions never fly over: a separate world or a strip."""

    synthetic: SyntheticSource | None = None
    raster: RasterSource | None = None
    strip: StripHoldout | None = None

    def __post_init__(self) -> None:
        chosen = [x for x in (self.synthetic, self.raster, self.strip) if x is not None]
        check(len(chosen) == 1, self, "strip", "exactly one of 'synthetic', 'raster' or 'strip'")


@dataclass(frozen=True)
class SetsConfig:
    """Image counts of the sets cut by ``tile_dataset``; image size is the camera resolution."""

    pretrain: int = 400
    pretrain_val: int = 64
    val: int = 64
    test: int = 200
    test_source: Literal["holdout", "flight_world"] = "holdout"
    """``holdout``: validation and test images come from terrain the missions do not fly over (as the
    paper does on Potsdam). ``flight_world``: they are sampled in the flight world (as on RIT-18)."""
    val_fraction: float = 0.3
    """Share of the validation/test terrain reserved for validation images (the rest gives test images)."""
    split_block_m: float = 100.0
    """The validation/test terrain is cut into square blocks of this side, each block assigned to
    validation or test at random, so both sets see the same mix of districts."""
    pretrain_val_fraction: float = 0.2

    def __post_init__(self) -> None:
        for name in ("pretrain", "val", "test"):
            check(getattr(self, name) >= 1, self, name, "at least one image")
        check(self.pretrain_val >= 1, self, "pretrain_val", "at least one image")
        check(0 < self.val_fraction < 1, self, "val_fraction", "a fraction in (0, 1)")
        check(0 < self.pretrain_val_fraction < 1, self, "pretrain_val_fraction", "a fraction in (0, 1)")
        check(self.split_block_m > 0, self, "split_block_m", "a positive block side in metres")


@dataclass(frozen=True, kw_only=True)
class DatasetConfig:
    """The ``dataset`` section: class set, label encoding, world sources and sets."""

    name: str
    classes: list[str]
    colours: list[tuple[int, int, int]] | None = None
    """Colour of each class [r, g, b] for pictures (and colour-coded label masks)."""
    ignore_index: int = IGNORE_INDEX
    root: str = "."
    """Folder of raster sources (relative to the project root)."""
    encoding: LabelEncodingConfig = field(default_factory=LabelEncodingConfig)
    seed: int = 0
    """Seed of the worlds and the sets (the experiment's ``seed`` and ``pretrain.seed`` are separate)."""
    world: WorldSource
    """The world missions fly over."""
    holdout: HoldoutSource | None = None
    """Terrain of the validation and test images."""
    pretrain: WorldSource
    """The pre-training domain."""
    sets: SetsConfig = field(default_factory=SetsConfig)

    def __post_init__(self) -> None:
        check(len(self.classes) >= 2, self, "classes", "at least two class names")
        check(
            self.colours is None or len(self.colours) == len(self.classes),
            self,
            "colours",
            f"one [r, g, b] colour per class ({len(self.classes)})",
        )
        check(
            len(self.classes) <= self.ignore_index <= 255,
            self,
            "ignore_index",
            f"a value in [{len(self.classes)}, 255]",
        )
        check(
            self.sets.test_source == "flight_world" or self.holdout is not None,
            self,
            "holdout",
            "a holdout source when sets.test_source is 'holdout'",
        )

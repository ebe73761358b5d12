"""Raster worlds from files: decoding, stitching, scaling and the errors users meet first."""

import cv2
import numpy as np
import pytest

from ippal.config.structured import build
from ippal.core.errors import DataError
from ippal.world.classes import IGNORE_INDEX
from ippal.world.config import DatasetConfig
from ippal.world.sources import build_worlds

COLOURS = [[255, 255, 255], [0, 0, 255], [0, 255, 0]]


def write_part(folder, name, labels, colours=COLOURS):
    folder.mkdir(parents=True, exist_ok=True)
    lut = np.array(colours + [[0, 0, 0]] * (256 - len(colours)), np.uint8)
    rgb = lut[labels]
    image = (rgb // 2 + 20).astype(np.uint8)
    cv2.imwrite(str(folder / f"{name}.png"), image[:, :, ::-1])
    cv2.imwrite(str(folder / f"{name}_mask.png"), rgb[:, :, ::-1])


def dataset(tmp_path, **world):
    raster = {"image": "parts/*[0-9].png", "labels": "parts/*_mask.png", "gsd_m": 0.5, "grid": [2, 2]}
    raster.update(world)
    return build(
        DatasetConfig,
        {
            "name": "t",
            "classes": ["road", "building", "tree"],
            "colours": COLOURS,
            "root": str(tmp_path),
            "encoding": {"kind": "colour", "ignore_colours": [[0, 0, 0]]},
            "world": {"raster": raster},
            "holdout": {"strip": {"side": "right", "fraction": 0.25}},
            "pretrain": {"raster": dict(raster, grid=None)},
            "sets": {"pretrain": 4, "pretrain_val": 2, "val": 2, "test": 2},
        },
        "dataset",
    )


def make_grid(tmp_path, heights=(40, 40, 30, 30)):
    rng = np.random.default_rng(0)
    for k, h in enumerate(heights):
        labels = rng.integers(0, 3, (h, 50)).astype(np.uint8)
        labels[0, 0] = 255  # an ignore (black) pixel
        write_part(tmp_path / "parts", f"part_{k + 1}", labels)


def test_grid_is_stitched_scaled_and_split(tmp_path):
    make_grid(tmp_path)
    flight, holdout, pretrain = build_worlds(dataset(tmp_path, scale=0.5), tmp_path)
    assert flight.size_px == (38, 35) and holdout.size_px == (12, 35)
    assert flight.gsd_m == pytest.approx(1.0)
    assert set(np.unique(flight.labels)) <= {0, 1, 2, IGNORE_INDEX}
    assert len(pretrain) == 4 and pretrain[2].size_px == (25, 15)


def test_parts_that_do_not_stitch(tmp_path):
    make_grid(tmp_path, heights=(40, 41, 30, 30))
    with pytest.raises(DataError, match="parts of grid row 0 do not stitch: heights differ"):
        build_worlds(dataset(tmp_path), tmp_path)


def test_image_mask_size_mismatch(tmp_path):
    make_grid(tmp_path)
    mask = cv2.imread(str(tmp_path / "parts" / "part_2_mask.png"))
    cv2.imwrite(str(tmp_path / "parts" / "part_2_mask.png"), mask[:-3])
    with pytest.raises(DataError, match=r"part_2_mask.png: label mask is 50x37 px but image part_2.png is 50x40"):
        build_worlds(dataset(tmp_path), tmp_path)


def test_unknown_colour_is_reported_with_file(tmp_path):
    make_grid(tmp_path)
    mask = cv2.imread(str(tmp_path / "parts" / "part_3_mask.png"))
    mask[:2, :5] = (9, 9, 9)
    cv2.imwrite(str(tmp_path / "parts" / "part_3_mask.png"), mask)
    with pytest.raises(DataError, match=r"part_3_mask.png: unknown label colour\(s\): RGB\(9,9,9\) x 10 px"):
        build_worlds(dataset(tmp_path), tmp_path)


def test_missing_files_and_wrong_grid(tmp_path):
    with pytest.raises(DataError, match="dataset root folder not found"):
        build_worlds(dataset(tmp_path / "absent"), tmp_path)
    make_grid(tmp_path)
    with pytest.raises(DataError, match="no file matches the pattern of config key 'dataset.world.image'"):
        build_worlds(dataset(tmp_path, image="parts/none_*.png"), tmp_path)
    with pytest.raises(DataError, match="grid 3x3 needs 9 parts, found 4"):
        build_worlds(dataset(tmp_path, grid=[3, 3]), tmp_path)


def test_unpaired_masks_are_refused(tmp_path):
    make_grid(tmp_path)
    with pytest.raises(DataError, match="does not pair with image"):
        build_worlds(
            dataset(
                tmp_path,
                labels=[
                    "parts/part_2_mask.png",
                    "parts/part_1_mask.png",
                    "parts/part_3_mask.png",
                    "parts/part_4_mask.png",
                ],
            ),
            tmp_path,
        )

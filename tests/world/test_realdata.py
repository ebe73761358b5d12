"""The bundled real imagery (found through IPPAL_REALDATA; skipped when absent)."""

import numpy as np
import pytest

from ippal.config.structured import build
from ippal.world.classes import IGNORE_INDEX, POTSDAM_CLASSES, POTSDAM_COLOURS
from ippal.world.config import DatasetConfig
from ippal.world.encoding import ColourEncoding, IndexEncoding
from ippal.world.imageio import read_raster, read_rgb
from ippal.world.sources import build_worlds
from tests.conftest import compose_params


def test_dubai_world_and_pretraining_set(realdata_dir, monkeypatch):
    monkeypatch.setenv("IPPAL_REALDATA", str(realdata_dir))
    cfg = build(DatasetConfig, compose_params(["dataset=dubai"]).dataset, "dataset")
    flight, holdout, pretrain = build_worlds(cfg, realdata_dir)
    full_w = round(6447 * 0.5)
    assert flight.size_px[0] + holdout.size_px[0] == full_w
    assert flight.size_px[1] == holdout.size_px[1] == round(4438 * 0.5)
    assert flight.gsd_m == pytest.approx(0.5)
    fractions = flight.class_fractions()
    assert all(fractions[c] > 0.01 for c in cfg.classes)
    assert 0 < fractions["ignore"] < 0.06
    assert len(pretrain) == 54 and all(w.classes.names == tuple(cfg.classes) for w in pretrain)


def test_potsdam_fixture_isprs_encodings(realdata_dir):
    """The mmseg index encoding of the Potsdam crop, and a round trip through ISPRS colours."""
    folder = realdata_dir / "isprs-potsdam"
    raw = read_raster(folder / "ann_dir" / "2_10_0_0_512_512.png")
    image = read_rgb(folder / "img_dir" / "2_10_0_0_512_512.png")
    assert raw.shape == image.shape[:2] == (512, 512)
    mmseg = IndexEncoding(6, mapping={i + 1: i for i in range(6)}, ignore_values=(0,))
    labels = mmseg.decode(raw, "ann")
    assert set(np.unique(labels)) <= {*range(6), IGNORE_INDEX}
    np.testing.assert_array_equal(labels == IGNORE_INDEX, raw == 0)
    isprs = ColourEncoding(POTSDAM_COLOURS, ignore_colours=((0, 0, 0),))
    np.testing.assert_array_equal(isprs.decode(isprs.encode(labels), "rgb"), labels)
    # Buildings are the second most frequent class of this crop of tile 2_10.
    counts = np.bincount(labels[labels != IGNORE_INDEX], minlength=6)
    assert POTSDAM_CLASSES[int(np.argsort(counts)[-2])] == "building"


def test_a_truncated_tile_part_stops_the_dubai_world(realdata_dir, tmp_path, monkeypatch):
    """Issue 10, 7e: a tile8 part cut to a third used to give a partly grey world; now a DataError."""
    import shutil

    from ippal.core.errors import DataError

    source = realdata_dir / "dubai-mbrsc-hitl"
    copy = tmp_path / "dubai-mbrsc-hitl"
    for sub in ("tile8/images", "tile8/masks"):
        (copy / sub).mkdir(parents=True)
        for f in (source / sub).iterdir():
            (copy / sub / f.name).symlink_to(f)
    (copy / "pretrain").symlink_to(source / "pretrain")
    part = copy / "tile8/images/image_part_005.jpg"
    data = part.read_bytes()
    part.unlink()
    part.write_bytes(data[: len(data) // 3])
    shutil.copy(source / "SOURCE.txt", copy / "SOURCE.txt")
    monkeypatch.setenv("IPPAL_REALDATA", str(tmp_path))
    cfg = build(DatasetConfig, compose_params(["dataset=dubai"]).dataset, "dataset")
    with pytest.raises(DataError, match=r"tile8/images/image_part_005.jpg: truncated or damaged JPEG file"):
        build_worlds(cfg, tmp_path)

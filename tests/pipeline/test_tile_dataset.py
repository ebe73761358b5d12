"""The tile_dataset step on a tiny synthetic config: outputs, determinism, and bad input."""

import hashlib

import numpy as np
import pytest

from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import read_json
from ippal.pipeline import tile_dataset
from ippal.pipeline.layout import Layout
from ippal.world.world import World
from tests.conftest import TINY_DATASET, compose_params


def tree_digest(folder):
    h = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(path.relative_to(folder).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def tiled(tmp_path_factory):
    root = tmp_path_factory.mktemp("job")
    tile_dataset.run(compose_params(TINY_DATASET), root)
    return root


def test_outputs_are_complete(tiled):
    layout = Layout(tiled)
    world = World.load(layout.world)
    assert world.size_px == (320, 320) and world.regions is not None
    manifest = read_json(layout.sets / "manifest.json")
    for name, count in {"pretrain": 24, "pretrain_val": 8, "val": 8, "test": 12}.items():
        s = ImageSet.load(layout.set(name), require_labels=True)
        assert len(s) == count == manifest["sets"][name]["count"]
        assert s.image_size == (32, 32)
        assert set(np.unique(s.labels)) <= set(range(6))
    assert manifest["sets"]["pretrain"]["worlds"] == ["pretrain"]
    assert manifest["sets"]["test"]["worlds"] == ["holdout"]
    assert len(ImageSet.load(layout.labelled(-1))) == 0
    assert {p.name for p in (layout.pictures / "tile_dataset").iterdir()} >= {"world.png", "set_test.png"}


def test_validation_and_test_terrain_do_not_overlap(tiled):
    val = ImageSet.load(Layout(tiled).set("val")).poses
    test = ImageSet.load(Layout(tiled).set("test")).poses
    side = 32.0  # footprint side at the default altitude and field of view
    dx = np.abs(val[:, None, 0] - test[None, :, 0])
    dy = np.abs(val[:, None, 1] - test[None, :, 1])
    assert np.all((dx >= side - 1e-6) | (dy >= side - 1e-6)), "a validation and a test footprint overlap"


def test_same_seed_gives_byte_identical_outputs(tiled, tmp_path):
    tile_dataset.run(compose_params(TINY_DATASET), tmp_path)
    assert tree_digest(tmp_path / "data") == tree_digest(tiled / "data")


def test_test_set_in_flight_world_option(tmp_path):
    tile_dataset.run(compose_params([*TINY_DATASET, "dataset.sets.test_source=flight_world"]), tmp_path)
    assert read_json(tmp_path / "data/sets/manifest.json")["sets"]["test"]["worlds"] == ["world"]


def test_world_smaller_than_footprint_is_refused(tmp_path):
    with pytest.raises(IppalError, match="larger than world 'world'"):
        tile_dataset.run(compose_params([*TINY_DATASET, "uav.camera.altitude_m=120"]), tmp_path)
    assert not (tmp_path / "data" / "world").exists()


def test_a_relative_dataset_root_is_read_from_the_project_root_also_in_a_sweep_job(tmp_path, monkeypatch):
    """A sweep computes tile_dataset in sweeps/shared/tile_dataset-<key>/: `../shared/realdata` (dubai) must
    still mean the folder beside the project, as it does for `dvc repro` in the project root."""
    from ippal.world.sources import build_worlds
    from tests.world.test_sources import dataset, make_grid

    monkeypatch.delenv("IPPAL_ROOT", raising=False)
    project = tmp_path / "project"
    (project / "conf").mkdir(parents=True)
    (project / "conf" / "config.yaml").write_text("{}\n")
    make_grid(tmp_path / "realdata")
    stage = project / "sweeps" / "shared" / "tile_dataset-abc"
    stage.mkdir(parents=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert tile_dataset.dataset_base(stage) == project
    assert tile_dataset.dataset_base(project) == project  # dvc repro: the stage folder is the project
    relative = dataset(tmp_path / "x")
    object.__setattr__(relative, "root", "../realdata")
    flight, _, _ = build_worlds(relative, tile_dataset.dataset_base(stage))
    assert flight.size_px[1] == 70  # the stitched 2 x 2 test grid (rows of 40 + 30 px), found beside the project
    with pytest.raises(IppalError, match="dataset root folder not found"):
        build_worlds(relative, stage)  # what the stage folder itself would have given
    outside = tmp_path / "sweeps" / "job"  # a sweeps root outside the project: the working directory's
    outside.mkdir(parents=True)
    monkeypatch.chdir(project / "sweeps")
    assert tile_dataset.dataset_base(outside) == project
    monkeypatch.chdir(elsewhere)
    assert tile_dataset.dataset_base(outside) == outside  # no project anywhere: the stage folder
    monkeypatch.setenv("IPPAL_ROOT", str(project))
    assert tile_dataset.dataset_base(outside) == project

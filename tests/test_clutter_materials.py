"""The clutter-materials benchmark (benchmarks/clutter_materials.py): the materials it finds under a set's pixels
are those the world was generated from, and labels of another world are refused."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from ippal.config.params import typed_section
from ippal.core.imageset import ImageSet
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.synthetic.materials import CLUTTER, Material, class_lut
from tests.conftest import PROJECT_ROOT, compose_params

_spec = importlib.util.spec_from_file_location(
    "clutter_materials", PROJECT_ROOT / "benchmarks" / "clutter_materials.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


@pytest.fixture(scope="module")
def tiny():
    params = compose_params(["experiment=tiny"])
    worlds = bench.material_worlds(params, PROJECT_ROOT)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    return worlds, camera


def _captured(world, camera, poses: list[list[float]], name: str) -> ImageSet:
    """Images and class labels of ``world`` at ``poses``, recorded as coming from world ``name``."""
    images, labels, used = camera.capture_many(world, np.array(poses, float))
    records = [{"pose": p.tolist(), "world": name} for p in used]
    return ImageSet(images, labels, records, {"classes": {"ignore_index": 255}})


def test_materials_under_a_set_are_the_worlds_and_map_to_its_labels(tiny) -> None:
    worlds, camera = tiny
    assert {"world", "holdout"} <= set(worlds)
    flight = worlds["world"]
    assert flight.labels.max() > CLUTTER, "material ids, not the six classes"
    real = type(flight)(flight.image, class_lut()[flight.labels], flight.gsd_m, flight.classes, flight.name)
    z = camera.config.altitude_m
    image_set = _captured(real, camera, [[40.0, 40.0, z], [100.0, 60.0, z], [60.0, 120.0, z]], "world")
    materials = bench.set_materials(image_set, worlds, camera)
    assert materials.shape == image_set.labels.shape
    np.testing.assert_array_equal(class_lut()[materials], image_set.labels)
    assert len(np.unique(materials)) > len(np.unique(image_set.labels)), "several materials share a class"


def test_labels_of_another_world_are_refused(tiny) -> None:
    worlds, camera = tiny
    flight = worlds["world"]
    real = type(flight)(flight.image, class_lut()[flight.labels], flight.gsd_m, flight.classes, flight.name)
    z = camera.config.altitude_m
    image_set = _captured(real, camera, [[40.0, 40.0, z], [100.0, 60.0, z]], "world")
    image_set.labels[:] = (image_set.labels + 1) % 6  # every class wrong
    with pytest.raises(SystemExit, match="differ from the set's labels"):
        bench.set_materials(image_set, worlds, camera)


def test_shares_of_the_clutter_materials() -> None:
    water, soil, objects = int(Material.WATER), int(Material.SOIL), int(Material.CLUTTER_OBJECT)
    shares = bench.shares(np.array([water, water, soil, objects], np.uint8), [water, soil, objects])
    assert shares == {"WATER": 0.5, "SOIL": 0.25, "CLUTTER_OBJECT": 0.25}
    assert bench.shares(np.array([], np.uint8), [water, soil, objects]) == dict.fromkeys(shares, 0.0)


def test_districts_under_a_set_are_the_worlds_regions_at_each_pose(tiny) -> None:
    worlds, camera = tiny
    flight = worlds["world"]
    real = type(flight)(flight.image, class_lut()[flight.labels], flight.gsd_m, flight.classes, flight.name)
    z = camera.config.altitude_m
    poses = [[40.0, 40.0, z], [100.0, 60.0, z], [60.0, 120.0, z], [150.0, 150.0, z]]
    image_set = _captured(real, camera, poses, "world")
    districts = bench.set_districts(image_set, worlds, camera)
    assert districts.shape == image_set.labels.shape
    h, w = image_set.image_size
    for image, pose in zip(districts, image_set.poses, strict=True):
        row, col = int(pose[1] / flight.gsd_m), int(pose[0] / flight.gsd_m)
        assert image[h // 2, w // 2] == flight.regions[row, col], "the district at the footprint's centre"
        assert set(np.unique(image)) <= set(np.unique(flight.regions))
    assert len(np.unique(districts)) > 1, "the poses span several districts"


def test_district_shares() -> None:
    names = ("old_town", "suburb", "fields")
    shares = bench.district_shares(np.array([2, 2, 2, 0], np.uint8), names)
    assert shares == {"fields": 0.75, "old_town": 0.25}
    assert bench.district_shares(np.array([], np.uint8), names) == {}


def test_the_test_soils_main_district_in_the_summary() -> None:
    def model(index, labelled, recall):
        return {"model": index, "soil_by_district": labelled, "test_soil_recall_by_district": recall}

    rows = [
        model(0, {"old_town": 1.0}, {"construction": 0.01, "old_town": 0.8}),
        model(1, {"fields": 0.95, "construction": 0.05}, {"construction": 0.02, "old_town": 0.1}),
        model(2, {"fields": 0.6, "construction": 0.4}, {"construction": 0.7, "old_town": 0.3}),
        {"model": None, "soil_by_district": {"construction": 0.88, "old_town": 0.12}},
    ]
    # model 0 (the pre-trained network) is not a re-trained model; model 1's 5 % is below the 10 % threshold
    assert bench._main_district(rows) == "construction (88 %): 0.02-0.70; model 2"
    rows[2]["soil_by_district"] = {"fields": 1.0}
    assert bench._main_district(rows).endswith("; never")
    assert bench._main_district([{"model": 1}, {"model": None}]) == "not measured"


@pytest.mark.parametrize("overrides", [["planner=cmaes"], ["planner=coverage", "mission.start=top_right"]])
def test_corners_needs_a_coverage_run_from_top_left(tmp_path, overrides) -> None:
    from omegaconf import OmegaConf

    OmegaConf.save(compose_params(["experiment=tiny", *overrides]), tmp_path / "params.yaml")
    with pytest.raises(SystemExit, match="--corners needs a coverage run from top_left"):
        bench.corners(tmp_path)


def test_ignored_drops_a_material_only_in_the_named_districts() -> None:
    labels = np.array([[[0, 1, 2, 3]]], np.uint8)
    materials = np.array([[[7, 7, 7, 4]]], np.uint8)  # three pixels of material 7, one of 4
    districts = np.array([[[0, 1, 0, 0]]], np.uint8)
    out = bench.ignored(labels, materials, [7], 255)
    assert out.tolist() == [[[255, 255, 255, 3]]]
    out = bench.ignored(labels, materials, [7], 255, districts, [0])
    assert out.tolist() == [[[255, 1, 255, 3]]]  # material 7 in district 1 kept
    assert labels.tolist() == [[[0, 1, 2, 3]]]  # the input untouched


def test_soil_recall_per_district_counts_soil_predicted_as_clutter() -> None:
    soil, grass = int(Material.SOIL), int(Material.GRASS)
    materials = np.array([[[soil, soil, soil, soil, grass]]], np.uint8)
    districts = np.array([[[0, 0, 0, 2, 1]]], np.uint8)
    predicted = np.array([[[CLUTTER, CLUTTER, 0, 0, CLUTTER]]], np.uint8)
    recall = bench.soil_recall_by_district(predicted, materials, districts, ("a", "b", "c"))
    assert recall == pytest.approx({"a": 2 / 3, "c": 0.0})  # district b holds no soil


def test_the_controls_table_pairs_each_control_with_its_plain_variant() -> None:
    def record(seed, miou, clutter, recall, labels=None):
        r = {
            "seed": seed,
            "labelled_md5": "m1",
            "labelled_images": 64,
            "overrides": [],
            "deterministic": {"miou": miou, "per_class_iou": {"clutter": clutter}},
            "test_soil_recall_by_district": {"construction": recall},
        }
        return r | ({"labels": labels} if labels else {})

    what = "pixels of SOIL in fields ignored"
    data = {
        "plain": {1: {0: record(0, 0.50, 0.10, 0.02), 1: record(1, 0.52, 0.14, 0.04)}},
        "control": {1: {0: record(0, 0.54, 0.40, 0.62, what), 1: record(1, 0.54, 0.44, 0.64, what)}},
        "older": {1: {0: {**record(0, 0.5, 0.1, 0.0), "test_soil_recall_by_district": None}}},
    }
    del data["older"][1][0]["test_soil_recall_by_district"]  # measured without the soil recall: left out
    lines = bench.controls_table(data).splitlines()
    assert len(lines) == 4 and not any(line.startswith("| older") for line in lines)
    control = lines[3].split(" | ")
    assert control[1] == what and control[7] == "plain (n = 2)"
    # paired differences: mIoU +0.04 and +0.02, clutter +0.30 both, construction recall +0.60 both
    assert control[8].startswith("+0.030 ± ") and control[9] == "+0.300 ± 0.000"
    assert control[10].startswith("construction +0.600 ± 0.000")


@pytest.mark.parametrize(
    ("ignore", "extra", "message"),
    [
        (["SAND"], {}, "--control SAND: not a material"),
        ([], {}, "--control without materials .* needs --variant"),
        ([], {"variant": "plain", "in_districts": ["fields"]}, "not --in-district"),
    ],
)
def test_a_wrong_control_is_named(tmp_path, ignore, extra, message) -> None:
    with pytest.raises(SystemExit, match=message):
        bench.control(tmp_path, ignore, [1], [0], **extra)

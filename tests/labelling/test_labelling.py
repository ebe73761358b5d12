import cv2
import numpy as np
import pytest

from ippal.core.errors import DataError
from ippal.core.imageset import ImageSet
from ippal.labelling import human
from ippal.labelling.oracle import oracle_labels
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from ippal.world.world import World

CLASSES = ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)


@pytest.fixture
def world():
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 6, (120, 120)).astype(np.uint8)
    image = rng.integers(0, 255, (120, 120, 3)).astype(np.uint8)
    return World(image, labels, 0.5, CLASSES)


@pytest.fixture
def collected(world):
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(32, 32)))
    poses = np.array([[10.0, 10.0, 8.0], [30.0, 25.0, 8.0], [50.0, 50.0, 8.0]])
    images, _, used = camera.capture_many(world, poses)
    return ImageSet(images, None, [{"pose": p.tolist()} for p in used]), camera


def test_oracle_gives_the_ground_truth_of_the_footprint(world, collected):
    images, camera = collected
    labelled = oracle_labels(images, world, camera)
    np.testing.assert_array_equal(labelled.labels[0], world.labels[4:36, 4:36])
    assert labelled.records[0]["labelled_by"] == "oracle"


def test_human_round_trip_missing_and_malformed_labels(world, collected, tmp_path):
    images, camera = collected
    truth = oracle_labels(images, world, camera).labels
    folder = tmp_path / "mission_00"
    human.export(images, folder, CLASSES, "colour")
    assert sorted(p.name for p in (folder / "images").iterdir()) == ["000.png", "001.png", "002.png"]
    with pytest.raises(human.LabelsMissing, match=r"3 of 3 label files missing .*labels/000.png, labels/001.png"):
        human.import_labels(images, folder, CLASSES, "colour")
    for i in range(3):
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), CLASSES.colourise(truth[i])[:, :, ::-1])
    labelled = human.import_labels(images, folder, CLASSES, "colour")
    np.testing.assert_array_equal(labelled.labels, truth)
    bad = CLASSES.colourise(truth[1])[:, :, ::-1].copy()
    bad[0, 0] = (7, 7, 7)
    cv2.imwrite(str(folder / "labels" / "001.png"), bad)
    with pytest.raises(DataError, match=r"001.png: unknown label colour\(s\): RGB\(7,7,7\) x 1 px"):
        human.import_labels(images, folder, CLASSES, "colour")
    cv2.imwrite(str(folder / "labels" / "001.png"), bad[:20])
    with pytest.raises(DataError, match="001.png: label is 32x20 px but its image is 32x32 px"):
        human.import_labels(images, folder, CLASSES, "colour")


def test_human_index_labels(world, collected, tmp_path):
    images, camera = collected
    truth = oracle_labels(images, world, camera).labels
    folder = tmp_path / "m"
    human.export(images, folder, CLASSES, "index")
    for i in range(3):
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), truth[i])
    np.testing.assert_array_equal(human.import_labels(images, folder, CLASSES, "index").labels, truth)
    wrong = truth[2].copy()
    wrong[3, 3] = 9
    cv2.imwrite(str(folder / "labels" / "002.png"), wrong)
    with pytest.raises(DataError, match=r"002.png: unknown label index value\(s\): 9 x 1 px"):
        human.import_labels(images, folder, CLASSES, "index")

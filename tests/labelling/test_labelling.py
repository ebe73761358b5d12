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


def _write_truth(folder, truth):
    for i, lab in enumerate(truth):
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), CLASSES.colourise(lab)[:, :, ::-1])


def test_labels_of_another_collected_set_are_never_paired_with_new_images(world, tmp_path):
    """Issue 10, 7b: label mission A, fly the mission again (B) into the same folder, import.

    B keeps A's second image under the same id, puts A's third image first, and adds a new one: the
    labels of ids whose image changed must be moved to stale/ (not paired with B's pixels), the label of
    the unchanged image kept, and the import must ask for the missing ones.
    """
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(32, 32)))
    poses_a = np.array([[10.0, 10.0, 8.0], [30.0, 25.0, 8.0], [50.0, 50.0, 8.0]])
    poses_b = np.array([[50.0, 50.0, 8.0], [30.0, 25.0, 8.0], [90.0, 20.0, 8.0], [70.0, 90.0, 8.0]])
    sets = []
    for poses in (poses_a, poses_b):
        images, _, used = camera.capture_many(world, poses)
        sets.append(ImageSet(images, None, [{"pose": p.tolist()} for p in used]))
    a, b = sets
    truth_a = oracle_labels(a, world, camera).labels
    truth_b = oracle_labels(b, world, camera).labels
    folder = tmp_path / "mission_00"
    human.export(a, folder, CLASSES, "colour")
    _write_truth(folder, truth_a)
    np.testing.assert_array_equal(human.import_labels(a, folder, CLASSES, "colour").labels, truth_a)

    report = human.export(b, folder, CLASSES, "colour")
    for i in range(4):
        np.testing.assert_array_equal(cv2.imread(str(folder / "images" / f"{i:03d}.png"))[:, :, ::-1], b.images[i])
    with pytest.raises(human.LabelsMissing) as info:
        human.import_labels(b, folder, CLASSES, "colour")
    assert [m[0] for m in report.moved_aside] == ["labels/000.png", "labels/002.png"]
    assert sorted(report.written) == ["images/000.png", "images/002.png", "images/003.png"]
    # The person's work is kept: the old labels and the images they were drawn on are in stale/.
    stale = sorted(p.name for p in (folder / "stale").iterdir())
    assert len(stale) == 4 and sum(name.endswith("_image.png") for name in stale) == 2
    message = str(info.value)
    assert "3 of 4 label files missing" in message and "labels/000.png, labels/002.png, labels/003.png" in message
    assert "2 of them have an older label in" in message and "changed since it was labelled" in message
    # The label of the unchanged image (id 001) survived and is used.
    for i in (0, 2, 3):
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), CLASSES.colourise(truth_b[i])[:, :, ::-1])
    np.testing.assert_array_equal(human.import_labels(b, folder, CLASSES, "colour").labels, truth_b)


def test_import_refuses_a_label_whose_image_changed(world, collected, tmp_path):
    """Without a new export, labels of another set's images are refused, naming the file."""
    images, camera = collected
    folder = tmp_path / "m"
    human.export(images, folder, CLASSES, "colour")
    _write_truth(folder, oracle_labels(images, world, camera).labels)
    other = ImageSet(images.images[::-1].copy(), None, images.records[::-1])
    with pytest.raises(DataError, match=r"labels/000.png: label refused: images/000.png changed since it was labelled"):
        human.import_labels(other, folder, CLASSES, "colour")
    # An image file edited on disk after export is refused too.
    cv2.imwrite(str(folder / "images" / "001.png"), np.zeros((32, 32, 3), np.uint8))
    with pytest.raises(DataError, match=r"labels/001.png: label refused: images/001.png changed since"):
        human.import_labels(images, folder, CLASSES, "colour")
    # A second export repairs it: the edited image is re-exported and its label moved aside.
    report = human.export(images, folder, CLASSES, "colour")
    assert [m[0] for m in report.moved_aside] == ["labels/001.png"] and report.written == ["images/001.png"]


def test_extra_and_misnamed_files_are_reported(world, collected, tmp_path, caplog):
    images, camera = collected
    truth = oracle_labels(images, world, camera).labels
    folder = tmp_path / "m"
    human.export(images, folder, CLASSES, "colour")
    _write_truth(folder, truth[:2])
    for name in ("foo.png", "003.png", "002.jpg", "2.png"):
        cv2.imwrite(str(folder / "labels" / name), CLASSES.colourise(truth[2])[:, :, ::-1])
    with pytest.raises(human.LabelsMissing) as info:
        human.import_labels(images, folder, CLASSES, "colour")
    message = str(info.value)
    assert "1 of 3 label files missing" in message
    assert "labels/002.jpg (wrong extension: expected labels/002.png)" in message
    assert "labels/003.png (no such image: the mission has 3 images 000..002)" in message
    assert "labels/foo.png (not named after an image id 000..002)" in message
    assert "labels/2.png (misnamed: ids have three digits, expected labels/002.png)" in message
    report = human.export(images, folder, CLASSES, "colour")
    assert len(report.unexpected) == 4 and not report.moved_aside
    (folder / "labels" / "002.jpg").unlink()
    cv2.imwrite(str(folder / "labels" / "002.png"), CLASSES.colourise(truth[2])[:, :, ::-1])
    with caplog.at_level("WARNING", logger="ippal.labelling.human"):
        np.testing.assert_array_equal(human.import_labels(images, folder, CLASSES, "colour").labels, truth)
    assert "labels/foo.png" in caplog.text and "labels/003.png" in caplog.text


def test_images_of_a_larger_earlier_set_are_moved_aside(world, collected, tmp_path):
    images, camera = collected
    truth = oracle_labels(images, world, camera).labels
    folder = tmp_path / "m"
    human.export(images, folder, CLASSES, "colour")
    _write_truth(folder, truth)
    smaller = images.subset([0, 1])
    report = human.export(smaller, folder, CLASSES, "colour")
    assert report.moved_aside and report.moved_aside[0][0] == "labels/002.png" and not report.written
    assert sorted(p.name for p in (folder / "images").iterdir()) == ["000.png", "001.png"]
    assert sorted(p.name for p in (folder / "labels").iterdir()) == ["000.png", "001.png"]
    np.testing.assert_array_equal(human.import_labels(smaller, folder, CLASSES, "colour").labels, truth[:2])


def test_oracle_finds_the_footprint_a_recorded_poses_rounding_moved_by_a_pixel(world):
    """A mission records poses rounded to 4 decimals: a pose imaged just below a half-pixel boundary of its
    footprint can be recorded on it, and rounding to the even pixel then moves the footprint by one. The
    oracle must label the image that was taken (it raised 'does not match the world' in a study job)."""
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(32, 32)))
    _, fh = camera.footprint_size_px(world.gsd_m, 8.0)
    boundary = (21 + 0.5 + fh / 2) * world.gsd_m  # y / gsd - fh / 2 = 21.5: round() gives 22 (even)
    imaged = np.array([30.0, boundary - 3e-5, 8.0])  # 21.49994: y0 = 21
    image, truth, used = camera.capture(world, imaged)
    recorded = [round(float(v), 4) for v in used]
    assert recorded[1] == boundary, "the rounding lands on the boundary"
    moved, _, _ = camera.capture(world, np.array(recorded))
    assert not np.array_equal(moved, image), "captured again at the recorded pose, the footprint moved"
    labelled = oracle_labels(ImageSet(image[None], None, [{"pose": recorded}]), world, camera)
    np.testing.assert_array_equal(labelled.labels[0], truth)
    with pytest.raises(ValueError, match="does not match the world"):  # a pose more than the rounding off
        oracle_labels(ImageSet(image[None], None, [{"pose": [30.0, boundary + 0.3, 8.0]}]), world, camera)

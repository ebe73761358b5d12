"""Label Studio export and import on a toy image set: the brush RLE, the tasks, every bad export's error."""

from __future__ import annotations

import base64
import copy
import json
import logging
import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest

from ippal.core.errors import DataError
from ippal.core.imageset import ImageSet
from ippal.labelling import brush_rle, labelstudio
from ippal.labelling.human import LabelsMissing, image_digest
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from tests.conftest import compose_params
from tests.labelling.labelstudio_toys import annotate, make_mission

CLASSES = ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)
N, H, W = 3, 12, 10


@pytest.fixture
def toy():
    rng = np.random.default_rng(3)
    images = rng.integers(0, 256, (N, H, W, 3)).astype(np.uint8)
    truth = rng.integers(0, 6, (N, H, W)).astype(np.uint8)
    truth[1, :4] = CLASSES.ignore_index  # a band nobody labelled
    return ImageSet(images, None, [{"pose": [float(i), 2.0, 16.0]} for i in range(N)]), truth


def _write(folder, export):
    (folder / "export.json").write_text(json.dumps(export))


@pytest.fixture
def exported(toy, tmp_path):
    collected, truth = toy
    folder = tmp_path / "mission_00"
    labelstudio.export(collected, folder, CLASSES)
    tasks = json.loads((folder / "tasks.json").read_text())
    return collected, truth, folder, tasks


# --------------------------------------------------------------------------- the brush RLE
def test_rle_bytes_follow_the_rle_pack_layout():
    """A 1x1 painted mask: header (4 values, 8-bit words, run fields 3/4/8/16 bits), one run of 4 x 255."""
    bits = f"{4:032b}" + "00111" + "0010" + "0011" + "0111" + "1111" + "1" + "00" + "011" + "11111111"
    bits += "0" * (-len(bits) % 8)
    expected = [int(bits[i : i + 8], 2) for i in range(0, len(bits), 8)]
    assert brush_rle.mask_to_rle(np.ones((1, 1), bool)) == expected
    assert brush_rle.rle_to_mask(expected, 1, 1).tolist() == [[True]]


def test_rle_round_trip_long_runs_and_literal_records():
    rng = np.random.default_rng(0)
    values = np.concatenate([np.zeros(70000, np.uint8), rng.integers(0, 256, 500).astype(np.uint8), np.full(9, 7)])
    values = values.astype(np.uint8)
    np.testing.assert_array_equal(brush_rle.decode(brush_rle.encode(values)), values)
    assert brush_rle.decode(brush_rle.encode(np.zeros(0, np.uint8))).size == 0
    # Literal records (flag 0), as Label Studio's own encoder writes single values: 3 words 5, 6, 7.
    bits = f"{3:032b}" + "00111" + "0010" + "0011" + "0111" + "1111" + "0" + "00" + "010"
    bits += "00000101" + "00000110" + "00000111"
    bits += "0" * (-len(bits) % 8)
    stream = [int(bits[i : i + 8], 2) for i in range(0, len(bits), 8)]
    assert brush_rle.decode(stream).tolist() == [5, 6, 7]
    mask = rng.random((H, W)) < 0.4
    np.testing.assert_array_equal(brush_rle.rle_to_mask(brush_rle.mask_to_rle(mask), H, W), mask)


def test_bad_rle_streams_are_refused():
    rle = brush_rle.mask_to_rle(np.ones((4, 4), bool))
    with pytest.raises(DataError, match="truncated"):
        brush_rle.decode(rle[:8])
    with pytest.raises(DataError, match=r"holds 64 values; a 5x4 px image needs 80"):
        brush_rle.rle_to_mask(rle, 4, 5)
    with pytest.raises(DataError, match="integers 0..255"):
        brush_rle.decode([0, 0, 0, 300, 0, 0])


# --------------------------------------------------------------------------- export
def test_export_writes_config_images_and_tasks_tied_to_their_pixels(exported):
    collected, _, folder, tasks = exported
    config = ET.fromstring((folder / "label_config.xml").read_text())
    brushes = {b.get("name"): b for b in config.iter("BrushLabels")}
    assert set(brushes) == {"label", "requested"}
    assert [(lab.get("value"), lab.get("background")) for lab in brushes["label"]] == [
        (name, "#{:02x}{:02x}{:02x}".format(*colour))
        for name, colour in zip(CLASSES.names, CLASSES.colours, strict=True)
    ]
    assert config.find("Image").get("value") == "$image"
    assert [t["data"]["ippal_id"] for t in tasks] == ["000", "001", "002"]
    for i, task in enumerate(tasks):
        assert task["data"]["ippal_sha256"] == image_digest(collected.images[i])
        png = base64.b64decode(task["data"]["image"].removeprefix("data:image/png;base64,"))
        decoded = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
        np.testing.assert_array_equal(decoded, collected.images[i])
        on_disk = cv2.imread(str(folder / "images" / f"{i:03d}.png"))[:, :, ::-1]
        np.testing.assert_array_equal(on_disk, collected.images[i])
        assert "predictions" not in task  # nothing to pre-annotate
    assert not [p for p in folder.rglob("*") if ".tmp-" in p.name]


def test_predictions_are_pre_annotated_only_on_requested_pixels(toy, tmp_path):
    collected, _ = toy
    rng = np.random.default_rng(1)
    predicted = rng.integers(0, 6, (N, H, W)).astype(np.uint8)
    requested = rng.random((N, H, W)) < 0.3
    requested[2] = False  # an image with no requested pixel: no marker layer
    labelstudio.export(collected, tmp_path, CLASSES, predicted, requested)
    tasks = json.loads((tmp_path / "tasks.json").read_text())
    assert "predictions" not in tasks[2]  # no requested pixel: nothing to show
    for i, task in enumerate(tasks[:2]):
        (prediction,) = task["predictions"]
        assert prediction["model_version"] == "ippal"
        shown = np.full((H, W), 255, np.uint8)
        marked = None
        for r in prediction["result"]:
            mask = brush_rle.rle_to_mask(r["value"]["rle"], r["original_height"], r["original_width"])
            if r["from_name"] == "requested":
                marked = mask
            else:
                assert not (shown[mask] != 255).any()  # regions do not overlap
                shown[mask] = CLASSES.names.index(r["value"]["brushlabels"][0])
        np.testing.assert_array_equal(shown, np.where(requested[i], predicted[i], 255))
        np.testing.assert_array_equal(marked, requested[i])
    # Without requested pixels the whole prediction is the pre-annotation.
    labelstudio.export(collected, tmp_path, CLASSES, predicted)
    (result,) = [t["predictions"][0]["result"] for t in json.loads((tmp_path / "tasks.json").read_text())][:1]
    assert {r["from_name"] for r in result} == {"label"}
    assert sum(int(brush_rle.rle_to_mask(r["value"]["rle"], H, W).sum()) for r in result) == H * W
    with pytest.raises(ValueError, match=r"requested must be \(3, 12, 10\) bool"):
        labelstudio.export(collected, tmp_path, CLASSES, predicted, requested.astype(np.uint8))


# --------------------------------------------------------------------------- import
def test_import_round_trip(exported, caplog):
    collected, truth, folder, tasks = exported
    export = annotate(tasks, truth, CLASSES)
    # A marker region of the requested layer and a skipped second annotation are not read.
    export[0]["annotations"][0]["result"].append(
        labelstudio.brush_region("m", labelstudio.REQUESTED, labelstudio.REQUESTED, np.ones((H, W), bool))
    )
    export[0]["annotations"].append({"id": 999, "result": [], "was_cancelled": True, "updated_at": "2027-01-01"})
    _write(folder, export)
    labelled = labelstudio.import_labels(collected, folder, CLASSES)
    np.testing.assert_array_equal(labelled.labels, truth)
    np.testing.assert_array_equal(labelled.images, collected.images)
    assert labelled.records[2] == {
        "pose": [2.0, 2.0, 16.0],
        "labelled_by": "human",
        "labelstudio": {"task": 3, "annotation": 102},
    }


def test_ground_truth_annotation_wins_and_overlaps_become_do_not_know(exported, caplog):
    collected, truth, folder, tasks = exported
    export = annotate(tasks, truth, CLASSES)
    other = annotate(tasks, (truth + 1) % 6, CLASSES)[0]["annotations"][0]
    export[0]["annotations"] = [
        {**other, "id": 7, "ground_truth": True, "updated_at": "2020-01-01"},
        *export[0]["annotations"],
    ]
    # Image 1: pixel (5, 5) painted as building on top of its own class.
    extra = np.zeros((H, W), bool)
    extra[5, 5] = True
    building = 1 if truth[1, 5, 5] != 1 else 2
    export[1]["annotations"][0]["result"].append(labelstudio.brush_region("x", "label", CLASSES.names[building], extra))
    _write(folder, export)
    with caplog.at_level(logging.WARNING):
        labelled = labelstudio.import_labels(collected, folder, CLASSES)
    np.testing.assert_array_equal(labelled.labels[0], (truth[0] + 1) % 6)
    expected = truth[1].copy()
    expected[5, 5] = CLASSES.ignore_index
    np.testing.assert_array_equal(labelled.labels[1], expected)
    assert "task 2 (image 001): 1 px are painted with two or more classes" in caplog.text


def test_missing_export_and_unlabelled_tasks_stop_the_stage(exported):
    collected, truth, folder, tasks = exported
    with pytest.raises(LabelsMissing, match=r"export.json not found: no Label Studio export yet\. .*label_config.xml"):
        labelstudio.import_labels(collected, folder, CLASSES)
    export = annotate(tasks, truth, CLASSES)
    export[1]["annotations"] = []
    export[2]["annotations"][0]["was_cancelled"] = True
    _write(folder, export)
    with pytest.raises(LabelsMissing, match=r"2 of 3 tasks have no submitted annotation: task 2 \(image 001\), task 3"):
        labelstudio.import_labels(collected, folder, CLASSES)


def _bad(export, case):
    """Break a correct export in one way."""
    result = export[1]["annotations"][0]["result"][0]
    if case == "wrong size":
        result["original_width"] = W + 2
    elif case == "unknown label":
        result["value"]["brushlabels"] = ["road"]
    elif case == "two labels":
        result["value"]["brushlabels"] = ["car", "tree"]
    elif case == "other tool":
        result.update(type="rectanglelabels", from_name="box")
    elif case == "bad rle":
        result["value"]["rle"] = result["value"]["rle"][:7]
    elif case == "missing task":
        del export[2]
    elif case == "second task":
        export.append(copy.deepcopy(export[0]))
    elif case == "unknown id":
        export[2]["data"]["ippal_id"] = "007"
    elif case == "digest":
        export[1]["data"]["ippal_sha256"] = "0" * 64
    elif case == "embedded image":
        other = np.zeros((H, W, 3), np.uint8)
        export[1]["data"]["image"] = (
            "data:image/png;base64," + base64.b64encode(cv2.imencode(".png", other)[1]).decode()
        )
    elif case == "json-min":
        del export[1]["annotations"]
    elif case == "not a list":
        return {"tasks": export}
    return export


BAD = {
    "wrong size": r"task 2 \(image 001\), annotation 101: result 0 was drawn on a 12x12 px image but the mission's "
    r"image is 10x12 px",
    "unknown label": r"task 2 \(image 001\), annotation 101: result 0: unknown label 'road'; the classes are "
    r"impervious, building",
    "two labels": r"result 0: expected exactly one label name in 'brushlabels', got \['car', 'tree'\]",
    "other tool": r"result 0 is a 'rectanglelabels' of control 'box'; expected brush labels of control 'label'",
    "bad rle": r"task 2 \(image 001\), annotation 101, result 0: brush mask 'rle' is truncated",
    "missing task": r"export.json: 1 of 3 images have no task: 002; expected one task per image",
    "second task": r"export.json: task 1 \(image 000\): image 000 has a second task \(task 1 \(image 000\)\)",
    "unknown id": r"task 3 \(image 007\): no image of this mission has the id '007' \(expected ids 000..002",
    "digest": r"task 2 \(image 001\): label refused: its image's SHA-256 is not the mission's image of this id",
    "embedded image": r"task 2 \(image 001\): label refused: the image embedded in the task is not the mission's image",
    "json-min": r"task 2 \(image 001\) has no 'annotations' list: expected Label Studio's JSON export \(not JSON-MIN\)",
    "not a list": r"export.json: expected Label Studio's JSON export: a list of tasks",
}


@pytest.mark.parametrize("case", list(BAD))
def test_each_bad_export_gives_a_clear_error(exported, case):
    collected, truth, folder, tasks = exported
    _write(folder, _bad(annotate(tasks, truth, CLASSES), case))
    before = sorted(p.name for p in folder.rglob("*"))
    with pytest.raises(DataError, match=BAD[case]) as info:
        labelstudio.import_labels(collected, folder, CLASSES)
    assert str(folder / "export.json") in str(info.value)
    assert sorted(p.name for p in folder.rglob("*")) == before  # nothing written


def test_a_new_mission_refuses_the_old_export(exported):
    """The mission flown again (other images under the same ids): the old export's labels are refused."""
    collected, truth, folder, tasks = exported
    _write(folder, annotate(tasks, truth, CLASSES))
    flown_again = ImageSet(collected.images[::-1].copy(), None, collected.records[::-1])
    labelstudio.export(flown_again, folder, CLASSES)
    with pytest.raises(DataError, match=r"task 1 \(image 000\): label refused: its image's SHA-256"):
        labelstudio.import_labels(flown_again, folder, CLASSES)


def test_the_label_stage_exports_stops_and_imports_the_export(tmp_path):
    """``label@0`` with ``labelling.tool=labelstudio``: export and stop, then import Label Studio's export."""
    from ippal.pipeline import label

    collected, truth = make_mission(tmp_path, CLASSES)
    params = compose_params(
        ["experiment=tiny", "tracking.enabled=false", "labelling.mode=human", "labelling.tool=labelstudio"]
    )
    with pytest.raises(LabelsMissing, match=r"mission_00/export.json not found: no Label Studio export yet"):
        label.run(params, tmp_path, 0)
    folder = tmp_path / "labelling" / "mission_00"
    assert not (tmp_path / "data/labelled/labelled_00").exists()
    _write(folder, annotate(json.loads((folder / "tasks.json").read_text()), truth, CLASSES))
    result = label.run(params, tmp_path, 0)
    assert (result["new"], result["total"], result["cost"]["human_pixels"]) == (3, 3, truth.size)
    labelled = ImageSet.load(tmp_path / "data/labelled/labelled_00", require_labels=True)
    np.testing.assert_array_equal(labelled.labels, truth)
    assert labelled.records[0]["labelled_by"] == "human" and labelled.records[0]["pose"] == collected.records[0]["pose"]


def test_an_empty_mission_needs_no_export(tmp_path):
    empty = ImageSet.empty((H, W), labelled=False)
    labelstudio.export(empty, tmp_path, CLASSES)
    assert json.loads((tmp_path / "tasks.json").read_text()) == []
    assert labelstudio.import_labels(empty, tmp_path, CLASSES).labels.shape == (0, H, W)


def test_the_api_command_says_what_is_missing(exported, monkeypatch, caplog):
    """No token, an unreachable server, a folder never exported: an error line and exit status 1."""
    from ippal.labelling import labelstudio_api
    from tests.integration.servers import free_port

    pytest.importorskip("requests", reason="the labelstudio extra is not installed")
    _, _, folder, _ = exported
    monkeypatch.delenv("LABEL_STUDIO_API_KEY", raising=False)
    cases = [
        ([], "no API token: pass --token or set LABEL_STUDIO_API_KEY"),
        (["--token", "t0ken1", "--url", f"http://127.0.0.1:{free_port()}"], "not reachable (POST /api/projects)"),
    ]
    for extra, message in cases:
        caplog.clear()
        with pytest.raises(SystemExit) as info:
            labelstudio_api.main(["upload", str(folder), *extra])
        assert info.value.code == 1 and message in caplog.text
    with pytest.raises(DataError, match=r"never/label_config.xml: not found: run the label stage first"):
        labelstudio_api.upload(folder.parent / "never", labelstudio_api.LabelStudio("http://127.0.0.1:1", "t0ken1"))

"""The Label Studio round trip against a real server: export, import through the API, annotate, export, ``label@0``.

Needs a Label Studio installation (its own venv: it pins numpy<2.3, docs/labelling.md#label-studio) and
the ``labelstudio`` extra; set ``IPPAL_LABEL_STUDIO`` to its ``label-studio`` executable. Skipped, saying
why, without them.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from ippal.core.imageset import ImageSet
from ippal.labelling import brush_rle, labelstudio
from ippal.labelling.human import LabelsMissing
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from tests.conftest import compose_params
from tests.integration.servers import LABEL_STUDIO_ENV, free_port, label_studio_executable, label_studio_server
from tests.labelling.labelstudio_toys import brush_result, make_mission

pytestmark = pytest.mark.slow

CLASSES = ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)
TOKEN = "ippal-test-token-0123456789"


@pytest.fixture(scope="module")
def executable():
    pytest.importorskip("requests", reason="the labelstudio extra is not installed: pip install -e '.[labelstudio]'")
    found = label_studio_executable()
    if found is None:
        pytest.skip(
            f"Label Studio not found: install it in its own venv (python -m venv ls; ls/bin/pip install "
            f"label-studio==1.23.2) and set {LABEL_STUDIO_ENV}=ls/bin/label-studio (docs/labelling.md#label-studio)"
        )
    return found


def test_round_trip_through_a_label_studio_server(executable, tmp_path):
    from ippal.labelling.labelstudio_api import LabelStudio, download, upload
    from ippal.pipeline import label

    root = tmp_path / "project"
    collected, truth = make_mission(root, CLASSES)
    params = compose_params(
        ["experiment=tiny", "tracking.enabled=false", "labelling.mode=human", "labelling.tool=labelstudio"]
    )
    # The stage exports the project and stops until Label Studio's export is there.
    with pytest.raises(LabelsMissing, match="no Label Studio export yet"):
        label.run(params, root, 0)
    folder = root / "labelling" / "mission_00"
    assert (folder / "tasks.json").exists() and (folder / "label_config.xml").exists()
    # Pre-annotations: the network's (here: wrong) classes on the pixels an annotator requests.
    requested = np.zeros(truth.shape, bool)
    requested[:, ::4, ::4] = True
    predicted = ((truth.astype(np.int64) + 1) % 6).astype(np.uint8)
    labelstudio.export(collected, folder, CLASSES, predicted, requested)

    data = tmp_path / "ls-data"
    data.mkdir()
    with label_studio_server(executable, data, free_port(), TOKEN) as url:
        client = LabelStudio(url, TOKEN)
        project = upload(folder, client)
        assert json.loads((folder / "labelstudio.json").read_text()) == {"project": project, "url": url}
        settings = client.request("GET", f"/api/projects/{project}")
        assert settings["model_version"] == "ippal" and settings["show_collab_predictions"]
        tasks = {t["data"]["ippal_id"]: t for t in client.tasks(project)}
        assert sorted(tasks) == ["000", "001", "002"]
        for iid, task in tasks.items():
            i = int(iid)
            # The server kept the pre-annotation: the predicted classes on the requested pixels only.
            (prediction,) = client.request("GET", "/api/predictions", params={"task": task["id"]})
            shown = np.full(truth.shape[1:], 255, np.uint8)
            for r in prediction["result"]:
                mask = brush_rle.rle_to_mask(r["value"]["rle"], r["original_height"], r["original_width"])
                if r["from_name"] == "label":
                    shown[mask] = CLASSES.names.index(r["value"]["brushlabels"][0])
            np.testing.assert_array_equal(shown, np.where(requested[i], predicted[i], 255))
            # The labeller paints the truth (one brush region per class); image 1 is skipped first.
            result = brush_result(truth[i], CLASSES)
            if i == 1:
                client.request(
                    "POST", f"/api/tasks/{task['id']}/annotations", json={"result": [], "was_cancelled": True}
                )
            client.request("POST", f"/api/tasks/{task['id']}/annotations", json={"result": result})
        # Download with a personal access token (a JWT refresh token; Label Studio's default kind).
        personal = client.request("POST", "/api/token/")["token"]
        download(folder, LabelStudio(url, personal))
    labelled = label.run(params, root, 0)
    assert (labelled["new"], labelled["total"], labelled["cost"]["human_pixels"]) == (3, 3, truth.size)
    out = ImageSet.load(root / "data/labelled/labelled_00", require_labels=True)
    np.testing.assert_array_equal(out.labels, truth)
    np.testing.assert_array_equal(out.images, collected.images)
    assert [r["labelled_by"] for r in out.records] == ["human"] * 3
    assert [r["labelstudio"]["task"] for r in out.records] == [tasks[f"{i:03d}"]["id"] for i in range(3)]


def test_our_brush_rle_matches_label_studios_converter(executable, tmp_path):
    """Label Studio's own encoder/decoder (label_studio_sdk.converter.brush, in its venv) agree with ours."""
    python = executable.parent / "python"
    if not python.exists():
        pytest.skip(f"no python beside {executable} to run Label Studio's converter")
    rng = np.random.default_rng(5)
    mask = rng.random((37, 53)) < 0.3
    mask[:10] = True
    np.save(tmp_path / "mask.npy", mask)
    (tmp_path / "ours.json").write_text(json.dumps(brush_rle.mask_to_rle(mask)))
    script = (
        "import json, sys, numpy as np\n"
        "from label_studio_sdk.converter import brush\n"
        "d = sys.argv[1]\n"
        "m = np.load(d + '/mask.npy')\n"
        "ours = json.load(open(d + '/ours.json'))\n"
        "np.save(d + '/decoded.npy', np.reshape(brush.decode_rle(ours), m.shape + (4,))[:, :, 3])\n"
        "json.dump([int(b) for b in brush.mask2rle(m.astype(np.uint8) * 255)], open(d + '/theirs.json', 'w'))\n"
    )
    subprocess.run([str(python), "-c", script, str(tmp_path)], check=True, timeout=120)
    np.testing.assert_array_equal(np.load(tmp_path / "decoded.npy") == 255, mask)
    theirs = json.loads((tmp_path / "theirs.json").read_text())
    np.testing.assert_array_equal(brush_rle.rle_to_mask(theirs, 37, 53), mask)

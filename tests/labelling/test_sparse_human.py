"""Human labelling with a sparse annotator: the export marks the requested pixels, only those are kept."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ippal.core.imageset import ImageSet
from ippal.labelling.human import LabelsMissing
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from tests.conftest import compose_params
from tests.labelling.labelstudio_toys import make_mission

CLASSES = ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)


def test_only_the_requested_pixels_of_a_human_label_are_kept(tmp_path):
    from ippal.pipeline import label

    _, truth = make_mission(tmp_path, CLASSES)
    params = compose_params(
        ["experiment=tiny", "tracking.enabled=false", "labelling.mode=human", "annotator=random", "annotator.pixels=20"]
    )
    with pytest.raises(LabelsMissing):
        label.run(params, tmp_path, 0)
    folder = tmp_path / "labelling" / "mission_00"
    requested = np.stack(
        [cv2.imread(str(folder / "requested" / f"{i:03d}.png"), cv2.IMREAD_GRAYSCALE) > 0 for i in range(3)]
    )
    assert (requested.reshape(3, -1).sum(axis=1) == 20).all()
    for i, lab in enumerate(truth):  # the person paints the whole image; only the requested pixels count
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), CLASSES.colourise(lab)[:, :, ::-1])
    result = label.run(params, tmp_path, 0)
    labelled = ImageSet.load(tmp_path / "data/labelled/labelled_00", require_labels=True)
    np.testing.assert_array_equal(labelled.labels, np.where(requested, truth, CLASSES.ignore_index))
    assert [r["human_pixels"] for r in labelled.records] == [20, 20, 20] == [r["clicks"] for r in labelled.records]
    assert result["cost"]["human_pixels"] == 60 and labelled.records[0]["labelled_by"] == "human"

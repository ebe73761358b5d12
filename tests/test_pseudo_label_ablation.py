"""The pseudo-label ablation's replacements (benchmarks/pseudo_label_ablation.py): what each variant trains on."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from tests.conftest import PROJECT_ROOT

_spec = importlib.util.spec_from_file_location(
    "pseudo_label_ablation", PROJECT_ROOT / "benchmarks" / "pseudo_label_ablation.py"
)
ablation = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ablation)

IGNORE = 255


def _toy() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two 4x4 images: truth, one human pixel each, and three pseudo labels in image 0 (one wrong), two in 1."""
    truth = np.array([np.arange(16).reshape(4, 4) % 3, np.full((4, 4), 2)], np.uint8)
    truth[1, 3, 3] = IGNORE  # a pixel with no true class
    human = np.full_like(truth, IGNORE)
    human[0, 0, 0], human[1, 0, 0] = truth[0, 0, 0], truth[1, 0, 0]
    pseudo = np.full_like(truth, IGNORE)
    pseudo[0, 1, 1], pseudo[0, 2, 2], pseudo[0, 3, 3] = truth[0, 1, 1], truth[0, 2, 2], (truth[0, 3, 3] + 1) % 3
    pseudo[1, 0, 1], pseudo[1, 1, 0] = 2, 0
    return pseudo, human, truth


def test_as_run_and_none() -> None:
    pseudo, human, truth = _toy()
    rng = np.random.default_rng(0)
    assert ablation.replaced_pseudo_labels(pseudo, human, truth, "as_run", IGNORE, rng) is pseudo
    assert ablation.replaced_pseudo_labels(pseudo, human, truth, "none", IGNORE, rng) is None


def test_oracle_keeps_the_pixels_and_corrects_their_class() -> None:
    pseudo, human, truth = _toy()
    out = ablation.replaced_pseudo_labels(pseudo, human, truth, "oracle", IGNORE, np.random.default_rng(0))
    np.testing.assert_array_equal(out != IGNORE, pseudo != IGNORE)
    chosen = pseudo != IGNORE
    np.testing.assert_array_equal(out[chosen], truth[chosen])
    assert (pseudo[chosen] != truth[chosen]).sum() == 2  # the toy had two wrong ones, now right


def test_oracle_random_draws_as_many_true_pixels_per_image_away_from_human_labels() -> None:
    pseudo, human, truth = _toy()
    out = ablation.replaced_pseudo_labels(pseudo, human, truth, "oracle_random", IGNORE, np.random.default_rng(3))
    labelled = out != IGNORE
    assert labelled.reshape(2, -1).sum(axis=1).tolist() == [3, 2]
    np.testing.assert_array_equal(out[labelled], truth[labelled])
    assert not (labelled & (human != IGNORE)).any()
    assert not labelled[1, 3, 3]  # never a pixel without a true class
    again = ablation.replaced_pseudo_labels(pseudo, human, truth, "oracle_random", IGNORE, np.random.default_rng(3))
    np.testing.assert_array_equal(out, again)


def test_oracle_random_takes_what_there_is_when_an_image_has_too_few_free_pixels() -> None:
    pseudo, human, truth = _toy()
    pseudo[1] = 0  # every pixel of image 1 pseudo-labelled: 16 wanted, 14 free with a true class
    out = ablation.replaced_pseudo_labels(pseudo, human, truth, "oracle_random", IGNORE, np.random.default_rng(0))
    assert int((out[1] != IGNORE).sum()) == 14


def test_oracle_all_labels_every_pixel_without_a_human_label() -> None:
    pseudo, human, truth = _toy()
    out = ablation.replaced_pseudo_labels(pseudo, human, truth, "oracle_all", IGNORE, np.random.default_rng(0))
    np.testing.assert_array_equal(out, np.where(human == IGNORE, truth, IGNORE))
    assert int((out != IGNORE).sum()) == 2 * 16 - 2 - 1  # all but the two human pixels and the one without truth


def test_human_labels_move_to_as_many_random_true_pixels_per_image() -> None:
    _, human, truth = _toy()
    human[0, 1, 2] = truth[0, 1, 2]  # image 0: two human pixels, image 1: one
    out = ablation.resampled_human_labels(human, truth, IGNORE, np.random.default_rng(5))
    labelled = out != IGNORE
    assert labelled.reshape(2, -1).sum(axis=1).tolist() == [2, 1]
    np.testing.assert_array_equal(out[labelled], truth[labelled])
    assert not labelled[1, 3, 3]
    draws = [ablation.resampled_human_labels(human, truth, IGNORE, np.random.default_rng(s)) for s in range(20)]
    assert len({d.tobytes() for d in draws}) > 1, "the pixels are drawn, not fixed"


def test_oracle_variants_need_pseudo_labels() -> None:
    _, human, truth = _toy()
    with pytest.raises(ValueError, match="no pseudo labels"):
        ablation.replaced_pseudo_labels(None, human, truth, "oracle", IGNORE, np.random.default_rng(0))
    assert ablation.replaced_pseudo_labels(None, human, truth, "as_run", IGNORE, np.random.default_rng(0)) is None


def test_unknown_variant_is_named() -> None:
    pseudo, human, truth = _toy()
    with pytest.raises(ValueError, match="'flip'"):
        ablation.replaced_pseudo_labels(pseudo, human, truth, "flip", IGNORE, np.random.default_rng(0))


def test_class_shares() -> None:
    labels = np.array([[0, 0, 1, IGNORE]], np.uint8)
    assert ablation.class_shares(labels, IGNORE, 3) == [
        pytest.approx(2 / 3, abs=1e-4),
        pytest.approx(1 / 3, abs=1e-4),
        0.0,
    ]


def test_rechosen_human_labels_ask_the_annotator_again_per_mission(tmp_path, monkeypatch) -> None:
    """Two missions of two 4x4 images; the top-2 entropy pixels of each image, answered with the truth."""
    from omegaconf import OmegaConf

    from ippal.core.imageset import ImageSet
    from ippal.mission.predictions import MissionPredictions
    from ippal.pipeline.layout import Layout

    monkeypatch.setattr(ablation, "FINAL", 1)
    params = OmegaConf.create(
        {
            "seed": 0,
            "annotator": {
                "_target_": "ippal.labelling.annotators.UncertainPixels",
                "name": "uncertainty",
                "fraction": 0.125,
                "pixels": None,
                "score": "entropy",
                "pool_fraction": 0.0,
            },
        }
    )
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (4, 4, 4, 3), dtype=np.uint8)
    entropy = rng.random((4, 4, 4)).astype(np.float32)
    for i in range(2):
        folder = Layout(tmp_path).mission(i)
        ImageSet(images[2 * i : 2 * i + 2]).save(folder / "collected")
        zeros = np.zeros((2, 4, 4), np.float32)
        MissionPredictions(np.zeros((2, 4, 4), np.uint8), entropy[2 * i : 2 * i + 2], zeros, 3, "bald").write_into(
            folder / "predictions"
        )
    labelled = ImageSet(images, np.full((4, 4, 4), IGNORE, np.uint8))
    truth = rng.integers(0, 3, (4, 4, 4), dtype=np.uint8)
    out = ablation.rechosen_human_labels(tmp_path, params, labelled, truth, IGNORE)
    for k in range(4):
        top2 = np.argsort(entropy[k].ravel())[-2:]
        expected = np.full(16, IGNORE, np.uint8)
        expected[top2] = truth[k].ravel()[top2]
        np.testing.assert_array_equal(out[k].ravel(), expected, err_msg=f"image {k}")


def _job(root, name: str, annotator: str, pseudo: bool, labelled: bool = True, finished: bool = True):
    """A job folder as a study sweep leaves it: job.json, metrics/summary.json, params.yaml, labelled_09."""
    from omegaconf import OmegaConf

    from ippal.pipeline.layout import Layout

    job = root / name
    (job / "metrics").mkdir(parents=True)
    params = {
        "seed": 0,
        "planner": {"name": "cmaes"},
        "annotator": {"name": annotator},
        "labelling": {"pseudo_labels": {"enabled": pseudo}},
        "dataset": {"name": "toyworld"},
    }
    OmegaConf.save(OmegaConf.create(params), job / "params.yaml")
    if finished:
        (job / "job.json").write_text("{}")
        (job / "metrics" / "summary.json").write_text("{}")
    if labelled:
        folder = Layout(job).labelled(ablation.FINAL)
        folder.mkdir(parents=True)
        (folder / "manifest.json").write_text("{}")
    return job


def test_standard_jobs_take_finished_random_and_uncertainty_jobs_with_their_labelled_sets(tmp_path) -> None:
    made = {
        "random-pseudo": _job(tmp_path, "0-random-pseudo", "random", True),
        "uncertainty-pseudo": _job(tmp_path, "1-uncertainty-pseudo", "uncertainty", True),
        "random-alone": _job(tmp_path, "2-random-alone", "random", False),
        "uncertainty-alone": _job(tmp_path, "3-uncertainty-alone", "uncertainty", False),
    }
    _job(tmp_path, "4-dense", "dense", False)  # not an annotator of the ablation
    _job(tmp_path, "5-restored", "random", True, labelled=False)  # results only
    _job(tmp_path, "6-running", "uncertainty", False, finished=False)
    sets = ablation.standard_jobs(tmp_path)
    assert sets["all"] == sorted(made.values())
    assert sets["pseudo"] == [made["random-pseudo"], made["uncertainty-pseudo"]]
    assert sets["alone"] == [made["random-alone"], made["uncertainty-alone"]]
    assert sets["alone uncertainty"] == [made["uncertainty-alone"]]


def test_standard_variants_are_the_settings_measured_on_the_synthetic_world() -> None:
    """Each committed synthetic variant is one STANDARD entry: its settings, on its set of jobs."""
    committed = ablation.RESULTS / "synthetic"
    folders = sorted(p.name for p in committed.iterdir() if p.is_dir())
    assert folders == sorted(v[0] for v in ablation.STANDARD)
    wanted = {
        "all": lambda r: True,
        "pseudo": lambda r: r.get("pseudo_enabled", True),
        "alone": lambda r: not r.get("pseudo_enabled", True),
        "alone uncertainty": lambda r: not r.get("pseudo_enabled", True) and r["annotator"] == "uncertainty",
    }
    as_run = [json.loads(f.read_text()) for f in sorted((committed / "as_run").glob("*.json"))]
    for variant, how, human_how, overrides, which in ablation.STANDARD:
        records = [json.loads(f.read_text()) for f in sorted((committed / variant).glob("*.json"))]
        assert {(r["labels"], r.get("human", "as_run"), tuple(r["overrides"])) for r in records} == {
            (how, human_how, overrides)
        }, variant
        assert sorted(r["job"] for r in records) == sorted(r["job"] for r in as_run if wanted[which](r)), variant


def test_a_folder_that_is_not_a_finished_job_is_named(tmp_path) -> None:
    job = _job(tmp_path, "0-running", "random", True, finished=False)
    with pytest.raises(SystemExit, match="0-running: not a finished job folder"):
        ablation.measure(job, "as_run", "as_run", "as_run", [])


def test_a_variant_name_measured_with_another_setting_is_refused(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(ablation, "RESULTS", tmp_path / "results")
    done = tmp_path / "results" / "toyworld" / "weight" / "cmaes-random-s1.json"
    done.parent.mkdir(parents=True)
    done.write_text(json.dumps({"labels": "as_run", "human": "as_run", "overrides": ["train.pseudo_label_weight=0.5"]}))
    job = _job(tmp_path, "0-random", "random", True)
    with pytest.raises(SystemExit, match="give this setting a variant name of its own"):
        ablation.measure(job, "weight", "as_run", "as_run", ["train.pseudo_label_weight=0.25"])


def test_a_set_without_key_value_is_named(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(ablation, "RESULTS", tmp_path / "results")
    job = _job(tmp_path, "0-random", "random", True)
    with pytest.raises(SystemExit, match="expected KEY=VALUE"):
        ablation.measure(job, "weight", "as_run", "as_run", ["train.pseudo_label_weight"])


def test_standard_refuses_a_missing_sweep_folder_and_other_options(tmp_path) -> None:
    with pytest.raises(SystemExit, match="not a folder"):
        ablation.run_standard([tmp_path / "absent"])
    with pytest.raises(SystemExit, match="no finished job"):
        ablation.run_standard([tmp_path])
    with pytest.raises(SystemExit):
        ablation.main(["--standard", "--variant", "x", str(tmp_path)])

"""The re-training spread benchmark's bookkeeping (benchmarks/retrain_spread.py): superset losses, which
variant a variant is paired with, and the class shares of a labelled set."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from ippal.core.imageset import ImageSet
from tests.conftest import PROJECT_ROOT

_spec = importlib.util.spec_from_file_location("retrain_spread", PROJECT_ROOT / "benchmarks" / "retrain_spread.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _record(iteration: int, seed: int, miou: float, md5: str, overrides: list[str]) -> dict:
    return {"iteration": iteration, "seed": seed, "labelled_md5": md5, "overrides": overrides, "x": {"miou": miou}}


def _variant(mious: dict[int, list[float]], md5s: dict[int, str], overrides: list[str]) -> dict:
    return {i: {s: _record(i, s, m, md5s[i], overrides) for s, m in enumerate(values)} for i, values in mious.items()}


def test_superset_losses_compare_every_seed_pair_of_consecutive_iterations() -> None:
    # i0 -> i1: pairs (0.60, 0.55) lose 0.05, (0.60, 0.59) 0.01, (0.58, 0.55) 0.03, (0.58, 0.59) -0.01;
    # i1 -> i3 is not consecutive and is left out.
    data = _variant({0: [0.60, 0.58], 1: [0.55, 0.59], 3: [0.10, 0.10]}, {0: "a", 1: "b", 3: "c"}, [])
    bad, pairs, mean = bench.superset_losses(data, "x")
    assert (bad, pairs) == (2, 4)
    assert mean == pytest.approx((0.05 + 0.01 + 0.03 - 0.01) / 4)


def test_a_variant_is_paired_with_the_plain_variant_of_its_own_labelled_sets() -> None:
    old_sets, new_sets = {5: "f1", 6: "f2"}, {5: "n1", 6: "n2"}
    data = {
        "baseline": _variant({5: [0.5, 0.5], 6: [0.5, 0.5]}, old_sets, []),
        "default_run": _variant({5: [0.6, 0.6], 6: [0.6, 0.6]}, new_sets, []),
        "inverse_old": _variant({5: [0.4, 0.4]}, old_sets, ["train.class_weighting=inverse"]),
        "inverse_new": _variant({5: [0.7, 0.7], 6: [0.7]}, new_sets, ["train.class_weighting=inverse"]),
    }
    assert bench.reference_of("inverse_new", data) == "default_run"  # same iteration numbers, other sets
    assert bench.reference_of("inverse_old", data) == "baseline"
    assert bench.reference_of("default_run", data) is None  # a plain variant is a reference itself
    pairs = bench._by_set_and_seed(data["inverse_new"]).keys() & bench._by_set_and_seed(data["default_run"]).keys()
    assert sorted(pairs) == [("n1", 0), ("n1", 1), ("n2", 0)]


def test_a_variant_with_other_labels_is_not_a_plain_variant() -> None:
    """Re-training the same sets with some pixels ignored keeps their md5 and no overrides: it pairs with the
    plain variant and is never taken as one."""
    sets = {1: "s1", 2: "s2"}
    relabelled = _variant({1: [0.6, 0.6], 2: [0.6, 0.6]}, sets, [])
    for runs in relabelled.values():
        for record in runs.values():
            record["labels"] = "pixels of MEADOW, CROP ignored"
    data = {
        "default_run": _variant({1: [0.5, 0.5]}, sets, []),
        "ignore_meadow_crop": relabelled,
        "steps600": _variant({1: [0.55, 0.55], 2: [0.55, 0.55]}, sets, ["train.max_steps=600"]),
    }
    assert bench.overrides_of(relabelled) == ["labels: pixels of MEADOW, CROP ignored"]
    assert bench.reference_of("ignore_meadow_crop", data) == "default_run"
    # The relabelled variant shares 4 (set, seed) pairs with steps600, default_run only 2: still no reference.
    assert bench.reference_of("steps600", data) == "default_run"


def test_class_share_counts_labelled_pixels_only() -> None:
    labels = np.array([[[0, 0, 1, 255]], [[2, 255, 0, 0]]], np.uint8)  # 6 labelled pixels: 4 x 0, 1 x 1, 1 x 2
    images = np.zeros((2, 1, 4, 3), np.uint8)
    meta = {"classes": {"names": ["a", "b", "c"], "ignore_index": 255}}
    labelled = ImageSet(images, labels=labels, meta=meta)
    assert bench.class_share(labelled) == pytest.approx({"a": 4 / 6, "b": 1 / 6, "c": 1 / 6}, abs=1e-6)  # 6 decimals


def test_a_labelled_set_without_a_dvc_lock_is_named_by_its_files(tmp_path) -> None:
    """In a sweep job's folder (no dvc.lock) a set's md5 comes from its files, so re-trainings of one set
    still pair; another label makes another set."""
    labels = np.zeros((2, 8, 8), np.uint8)
    ImageSet(np.zeros((2, 8, 8, 3), np.uint8), labels).save(tmp_path / "a")
    ImageSet(np.zeros((2, 8, 8, 3), np.uint8), labels.copy()).save(tmp_path / "b")
    labels[0, 0, 0] = 1
    ImageSet(np.zeros((2, 8, 8, 3), np.uint8), labels).save(tmp_path / "c")
    a, b, c = (bench._files_md5(tmp_path / name) for name in "abc")
    assert a == b and a != c and a.startswith("files:")


def test_a_finished_result_of_another_labelled_set_is_refused(tmp_path) -> None:
    """A variant's folder holds one run's sets: a result of another run's set under the same name would be
    taken as done and paired wrongly, so it stops the measurement, naming the file."""
    target = tmp_path / "i01_s0.json"
    target.write_text('{"labelled_md5": "files:aaa"}')
    bench.refuse_another_set(target, "files:aaa", "labelled_01 of run")  # the same set: kept
    with pytest.raises(SystemExit, match=r"i01_s0.json: measured on another labelled set \(files:aaa\)"):
        bench.refuse_another_set(target, "files:bbb", "labelled_01 of run")


def test_rehearsal_adds_the_same_pre_training_images_to_every_set(tmp_path) -> None:
    from ippal.pipeline.layout import Layout

    meta = {"classes": {"names": ["a", "b"], "ignore_index": 255}}
    pretrain = ImageSet(
        np.arange(5, dtype=np.uint8).reshape(5, 1, 1, 1).repeat(3, axis=3), np.ones((5, 1, 1), np.uint8), meta=meta
    )
    pretrain.save(Layout(tmp_path).set("pretrain"))
    what, add = bench.rehearsal(tmp_path, 2)
    assert what == "plus 2 pre-training images (rehearsal)"
    labelled = ImageSet(np.full((3, 1, 1, 3), 9, np.uint8), np.zeros((3, 1, 1), np.uint8), meta=meta)
    first, second = add(labelled), add(labelled.subset([0]))
    assert len(first) == 5 and len(second) == 3
    assert first.images[:3, 0, 0, 0].tolist() == [9, 9, 9]  # the labelled set first, unchanged
    added = first.images[3:, 0, 0, 0].tolist()
    assert added == second.images[1:, 0, 0, 0].tolist() and len(set(added)) == 2 and set(added) <= set(range(5))
    assert first.labels[3:].tolist() == [[[1]], [[1]]]
    with pytest.raises(SystemExit, match="--rehearse 6: expected 1 to 5"):
        bench.rehearsal(tmp_path, 6)


def test_variants_of_different_worlds_get_their_own_class_tables() -> None:
    def variant(classes: list[str]) -> dict:
        return {0: {0: {"deterministic": {"per_class_iou": dict.fromkeys(classes, 0.5)}}}}

    data = {"a": variant(["car", "tree"]), "b": variant(["water", "land"]), "c": variant(["tree", "car"])}
    assert bench.class_sets(data, "deterministic") == {("car", "tree"): ["a", "c"], ("land", "water"): ["b"]}

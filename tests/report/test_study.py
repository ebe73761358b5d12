"""Study reports from committed job records: statistics checked against values computed by hand."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from ippal.core.errors import DataError
from ippal.report import comparison, study
from ippal.report.records import collect, load_records, record_of
from ippal.report.sweep import write_report
from tests.conftest import PROJECT_ROOT, compose_params

FIXTURE = PROJECT_ROOT / "tests" / "fixtures" / "study_small"
"""coverage / bald_mc, cmaes / bald_mc and cmaes / random, seeds 0-2 (curves in the job files; the
values below are those curves worked out by hand)."""

T_975_2 = 4.302652729911275
"""Student's t quantile 0.975 with 2 degrees of freedom (tables: 4.303)."""


def ci(values: list[float]) -> tuple[float, float]:
    """Mean and 95 % t half width of three values, sample std (ddof = 1)."""
    m = sum(values) / 3
    s = math.sqrt(sum((v - m) ** 2 for v in values) / 2)
    return m, T_975_2 * s / math.sqrt(3)


# Mean mIoU over the common range [0, 90] (the cmaes / random jobs end at 90 images), trapezoids on the
# measured points, the value at 90 interpolated between the points around it.
AUC = {
    "coverage / bald_mc": [(17.5 + 17.6) / 90, (18 + 17.76) / 90, (17 + 16.48) / 90],
    "cmaes / bald_mc": [(16 + 22 + 6.025) / 90, (15.2 + 20.4 + 5.65) / 90, (15.6 + 19.4 + 5.0125) / 90],
    "cmaes / random": [(9.75 + 12 + 14.4) / 90, (9.9 + 11.4 + 13.35) / 90, (9.15 + 11.25 + 13.65) / 90],
}
FINAL = {
    "coverage / bald_mc": [0.51, 0.52, 0.48],
    "cmaes / bald_mc": [0.62, 0.60, 0.58],
    "cmaes / random": [0.51, 0.49, 0.47],
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study") / "study_small"
    shutil.copytree(FIXTURE, folder)
    summary = study.build(folder)
    return folder, summary


def test_groups_means_and_intervals_over_seeds(built):
    _, summary = built
    assert summary["jobs"] == 9 and summary["seeds"] == [0, 1, 2]
    assert summary["common_range"] == [0.0, 90.0]
    assert summary["varying"] == {"planner": ["cmaes", "coverage"], "acquisition": ["bald_mc", "random"]}
    assert set(summary["groups"]) == set(AUC)
    for name, g in summary["groups"].items():
        for key, expected in (("auc_miou", AUC[name]), ("final_miou", FINAL[name])):
            mean, half = ci(expected)
            assert g[key]["mean"] == pytest.approx(mean), (name, key)
            assert g[key]["half"] == pytest.approx(half), (name, key)
            assert g[key]["ci95"] == pytest.approx([mean - half, mean + half])
            assert g[key]["n"] == 3


def test_paired_differences_against_coverage_and_the_random_control(built):
    groups = built[1]["groups"]
    cmaes = groups["cmaes / bald_mc"]
    assert cmaes["vs_reference"]["group"] == "coverage / bald_mc"
    mean, half = ci([0.62 - 0.51, 0.60 - 0.52, 0.58 - 0.48])
    assert cmaes["vs_reference"]["final_miou"]["mean"] == pytest.approx(mean)
    assert cmaes["vs_reference"]["final_miou"]["half"] == pytest.approx(half)
    mean, half = ci([a - b for a, b in zip(AUC["cmaes / bald_mc"], AUC["cmaes / random"], strict=True)])
    assert cmaes["vs_control"]["group"] == "cmaes / random"
    assert cmaes["vs_control"]["auc_miou"]["mean"] == pytest.approx(mean)
    assert cmaes["vs_control"]["auc_miou"]["half"] == pytest.approx(half)
    assert cmaes["vs_control"]["auc_miou"]["n"] == 3
    # coverage ran with bald_mc only: it is the reference of every acquisition.
    random = groups["cmaes / random"]
    assert random["vs_reference"]["group"] == "coverage / bald_mc" and random["vs_control"] is None
    mean, _ = ci([a - b for a, b in zip(AUC["cmaes / random"], AUC["coverage / bald_mc"], strict=True)])
    assert random["vs_reference"]["auc_miou"]["mean"] == pytest.approx(mean)
    assert groups["coverage / bald_mc"]["vs_reference"] is None


def test_images_to_reach_are_first_measured_points(built):
    groups = built[1]["groups"]
    target = sum(FINAL["coverage / bald_mc"]) / 3  # 0.503
    reach = groups["cmaes / bald_mc"]["to_reach"]
    assert reach["target_miou"] == pytest.approx(target)
    # seed 0 has 0.50 (< 0.503) at 40 images and 0.60 at 80; seed 1: 0.56 at 80; seed 2: 0.58 at 120
    assert reach["per_seed"] == {0: 80.0, 1: 80.0, 2: 120.0} and reach["reached"] == 3
    assert reach["mean_images"] == pytest.approx(280 / 3)
    assert groups["cmaes / random"]["to_reach"]["per_seed"] == {0: 90.0, 1: None, 2: None}
    assert groups["coverage / bald_mc"]["to_reach"]["per_seed"] == {0: 150.0, 1: 150.0, 2: None}


def test_time_and_signal_metrics(built):
    _, summary = built
    seconds = summary["seconds"]
    assert seconds["jobs_total"] == pytest.approx(300 + 320 + 310 + 400 + 380 + 420 + 405 + 385 + 425)
    assert seconds["job_median"] == pytest.approx(385) and seconds["jobs_timed"] == 9
    assert seconds["shared_total"] == pytest.approx(150)  # pre-training and data set, shared by all: once
    signal = summary["groups"]["cmaes / bald_mc"]["signals"]["signal_auroc"]
    mean, half = ci([0.72, 0.68, 0.71])  # per seed the mean of iterations 1-3 (iteration 0 has none)
    assert signal["mean"] == pytest.approx(mean) and signal["half"] == pytest.approx(half)
    assert summary["groups"]["coverage / bald_mc"]["signals"] == {}
    assert summary["groups"]["cmaes / bald_mc"]["mean"][1]["signal_auroc"] == pytest.approx((0.70 + 0.66 + 0.71) / 3)


def test_report_files(built):
    folder, _ = built
    text = (folder / "report.md").read_text()
    mean, half = ci(AUC["cmaes / bald_mc"])
    final, final_half = ci(FINAL["cmaes / bald_mc"])
    assert (
        f"| cmaes / bald_mc | 3 | {mean:.3f} ± {half:.3f} | {final:.3f} ± {final_half:.3f} | 120 | 93 (3/3 seeds"
        in text
    )
    assert "| cmaes / random | 3 |" in text and "not reached" not in text
    assert "0 to 90 images" in text and "Time: 55.8 min of job time in all (9 timed jobs, median 6.4 min" in text
    assert "| group | signal_auroc |" in text
    assert "- **cmaes / bald_mc**: 40 → 0.690, 80 → 0.697, 120 → 0.723" in text  # (0.70 + 0.66 + 0.71) / 3, ...
    assert (folder / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((folder / "report.json").read_text())["groups"]["cmaes / bald_mc"]["seeds"] == [0, 1, 2]


def test_the_fixture_report_is_what_the_committed_records_give(built):
    """The fixture's report files are committed next to its records; they must be rebuilt when either changes."""
    folder, _ = built
    for name in ("report.md", "report.json"):
        assert (folder / name).read_text() == (FIXTURE / name).read_text(), f"rebuild {FIXTURE / name}"


def _fake_job(
    folder: Path, shared: Path, overrides: list[str], curve: list[tuple[int, float]], finished=True, threads=None
):
    from omegaconf import OmegaConf

    (folder / "metrics").mkdir(parents=True)
    (folder / "params.yaml").write_text(OmegaConf.to_yaml(compose_params(overrides)))
    rows = [{"iteration": k, "labelled_images": x, "miou": y} for k, (x, y) in enumerate(curve)]
    (folder / "metrics" / "evaluation.json").write_text(json.dumps({"inference": "deterministic", "iterations": rows}))
    (folder / "metrics" / "summary.json").write_text(json.dumps({"final": {"miou": curve[-1][1]}}))
    model = shared / "data" / "models" / "model_00"
    model.mkdir(parents=True, exist_ok=True)
    (shared / "complete.json").write_text(json.dumps({"stage": "pretrain", "seconds": 61.5}))
    (folder / "data" / "models").mkdir(parents=True)
    (folder / "data" / "models" / "model_00").symlink_to(model)
    if finished:
        record = {"seconds": {"mission@0": 10.5, "evaluate": 2.0}}
        (folder / "job.json").write_text(json.dumps(record if threads is None else {**record, "threads": threads}))


def test_collect_copies_finished_jobs_and_merges_sweeps(tmp_path):
    shared = tmp_path / "sweeps" / "shared" / "pretrain-abc"
    base = ["pretrain.enabled=false"]  # evaluation.inference: the method evaluation.json names
    _fake_job(tmp_path / "sweeps/a/0-coverage", shared, [*base, "planner=coverage"], [(0, 0.3), (20, 0.4)])
    cmaes_overrides = [*base, "planner=cmaes", "seed=1"]
    _fake_job(tmp_path / "sweeps/a/1-cmaes", shared, cmaes_overrides, [(0, 0.3), (10, 0.5)], threads=1)
    _fake_job(tmp_path / "sweeps/a/2-mcts", shared, [*base, "planner=mcts"], [(0, 0.3), (10, 0.5)], finished=False)
    _fake_job(tmp_path / "sweeps/b/5-coverage", shared, [*base, "planner=coverage"], [(0, 0.3), (20, 0.4)], threads=2)
    dest = tmp_path / "docs" / "studies" / "s"
    assert len(collect(tmp_path / "sweeps" / "a", dest)) == 2  # the unfinished mcts job is left out
    collect(tmp_path / "sweeps" / "b", dest)  # the same coverage job from another sweep: one record
    records = load_records(dest)
    assert [r.config["planner"] for r in records] == ["cmaes", "coverage"]
    cmaes = records[0]
    assert cmaes.config["seed"] == 1 and cmaes.config["acquisition"] == "bald_mc"
    assert cmaes.config["evaluation.inference"] == "deterministic" and cmaes.config["pretrain.enabled"] is False
    assert cmaes.config["mission.start"] == "top_left" and cmaes.config["mapping.sensor_rate_hz"] == 0.0
    assert cmaes.seconds == pytest.approx(12.5) and cmaes.shared_seconds == {"pretrain-abc": 61.5}
    assert cmaes.threads == 1 and records[1].threads == 2  # the coverage record of sweep b replaced a's
    assert cmaes.rows == [
        {"iteration": 0, "labelled_images": 0, "miou": 0.3},
        {"iteration": 1, "labelled_images": 10, "miou": 0.5},
    ]
    assert record_of(tmp_path / "sweeps/a/1-cmaes").to_dict() == json.loads(
        next((dest / "jobs").glob("cmaes-*.json")).read_text()
    )
    coverage = next((dest / "jobs").glob("coverage-*.json"))
    before = coverage.read_text()
    shutil.copytree(tmp_path / "sweeps/b/5-coverage", tmp_path / "sweeps/c/7-coverage", symlinks=True)
    collect(tmp_path / "sweeps" / "c", dest)  # the same results under another folder name: the file is kept
    assert coverage.read_text() == before and json.loads(before)["job"] == "5-coverage"
    shutil.rmtree(tmp_path / "sweeps")  # the report needs only the records
    study.main(["--all", str(tmp_path / "docs" / "studies")])
    text = (dest / "report.md").read_text()
    assert "| cmaes / bald_mc | 1 |" in text
    assert "Torch threads per job (CPU results repeat bit for bit only at the same count): 2 (1 job), 1 (1 job)." in (
        text
    )
    assert json.loads((dest / "report.json").read_text())["seconds"]["threads"] == {"2": 1, "1": 1}
    assert "jobs that ran side by side (a parallel launcher, fewer threads each) overlap" in text


def test_collect_keeps_the_job_that_ran_over_its_copy_and_its_restored_twin(tmp_path):
    """A renumbered grid copies a finished job into its new folder beside the old one (sweep.reuse): one sweep
    folder then holds one job two or three times, and the record of the job that ran must win whatever the
    folder names' order (the old rule, the last folder by path, took the copy here)."""
    shared = tmp_path / "sweeps" / "shared" / "pretrain-abc"
    overrides = ["pretrain.enabled=false", "planner=cmaes"]
    sweep = tmp_path / "sweeps" / "a"
    _fake_job(sweep / "0-cmaes-old", shared, overrides, [(0, 0.3), (10, 0.5)], threads=1)
    _fake_job(sweep / "1-cmaes-restored", shared, overrides, [(0, 0.3), (10, 0.5)], threads=2)
    _fake_job(sweep / "2-cmaes-copy", shared, overrides, [(0, 0.3), (10, 0.5)], threads=2)
    for name, key in (("1-cmaes-restored", "restored_from"), ("2-cmaes-copy", "reused_from")):
        job = sweep / name / "job.json"
        job.write_text(json.dumps({**json.loads(job.read_text()), key: "elsewhere"}))
    dest = tmp_path / "out"
    assert len(collect(sweep, dest)) == 1
    (record,) = load_records(dest)
    assert record.threads == 1 and record.reused_from is None
    # The sweep's own report takes the same one job (it refused two jobs of one group with one seed).
    write_report(sweep)
    report = json.loads((sweep / "report.json").read_text())
    assert report["seconds"]["threads"] == {"1": 1}
    shutil.rmtree(sweep / "0-cmaes-old")  # without the original, the restored one before the copy
    shutil.rmtree(dest)
    collect(sweep, dest)
    (record,) = load_records(dest)
    assert record.reused_from is None and record.threads == 2


def test_collect_keeps_the_seeds_platform_over_a_restored_record_of_another_machine(tmp_path):
    """A grid that restores an older grid first can hold, at one seed, the same job twice: restored from a
    record another machine made, and copied from this machine's study (as the dubai planner study did on
    2026-12-25). The other jobs of that seed ran here, so only the copy pairs with them: it must win over the
    restored record, which the provenance order alone would take."""
    shared = tmp_path / "sweeps" / "shared" / "pretrain-abc"
    base = ["pretrain.enabled=false", "seed=1"]
    sweep = tmp_path / "sweeps" / "a"
    here = {"cpu_vendor": "AuthenticAMD", "cpu_model": "AMD EPYC", "machine": "x86_64", "torch": "2.13.0+cpu"}
    other = {**here, "cpu_vendor": "GenuineIntel", "cpu_model": "Intel Xeon"}
    for name, planner, extra in (
        ("0-frontier", "frontier", {"platform": here}),
        ("1-cmaes-restored", "cmaes", {"platform": other, "restored_from": "elsewhere"}),
        ("2-cmaes-copy", "cmaes", {"platform": here, "reused_from": "elsewhere"}),
    ):
        _fake_job(sweep / name, shared, [*base, f"planner={planner}"], [(0, 0.3), (10, 0.5)], threads=1)
        job = sweep / name / "job.json"
        job.write_text(json.dumps({**json.loads(job.read_text()), **extra}))
    assert record_of(sweep / "1-cmaes-restored").platform_key != record_of(sweep / "2-cmaes-copy").platform_key
    dest = tmp_path / "out"
    assert len(collect(sweep, dest)) == 2
    keys = {r.config["planner"]: r.platform_key for r in load_records(dest)}
    assert keys["cmaes"] == keys["frontier"] == record_of(sweep / "0-frontier").platform_key
    # With no job run here at that seed, nothing says which platform the seed is: the restored record wins.
    shutil.rmtree(sweep / "0-frontier")
    shutil.rmtree(dest)
    collect(sweep, dest)
    (record,) = load_records(dest)
    assert record.platform_key == record_of(sweep / "1-cmaes-restored").platform_key


def test_bad_records_are_named(tmp_path):
    with pytest.raises(DataError, match="no job records"):
        load_records(tmp_path)
    (tmp_path / "jobs").mkdir()
    (tmp_path / "jobs" / "x.json").write_text(json.dumps({"config": {"planner": "a"}, "iterations": []}))
    with pytest.raises(DataError, match=r"x\.json: 'config' must hold at least planner, acquisition and seed"):
        load_records(tmp_path)
    with pytest.raises(DataError, match="no finished job"):
        collect(tmp_path, tmp_path / "out")
    job = tmp_path / "sweep" / "0-coverage"
    _fake_job(job, tmp_path / "shared", ["planner=coverage"], [(0, 0.3), (20, 0.4)], threads="two")
    with pytest.raises(DataError, match=r"job\.json: 'threads' must be a whole number >= 1 .*got 'two'"):
        collect(tmp_path / "sweep", tmp_path / "out")


def test_the_report_is_logged_to_mlflow_on_request(tmp_path):
    from mlflow.tracking import MlflowClient

    folder = tmp_path / "study_small"
    shutil.copytree(FIXTURE, folder)
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    study.main([str(folder), "--tracking-uri", uri])
    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("study_small")
    (run,) = client.search_runs([experiment.experiment_id])
    assert run.data.tags["ippal.step"] == "report" and run.info.status == "FINISHED"
    assert run.data.metrics["cmaes_bald_mc/auc_miou"] == pytest.approx(ci(AUC["cmaes / bald_mc"])[0])
    assert "coverage_bald_mc/d_auc_vs_reference" not in run.data.metrics  # the reference itself
    assert {a.path for a in client.list_artifacts(run.info.run_id)} == {"report.md", "report.png", "report.json"}
    assert list(tmp_path.glob("mlartifacts/**/report.md")), "artifacts beside the database"


def test_a_pretrain_seed_tied_to_the_seed_is_no_factor(tmp_path):
    """The study presets set pretrain.seed = seed: such records still group (and pair) across seeds."""
    import json
    import shutil

    from ippal.report.records import load_records

    jobs = tmp_path / "study" / "jobs"
    shutil.copytree(FIXTURE / "jobs", jobs)
    for f in jobs.glob("*.json"):
        record = json.loads(f.read_text())
        record["config"]["pretrain.seed"] = record["config"]["seed"]
        f.write_text(json.dumps(record))
    records = load_records(tmp_path / "study")
    assert {r.config["pretrain.seed"] for r in records} == {"seed"}
    groups = {}
    for r in records:
        groups.setdefault(r.factors(), set()).add(r.seed)
    assert sorted(map(sorted, groups.values())) == [[0, 1, 2]] * 3
    # Not tied in every record (the fixture as committed: pretrain.seed 0 for seeds 0-2): left as it is.
    assert {r.config["pretrain.seed"] for r in load_records(FIXTURE)} == {0}


def test_retrain_losses_count_superset_pairs_losing_more_than_the_threshold():
    from ippal.report.records import JobRecord

    def record(name: str, miou: list[float | None]) -> JobRecord:
        rows = [{"labelled_images": 20 * k, "miou": v} for k, v in enumerate(miou)]
        return JobRecord(name, {"planner": "cmaes", "acquisition": "bald_mc", "seed": 0}, rows)

    records = [
        record("a", [0.30, 0.50, 0.47, 0.49, 0.46]),  # 0 -> 1 is pre-training: not a pair; then 2 of 3 lose 0.03
        record("b", [0.30, 0.10, 0.45, 0.44, None]),  # 0 -> 1 falls but is not counted; 0.01 is no loss; None: no pair
    ]
    losses = comparison.retrain_losses(records)
    assert {k: losses[k] for k in ("threshold", "pairs", "losing")} == {"threshold": 0.02, "pairs": 5, "losing": 2}
    assert losses["class_pairs"] == 0 and losses["class_share"] == {}  # no per-class IoUs in these rows
    assert comparison.retrain_losses(records, threshold=0.005)["losing"] == 3


def test_retrain_losses_share_a_loss_among_the_classes_it_came_from():
    from ippal.report.records import JobRecord

    def row(k: int, ious: dict[str, float]) -> dict:
        return {"labelled_images": 20 * k, "miou": sum(ious.values()) / len(ious), "per_class_iou": ious}

    rows = [
        row(0, {"a": 0.1, "b": 0.1, "c": 0.1}),
        row(1, {"a": 0.8, "b": 0.6, "c": 0.4}),  # mIoU 0.6
        row(2, {"a": 0.8, "b": 0.6, "c": 0.1}),  # mIoU 0.5: c lost all of it
        row(3, {"a": 0.7, "b": 0.7, "c": 0.1}),  # no loss: not a pair counted in the shares
        row(4, {"a": 0.4, "b": 0.7, "c": 0.2}),  # loss 0.2/3: a -0.3, c +0.1 -> shares 1.5, 0, -0.5
    ]
    losses = comparison.retrain_losses([JobRecord("j", {"planner": "p", "acquisition": "q", "seed": 0}, rows)])
    assert (losses["pairs"], losses["losing"], losses["class_pairs"]) == (3, 2, 2)
    assert losses["class_share"] == pytest.approx({"a": 0.75, "c": 0.25, "b": 0.0})
    assert list(losses["class_share"]) == ["a", "c", "b"]  # largest first
    assert sum(losses["class_share"].values()) == pytest.approx(1.0)


def test_jobs_of_two_platforms_are_not_paired(tmp_path):
    """Seed 2's cmaes / bald_mc job made on another machine: its comparisons pair seeds 0 and 1 only (the
    difference of those two, by hand), name seed 2, and the report says which platforms made the jobs;
    the findings' pairing drops it too."""
    from ippal.config.platform import LEGACY
    from ippal.report.findings import Comparison, compare

    folder = tmp_path / "study_small"
    shutil.copytree(FIXTURE, folder)
    for path in (folder / "jobs").glob("*.json"):
        data = json.loads(path.read_text())
        moved = data["config"]["planner"] == "cmaes" and data["config"]["acquisition"] == "bald_mc"
        data["platform"] = {**LEGACY, "cpu_model": "AMD EPYC"} if moved and data["config"]["seed"] == 2 else LEGACY
        path.write_text(json.dumps(data))
    summary = study.build(folder)
    cmaes = summary["groups"]["cmaes / bald_mc"]
    for versus, other in ((cmaes["vs_reference"], "coverage / bald_mc"), (cmaes["vs_control"], "cmaes / random")):
        assert versus["other_platform_seeds"] == [2] and versus["auc_miou"]["n"] == 2
        diffs = [AUC["cmaes / bald_mc"][s] - AUC[other][s] for s in (0, 1)]
        assert versus["auc_miou"]["mean"] == pytest.approx(sum(diffs) / 2)
    assert "other_platform_seeds" not in summary["groups"]["cmaes / random"]["vs_reference"]
    assert set(summary["seconds"]["platforms"].values()) == {8, 1}
    text = (folder / "report.md").read_text()
    assert "seed 2 not paired: other platforms" in text and "never paired" in text

    result = compare(
        load_records(folder),
        Comparison("cmaes vs coverage", {"planner": "cmaes", "acquisition": "bald_mc"}, {"planner": "coverage"}),
    )
    assert result["seeds"] == [0, 1] and result["other_platform_pairs"] == 1


def test_a_group_of_one_seed_renders_from_the_report_json(tmp_path):
    """A group with one seed has no interval: its NaN half width goes to JSON as null and comes back None;
    the table that pages embed from report.json shows the mean alone (a TypeError before)."""
    from ippal.core.jsonio import read_json, write_json
    from ippal.report.stats import Interval
    from ippal.report.study_text import table_lines

    folder = tmp_path / "study_small"
    shutil.copytree(FIXTURE, folder)
    for path in (folder / "jobs").glob("*.json"):
        data = json.loads(path.read_text())
        if (data["config"]["planner"], data["config"]["acquisition"]) == ("cmaes", "random") and data["config"]["seed"]:
            path.unlink()
    write_json(tmp_path / "summary.json", study.build(folder))
    summary = read_json(tmp_path / "summary.json")
    single = summary["groups"]["cmaes / random"]["auc_miou"]
    assert single["n"] == 1 and single["half"] is None
    assert Interval.from_dict(single).text() == f"{AUC['cmaes / random'][0]:.3f}"
    (row,) = [line for line in table_lines(summary) if line.startswith("| cmaes / random |")]
    assert f"| {AUC['cmaes / random'][0]:.3f} |" in row

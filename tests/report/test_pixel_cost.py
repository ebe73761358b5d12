"""The pixel-cost variant of the study and sweep reports: values worked out by hand from small records.

Records: coverage / bald_mc seeds 0-1 and cmaes / bald_mc seeds 0-1 with labelled pixels (sparse labels:
pixels not proportional to images), cmaes / bald_mc seed 2 and cmaes / random seeds 0-1 from before label
costs were recorded (no ``labelled_pixels``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ippal.core.errors import DataError
from ippal.report import comparison, study
from ippal.report.curves import mean_level
from ippal.report.records import load_records
from ippal.report.sweep import write_report

JOBS = {
    # (planner, acquisition, seed): [(labelled images, labelled pixels or None, mIoU), ...]
    ("coverage", "bald_mc", 0): [(0, 0, 0.30), (10, 1000, 0.40), (20, 2000, 0.50)],
    ("coverage", "bald_mc", 1): [(0, 0, 0.30), (10, 1000, 0.42), (20, 2000, 0.48)],
    ("cmaes", "bald_mc", 0): [(0, 0, 0.30), (8, 800, 0.45), (16, 1600, 0.55)],
    ("cmaes", "bald_mc", 1): [(0, 0, 0.30), (8, 1200, 0.50), (16, 1800, 0.52)],
    ("cmaes", "bald_mc", 2): [(0, None, 0.30), (8, None, 0.50), (16, None, 0.60)],
    ("cmaes", "random", 0): [(0, None, 0.30), (10, None, 0.40), (20, None, 0.45)],
    ("cmaes", "random", 1): [(0, None, 0.30), (10, None, 0.38), (20, None, 0.47)],
}

# The common pixel range of the jobs that recorded it: [0, min(2000, 2000, 1600, 1800)] = [0, 1600].
# Mean mIoU level over it (trapezoids; the value at 1600 interpolated between the measured points around it):
AUC_PIXELS = {
    ("coverage", 0): ((0.30 + 0.40) / 2 * 1000 + (0.40 + 0.46) / 2 * 600) / 1600,  # 0.46 at 1600: 0.40 .. 0.50
    ("coverage", 1): ((0.30 + 0.42) / 2 * 1000 + (0.42 + 0.456) / 2 * 600) / 1600,
    ("cmaes", 0): ((0.30 + 0.45) / 2 * 800 + (0.45 + 0.55) / 2 * 800) / 1600,
    ("cmaes", 1): ((0.30 + 0.50) / 2 * 1200 + (0.50 + (0.50 + 0.02 * 400 / 600)) / 2 * 400) / 1600,
}


def _write_jobs(folder: Path, pixels: bool = True) -> Path:
    jobs = folder / "jobs"
    jobs.mkdir(parents=True)
    for (planner, acquisition, seed), curve in JOBS.items():
        rows = []
        for k, (images, px, miou) in enumerate(curve):
            row = {"iteration": k, "labelled_images": images, "miou": miou, "accuracy": miou, "f1": miou, "ece": 0.1}
            if px is not None and pixels:
                row.update({"labelled_pixels": px, "clicks": None, "pseudo_pixels": 0, "pseudo_accuracy": None})
            rows.append(row)
        record = {
            "job": f"{planner}-{acquisition}-s{seed}",
            "config": {"planner": planner, "acquisition": acquisition, "dataset": "synthetic", "seed": seed},
            "iterations": rows,
            "summary": {},
            "seconds": {"job": 60.0},
        }
        (jobs / f"{planner}-{acquisition}-s{seed}.json").write_text(json.dumps(record))
    return folder


@pytest.fixture(scope="module")
def pixels(tmp_path_factory):
    folder = _write_jobs(tmp_path_factory.mktemp("study") / "s")
    return folder, study.build(folder, cost="pixels")


def test_auc_over_a_common_pixel_range(pixels):
    _, summary = pixels
    assert summary["cost"] == "pixels" and summary["common_range"] == [0.0, 1600.0]
    assert summary["not_recorded"] == ["cmaes-bald_mc-s2", "cmaes-random-s0", "cmaes-random-s1"]
    cmaes, coverage = summary["groups"]["cmaes / bald_mc"], summary["groups"]["coverage / bald_mc"]
    assert cmaes["auc_miou_per_seed"] == pytest.approx({0: AUC_PIXELS["cmaes", 0], 1: AUC_PIXELS["cmaes", 1]})
    assert coverage["auc_miou_per_seed"] == pytest.approx({0: AUC_PIXELS["coverage", 0], 1: AUC_PIXELS["coverage", 1]})
    assert AUC_PIXELS["coverage", 0] == pytest.approx(0.38) and AUC_PIXELS["cmaes", 0] == pytest.approx(0.4375)
    assert cmaes["auc_miou"]["n"] == 2 and cmaes["not_recorded_seeds"] == [2]  # seed 2: left out, not invented
    assert cmaes["final_miou"]["mean"] == pytest.approx((0.55 + 0.52 + 0.60) / 3)  # the final mIoU of every job
    assert cmaes["final_labelled"] == pytest.approx((1600 + 1800) / 2)
    d = [AUC_PIXELS["cmaes", s] - AUC_PIXELS["coverage", s] for s in (0, 1)]
    assert cmaes["vs_reference"]["auc_miou"]["mean"] == pytest.approx(sum(d) / 2)
    assert cmaes["vs_reference"]["auc_miou"]["n"] == 2
    # The mean curve over the seeds that recorded it, against labelled pixels.
    assert [r["labelled_pixels"] for r in cmaes["mean"]] == pytest.approx([0, 1000, 1700])
    assert [r["miou"] for r in cmaes["mean"]] == pytest.approx([0.30, 0.475, 0.535])


def test_pixels_to_reach_are_measured_points(pixels):
    groups = pixels[1]["groups"]
    reach = groups["cmaes / bald_mc"]["to_reach"]
    assert reach["target_miou"] == pytest.approx(0.49)  # coverage's final mIoU, (0.50 + 0.48) / 2
    # seed 0: 0.45 at 800 pixels, 0.55 at 1600 (not the interpolated 1120); seed 1: 0.50 at 1200.
    assert reach["per_seed"] == {0: 1600.0, 1: 1200.0} and reach["not_recorded_seeds"] == [2]
    assert reach["mean_pixels"] == pytest.approx(1400.0) and reach["reached"] == 2 and reach["of"] == 2
    assert "mean_images" not in reach
    assert groups["coverage / bald_mc"]["to_reach"]["per_seed"] == {0: 2000.0, 1: None}


def test_a_group_without_pixel_records_says_not_recorded(pixels):
    folder, summary = pixels
    random = summary["groups"]["cmaes / random"]
    assert random["auc_miou"]["n"] == 0 and random["auc_miou_per_seed"] == {}
    assert random["final_labelled"] is None and random["mean"] == [] and random["not_recorded_seeds"] == [0, 1]
    assert random["to_reach"]["of"] == 0 and random["to_reach"]["mean_pixels"] is None
    assert random["final_miou"]["mean"] == pytest.approx(0.46)
    text = (folder / "report_pixels.md").read_text()
    assert "| cmaes / random | 2 (0 with pixel cost) | not recorded | 0.460 ± " in text
    assert "| cmaes / bald_mc | 3 (2 with pixel cost) | " in text and "| coverage / bald_mc | 2 | " in text
    assert "| not recorded | not recorded | no pairs |" in text
    assert "3 of 7 jobs did not record their pixel cost" in text and "(0 to 1600 pixels)" in text
    assert "1400 (2/2 seeds, ≥ 0.490; 1 not recorded)" in text
    assert "- **cmaes / random**: not recorded" in text and "- **cmaes / bald_mc**: 0 → 0.300, 1000 → 0.475" in text
    assert "![curves](report_pixels.png)" in text
    assert (folder / "report_pixels.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((folder / "report_pixels.json").read_text())["cost"] == "pixels"
    assert not (folder / "report.md").exists()  # the pixel variant leaves the image report alone


def test_the_image_report_ignores_the_pixel_fields(tmp_path):
    with_pixels = comparison.summarise(load_records(_write_jobs(tmp_path / "a")))
    without = comparison.summarise(load_records(_write_jobs(tmp_path / "b", pixels=False)))
    assert with_pixels == without and "cost" not in with_pixels
    assert with_pixels["common_range"] == [0.0, 16.0]


def test_records_from_before_pixel_costs_are_all_not_recorded(tmp_path):
    summary = study.build(_write_jobs(tmp_path / "old", pixels=False), cost="pixels")
    assert summary["common_range"] is None and len(summary["not_recorded"]) == 7
    assert all(g["auc_miou"]["n"] == 0 and g["mean"] == [] for g in summary["groups"].values())
    text = (tmp_path / "old" / "report_pixels.md").read_text()
    assert "7 of 7 jobs did not record their pixel cost" in text and "none (no common range))" in text


def test_bad_pixel_values_are_named(tmp_path):
    folder = _write_jobs(tmp_path / "bad")
    path = folder / "jobs" / "cmaes-bald_mc-s0.json"
    record = json.loads(path.read_text())
    record["iterations"][1]["labelled_pixels"] = "800"
    path.write_text(json.dumps(record))
    with pytest.raises(DataError, match=r"cmaes-bald_mc-s0.json: iterations\[1\] 'labelled_pixels' must be a number"):
        load_records(folder)
    with pytest.raises(ValueError, match=r"not inside the measured labelled pixels \[0, 900\]"):
        mean_level([0, 300, 900], [0.1, 0.2, 0.3], 0, 1000, unit="labelled pixels")


def _sweep_job(folder: Path, planner: str, seed: int, curve, cost_axis: str | None = None) -> None:
    (folder / "metrics").mkdir(parents=True)
    evaluation = f"evaluation: {{cost_axis: {cost_axis}}}\n" if cost_axis else ""
    (folder / "params.yaml").write_text(
        f"planner: {{name: {planner}}}\nacquisition: {{name: bald_mc}}\ndataset: {{name: synthetic}}\n"
        f"seed: {seed}\n{evaluation}"
    )
    rows = [
        {"iteration": k, "labelled_images": x, "labelled_pixels": p, "miou": y, "accuracy": y, "f1": y, "ece": 0.1}
        for k, (x, p, y) in enumerate(curve)
    ]
    (folder / "metrics" / "evaluation.json").write_text(json.dumps({"iterations": rows}))
    (folder / "metrics" / "summary.json").write_text("{}")
    (folder / "job.json").write_text(json.dumps({"seconds": {"mission@0": 60.0}}))


def test_the_sweep_report_adds_the_pixel_variant_on_request(tmp_path):
    from omegaconf import OmegaConf

    _sweep_job(tmp_path / "a", "coverage", 0, [(0, 0, 0.3), (50, 500, 0.4), (100, 1000, 0.5)])
    _sweep_job(tmp_path / "b", "cmaes", 0, [(0, 0, 0.3), (40, 200, 0.5), (80, 400, 0.6)])
    write_report(tmp_path)
    assert (tmp_path / "report.md").is_file() and not (tmp_path / "report_pixels.md").exists()
    write_report(tmp_path, OmegaConf.create({"evaluation": {"cost_axis": "pixels"}}))  # the experiment's setting
    summary = json.loads((tmp_path / "report_pixels.json").read_text())
    assert summary["common_range"] == [0.0, 400.0]
    assert summary["groups"]["cmaes / bald_mc"]["to_reach"]["per_seed"] == {"0": 200.0}
    coverage_auc = (0.3 + 0.38) / 2  # one trapezoid over 0..400 pixels; 0.38 at 400, between 0.3 at 0 and 0.4 at 500
    assert summary["groups"]["coverage / bald_mc"]["auc_miou"]["mean"] == pytest.approx(coverage_auc)
    assert "(2 jobs), cost in labelled pixels" in (tmp_path / "report_pixels.md").read_text()
    images = json.loads((tmp_path / "report.json").read_text())
    assert images["common_range"] == [0.0, 80.0] and "cost" not in images


def test_the_pixel_report_is_logged_to_mlflow_as_its_own_run(tmp_path, pixels):
    from mlflow.tracking import MlflowClient

    folder, summary = pixels
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    study.log_report(uri, "s", folder, summary, create=True)
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("s").experiment_id])
    assert run.info.run_name == "report_pixels-s"
    mean = (AUC_PIXELS["cmaes", 0] + AUC_PIXELS["cmaes", 1]) / 2
    assert run.data.metrics["cmaes_bald_mc/auc_miou_pixels"] == pytest.approx(mean)
    assert "cmaes_random/auc_miou_pixels" not in run.data.metrics  # not recorded: nothing logged
    assert math.isfinite(run.data.metrics["cmaes_random/final_miou"])
    names = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert names == {"report_pixels.md", "report_pixels.png", "report_pixels.json"}


def test_the_cli_takes_the_cost(tmp_path):
    folder = _write_jobs(tmp_path / "cli")
    study.main([str(folder), "--cost", "pixels"])
    assert (folder / "report_pixels.md").is_file() and not (folder / "report.md").exists()
    study.main([str(folder)])
    assert (folder / "report.md").is_file()

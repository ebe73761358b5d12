"""Issue 13's targets from labelling-study records, with hand-computed values."""

from __future__ import annotations

import json

import pytest

from ippal.report.findings import findings, markdown
from ippal.report.label_findings import (
    fraction_target,
    label_targets,
    markdown_lines,
    pseudo_label_effect,
    uncertainty_target,
)
from ippal.report.records import IDENTITY, JobRecord


def job(planner: str, annotator: str, pseudo: bool, seed: int, pixels: list[float], miou: list[float]) -> JobRecord:
    config = {key: fallback for key, _, fallback in IDENTITY}
    config.update(
        planner=planner,
        acquisition="bald_mc",
        dataset="synthetic",
        seed=seed,
        annotator=annotator,
        **{"labelling.pseudo_labels": pseudo, "evaluation.inference": "deterministic"},
    )
    rows = [
        {"labelled_images": 10 * k, "labelled_pixels": p, "miou": m}
        for k, (p, m) in enumerate(zip(pixels, miou, strict=True))
    ]
    return JobRecord(f"{planner}-{annotator}-{pseudo}-s{seed}", config, rows)


def test_fraction_target_ratio_interval_and_pixel_share():
    dense = [
        job("cmaes", "dense", False, s, [0, 50_000, 100_000], [0.4, 0.5, m]) for s, m in enumerate((0.6, 0.5, 0.5))
    ]
    sparse = [
        job("cmaes", "uncertainty", True, s, [0, 400, 800], [0.4, 0.45, m]) for s, m in enumerate((0.582, 0.49, 0.495))
    ]
    # ratios 0.97, 0.98, 0.99: mean 0.98, sd 0.01, half 4.303 * 0.01 / sqrt(3) = 0.02484 -> [0.9552, 1.0048]
    result = fraction_target([*dense, *sparse], "cmaes", "uncertainty")
    assert result["miou_ratio"]["mean"] == pytest.approx(0.98)
    assert result["miou_ratio"]["ci95"][0] == pytest.approx(0.98 - 0.024841, abs=1e-5)
    assert result["pixel_share_max"] == pytest.approx(0.008)
    assert result["result"] == "met"
    two = fraction_target([*dense[:2], *sparse[:2]], "cmaes", "uncertainty")  # [0.8853, 1.0747]: across 0.95
    assert two["result"] == "inconclusive"
    greedy = [job("cmaes", "uncertainty", True, s, [0, 1000, 2000], [0.4, 0.5, 0.6]) for s in range(3)]
    assert fraction_target([*dense, *greedy], "cmaes", "uncertainty")["result"] == "not met"  # 2 % of the pixels
    assert fraction_target(dense, "cmaes", "uncertainty")["result"] == "not measured"


def test_uncertainty_target_is_the_paired_auc_over_labelled_pixels():
    records = []
    for seed, high in enumerate((0.5, 0.52, 0.5)):
        records.append(job("coverage", "uncertainty", False, seed, [0, 100, 200], [0.4, 0.5, 0.6]))
        records.append(job("coverage", "random", False, seed, [0, 100, 200], [0.4, (0.4 + high) / 2, high]))
    # AUC over [0, 200]: uncertainty (0.45 + 0.55) / 2 = 0.5; random 0.45, 0.46, 0.45 -> Δ 0.05, 0.04, 0.05
    result = uncertainty_target(records, "coverage", False)
    assert result["common_range"] == [0.0, 200.0]
    assert result["auc_miou"]["mean"] == pytest.approx(0.14 / 3)
    assert result["auc_miou"]["ci95"][0] == pytest.approx(0.14 / 3 - 4.303 * 0.0057735 / 3**0.5, abs=1e-4)
    assert result["result"] == "above"
    assert uncertainty_target(records, "coverage", True)["result"] == "not measured"


def test_the_controls_trace_a_result_to_the_human_pixels_or_the_pseudo_labels():
    """Sparse labels alone against dense (T1's reference rows) and pseudo labels' own paired effect."""
    records = []
    for seed, (alone, pseudo) in enumerate(((0.58, 0.50), (0.60, 0.52), (0.59, 0.48))):
        records.append(job("cmaes", "dense", False, seed, [0, 50_000, 100_000], [0.4, 0.5, 0.6]))
        records.append(job("cmaes", "random", False, seed, [0, 300, 600], [0.4, 0.5, alone]))
        records.append(job("cmaes", "random", True, seed, [0, 300, 600], [0.4, 0.5, pseudo]))
    reference = fraction_target(records, "cmaes", "random", pseudo=False)
    assert reference["label"] == "cmaes: random alone vs dense"
    assert reference["miou_ratio"]["mean"] == pytest.approx(0.59 / 0.6) and reference["pixel_share_max"] == 0.006
    effect = pseudo_label_effect(records, "cmaes", "random")
    # AUC over [0, 600]: (0.45 + (0.5 + final) / 2) / 2 -> differences (pseudo - alone) / 4 = -0.02, -0.02, -0.0275
    assert effect["auc_miou"]["mean"] == pytest.approx(-0.0675 / 3)
    assert effect["final_miou"]["mean"] == pytest.approx(-0.09) and effect["result"] == "below"
    targets = label_targets(records)
    assert {r["label"] for r in targets["pseudo_labels"]} >= {"cmaes: random, with vs without pseudo labels"}
    page = "\n".join(markdown_lines("synthetic", targets))
    assert "| cmaes: random alone vs dense | 0.983 [" in page
    assert f"| cmaes: random, with vs without pseudo labels | {-0.0675 / 3:+.3f} [" in page


def test_the_findings_page_has_a_labelling_section_per_world(tmp_path):
    jobs = tmp_path / "studies" / "study_labelling" / "jobs"
    jobs.mkdir(parents=True)
    for record in (
        job("cmaes", "dense", False, 0, [0, 4096, 8192], [0.4, 0.5, 0.6]),
        job("cmaes", "random", True, 0, [0, 26, 52], [0.4, 0.45, 0.5]),
    ):
        (jobs / f"{record.name}.json").write_text(json.dumps(record.to_dict()))
    data = findings(tmp_path / "studies")
    assert data["labelling"]["synthetic"]["jobs"] == 2 and data["labelling"]["dubai"] == {"jobs": 0}
    t1 = {r["label"]: r for r in data["labelling"]["synthetic"]["T1"]}
    assert t1["cmaes: random + pseudo labels vs dense"]["miou_ratio"]["mean"] == pytest.approx(0.5 / 0.6)
    page = markdown(data)
    assert "### Labelling (synthetic)" in page and "No records in study_labelling_dubai yet" in page
    assert "-m experiment=study_labelling dataset=dubai sweep.name=study_labelling_dubai\n" in page
    assert label_targets([]) == {"jobs": 0}


def test_labelling_md_quotes_the_xeon_runs_numbers_its_records_give():
    """docs/labelling.md's ablation sections quote the whole-chain T1 reference rows and T2 gap of the jobs
    the ablation re-trained (the Xeon run, its records kept apart): those quotes must be what the records give."""
    from pathlib import Path

    from ippal.report.records import load_records

    root = Path(__file__).resolve().parents[2]
    records = load_records(root / "docs/benchmarks/platform_replicates/superseded/study_labelling")
    targets = label_targets(records)
    page = " ".join((root / "docs" / "labelling.md").read_text().split())  # line breaks as spaces
    reference = {r["label"]: r["miou_ratio"] for r in targets["T1_reference"]}
    for planner, name in (("cmaes", "CMA-ES"), ("coverage", "coverage")):
        ratio = reference[f"{planner}: random alone vs dense"]
        lo, hi = ratio["ci95"]
        assert f"{ratio['mean']:.3f} [{lo:.3f}, {hi:.3f}] of dense's final mIoU with {name}" in page or (
            f"{ratio['mean']:.3f} [{lo:.3f}, {hi:.3f}] with {name}" in page
        ), planner
    gap = {r["label"]: r["final_miou"]["mean"] for r in targets["T2"]}
    cmaes, coverage = gap["cmaes: uncertainty vs random pixels"], gap["coverage: uncertainty vs random pixels"]
    assert f"means {cmaes:.3f} with CMA-ES and {coverage:.3f} with coverage" in page


def test_labelling_md_quotes_the_dubai_avx2_runs_numbers_its_records_give():
    """docs/labelling.md's dubai ablation section quotes the whole-chain T1 reference ratios and T2 gaps of
    the jobs that ablation re-trained (the AVX2 AMD EPYC's seeds 0-2, kept apart once seeds 1-2 ran again on
    another machine): those quotes must be what those records give."""
    from pathlib import Path

    from ippal.report.records import load_records

    root = Path(__file__).resolve().parents[2]
    records = load_records(root / "docs/benchmarks/platform_replicates/superseded/study_labelling_dubai")
    assert {r.platform_key for r in records} == {"99c97a2bcf47"} and len(records) == 42
    targets = label_targets(records)
    page = " ".join((root / "docs" / "labelling.md").read_text().split())
    ratio = {r["label"]: r["miou_ratio"]["mean"] for r in targets["T1_reference"]}
    cmaes, coverage = ratio["cmaes: random alone vs dense"], ratio["coverage: random alone vs dense"]
    assert f"random alone reaches {cmaes:.2f} and {coverage:.2f} of dense" in page
    gap = {r["label"]: r for r in targets["T2"]}
    final = [gap[f"{p}: uncertainty vs random pixels"]["final_miou"]["mean"] for p in ("cmaes", "coverage")]
    auc = [gap[f"{p}: uncertainty vs random pixels"]["auc_miou"]["mean"] for p in ("cmaes", "coverage")]
    # the page writes negative numbers with the minus sign
    assert f"{final[0]:.3f} with CMA-ES and {final[1]:.3f} with coverage".replace("-0.", "−0.") in page
    assert f"over labelled pixels {auc[0]:.3f} and {auc[1]:.3f}".replace("-0.", "−0.") in page


def test_labelling_md_states_the_verdicts_the_committed_findings_give():
    """docs/labelling.md's outcome: T1 met by no comparison and no T2 comparison above 0, on both worlds;
    T2 below with CMA-ES alone on the synthetic world and with both coverage comparisons on dubai."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    data = json.loads((root / "docs" / "findings.json").read_text())["labelling"]
    page = " ".join((root / "docs" / "labelling.md").read_text().split())
    assert "**T1 is met by no comparison on either world**" in page and "**T2 is not supported**" in page
    for world in ("synthetic", "dubai"):
        assert data[world]["jobs"] == 54
        assert all(r["result"] != "met" for r in data[world]["T1"]), world
        assert all(r["result"] != "above" for r in data[world]["T2"]), world
    below = {w: sorted(r["label"] for r in data[w]["T2"] if r["result"] == "below") for w in ("synthetic", "dubai")}
    assert below == {
        "synthetic": ["cmaes: uncertainty vs random pixels"],
        "dubai": ["coverage + pseudo labels: uncertainty vs random pixels", "coverage: uncertainty vs random pixels"],
    }
    reference = {r["label"]: r["result"] for r in data["dubai"]["T1_reference"]}
    assert reference["coverage: random alone vs dense"] == "met"

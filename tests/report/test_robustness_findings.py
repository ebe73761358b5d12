"""The robustness axes (start corner, initialisation) from robustness-study records, with hand-computed values."""

from __future__ import annotations

import math

import pytest

from ippal.report.findings import markdown
from ippal.report.records import IDENTITY, JobRecord
from ippal.report.robustness_findings import markdown_lines, robustness

T_975_2 = 4.302652729911275
"""Student's t quantile 0.975 with 2 degrees of freedom."""

# (planner, start, pre-trained) -> (y50, y100) per seed 0-2; every job has mIoU 0.3 at 0 images, so the AUC over
# [0, 100] is (0.3 + 2 * y50 + y100) / 4.
CURVES = {
    ("coverage", "top_left", True): [(0.40, 0.50), (0.42, 0.52), (0.38, 0.48)],
    ("cmaes", "top_left", True): [(0.50, 0.60), (0.51, 0.62), (0.49, 0.57)],
    ("mcts", "top_left", True): [(0.48, 0.55), (0.46, 0.58), (0.47, 0.54)],
    ("coverage", "bottom_right", True): [(0.45, 0.52), (0.44, 0.50), (0.43, 0.49)],
    ("cmaes", "bottom_right", True): [(0.50, 0.58), (0.49, 0.57), (0.50, 0.55)],
    ("mcts", "bottom_right", True): [(0.50, 0.50), (0.40, 0.49), (0.45, 0.52)],  # across 0
    ("coverage", "top_left", False): [(0.20, 0.30), (0.22, 0.31), (0.21, 0.29)],
    ("cmaes", "top_left", False): [(0.25, 0.36), (0.26, 0.35), (0.27, 0.36)],
    ("mcts", "top_left", False): [(0.15, 0.25), (0.16, 0.27), (0.17, 0.24)],  # below coverage
    ("coverage", "bottom_right", False): [(0.20, 0.30), (0.21, 0.30), (0.20, 0.31)],
    ("cmaes", "bottom_right", False): [(0.26, 0.36), (0.27, 0.37), (0.25, 0.35)],
    ("mcts", "bottom_right", False): [(0.23, 0.33), (0.24, 0.34), (0.23, 0.35)],
}


def job(planner: str, start: str, pretrained: bool, seed: int, curve: tuple[float, float], **extra) -> JobRecord:
    config = {key: fallback for key, _, fallback in IDENTITY}
    config.update(
        planner=planner,
        acquisition="bald_mc",
        dataset="synthetic",
        seed=seed,
        **{"evaluation.inference": "deterministic"},
    )
    config.update({"mission.start": start, "pretrain.enabled": pretrained, "pretrain.seed": seed, **extra})
    rows = [{"labelled_images": x, "miou": y} for x, y in zip((0, 50, 100), (0.3, *curve), strict=True)]
    return JobRecord(f"{planner}-{start}-{pretrained}-s{seed}-{len(extra)}", config, rows)


def records() -> list[JobRecord]:
    out = [job(p, s, i, seed, c) for (p, s, i), curves in CURVES.items() for seed, c in enumerate(curves)]
    # another sensor rate pairs with nothing (every other factor must match)
    out.append(job("cmaes", "top_left", True, 0, (0.9, 0.9), **{"mapping.sensor_rate_hz": 1.0}))
    return out


def auc(curve: tuple[float, float]) -> float:
    return (0.3 + 2 * curve[0] + curve[1]) / 4


def paired(treatment: list, reference: list) -> tuple[float, float]:
    """Mean and 95 % t half width (ddof = 1) of the per-seed AUC differences of three seeds."""
    d = [auc(t) - auc(r) for t, r in zip(treatment, reference, strict=True)]
    m = sum(d) / 3
    return m, T_975_2 * math.sqrt(sum((v - m) ** 2 for v in d) / 2) / math.sqrt(3)


@pytest.fixture(scope="module")
def data() -> dict:
    return robustness(records())


def by_label(results: list[dict]) -> dict[str, dict]:
    return {r["label"]: r for r in results}


def test_r1_pairs_within_a_start_corner_and_an_initialisation(data):
    assert data["starts"] == ["top_left", "bottom_right"], "top_left (every other study's start) first"
    pre = by_label(data["R1"]["pre-trained"]["comparisons"])
    assert list(pre) == [f"{p} vs coverage, start {s}" for p in ("cmaes", "mcts") for s in ("top_left", "bottom_right")]
    for planner, start in (("cmaes", "bottom_right"), ("mcts", "top_left")):
        result = pre[f"{planner} vs coverage, start {start}"]
        mean, half = paired(CURVES[planner, start, True], CURVES["coverage", start, True])
        assert result["auc_miou"]["n"] == 3 and result["seeds"] == [0, 1, 2]
        assert result["auc_miou"]["mean"] == pytest.approx(mean)
        assert result["auc_miou"]["ci95"] == pytest.approx([mean - half, mean + half])
    # coverage ends at 0.50, 0.52, 0.48: cmaes reaches them at 50 images (0.50), 100 (0.51 < 0.52) and 50 (0.49)
    assert pre["cmaes vs coverage, start top_left"]["to_reach"]["per_seed"] == {0: 50.0, 1: 100.0, 2: 50.0}
    assert pre["mcts vs coverage, start bottom_right"]["result"] == "overlaps"


def test_r1_verdict_per_initialisation(data):
    assert data["R1"]["pre-trained"]["verdict"] == "inconclusive"  # mcts from bottom_right overlaps 0
    random = data["R1"]["random init"]
    assert by_label(random["comparisons"])["mcts vs coverage, start top_left"]["result"] == "below"
    assert random["verdict"] == "not supported"
    only_cmaes = robustness([r for r in records() if r.config["planner"] != "mcts"])
    assert only_cmaes["R1"]["pre-trained"]["verdict"] == "inconclusive", "mcts's comparisons are required"
    from_one_corner = robustness(
        [r for r in records() if r.config["mission.start"] == "top_left" and r.config["pretrain.enabled"]]
    )
    assert from_one_corner["R1"]["random init"]["verdict"] == "not measured"


def test_pretraining_effect_is_pretrained_minus_random(data):
    effect = by_label(data["pretraining"])
    assert len(effect) == 6
    result = effect["coverage, start bottom_right: pre-trained vs random init"]
    mean, half = paired(CURVES["coverage", "bottom_right", True], CURVES["coverage", "bottom_right", False])
    assert result["auc_miou"]["mean"] == pytest.approx(mean) and mean > 0
    assert result["auc_miou"]["half"] == pytest.approx(half)
    assert result["result"] == "above"


def test_the_section_on_the_page(data):
    lines = markdown_lines("synthetic", data)
    text = "\n".join(lines)
    assert "| pre-trained | **inconclusive** |" in text and "| random init | **not supported** |" in text
    mean, half = paired(CURVES["cmaes", "top_left", False], CURVES["coverage", "top_left", False])
    assert (
        f"| random init | cmaes vs coverage, start top_left | 3 | {mean:+.3f} [{mean - half:+.3f}, {mean + half:+.3f}]"
        in text
    )
    none = "\n".join(markdown_lines("dubai", robustness([])))
    assert "No records in study_robustness_dubai yet" in none
    assert (
        "python -m ippal.sweep -m experiment=study_robustness dataset=dubai seed=0,1,2"
        " sweep.name=study_robustness_dubai" in none
    )


def test_the_findings_page_has_the_section_per_world():
    page = markdown(
        {
            "studies": [],
            "worlds": {"synthetic": {}, "dubai": {}},
            "robustness": {"synthetic": robustness(records()), "dubai": robustness([])},
        }
    )
    assert "### Robustness (synthetic): the start corner and the initialisation, from study_robustness" in page
    assert "### Robustness (dubai)" in page and "No records in study_robustness_dubai yet" in page

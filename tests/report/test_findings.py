"""The claims page from job records: verdicts, paired effects and the mechanism words checked by hand."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from ippal.core.errors import DataError
from ippal.report import findings, study

T_975_2 = 4.302652729911275
"""Student's t quantile 0.975 with 2 degrees of freedom (tables: 4.303)."""

# Every job measures 0, 50 and 100 labelled images, mIoU 0.30 at 0 images; the values at 50 and 100 per seed.
# The AUC over the common range [0, 100] is then (0.30 + 2 * y50 + y100) / 4 (two trapezoids of 50 images).
PLANNERS = {  # study_planners, synthetic, seeds 0-2: (planner, acquisition) -> [(y50, y100) per seed]
    ("coverage", "bald_mc"): [(0.40, 0.50), (0.42, 0.52), (0.38, 0.48)],
    ("cmaes", "bald_mc"): [(0.50, 0.60), (0.51, 0.62), (0.49, 0.57)],
    ("cmaes", "random"): [(0.49, 0.61), (0.52, 0.60), (0.47, 0.58)],
    ("cmaes", "uniform"): [(0.45, 0.55), (0.46, 0.56), (0.44, 0.53)],
    ("mcts", "bald_mc"): [(0.48, 0.55), (0.46, 0.58), (0.47, 0.54)],
    ("mcts", "random"): [(0.40, 0.50), (0.41, 0.51), (0.39, 0.49)],
    ("mcts", "uniform"): [(0.41, 0.50), (0.40, 0.50), (0.40, 0.50)],
    ("local", "bald_mc"): [(0.46, 0.56), (0.47, 0.58), (0.45, 0.52)],
}
MAPPING = {  # study_mapping, synthetic, bald_mc, sensor 0 Hz, seeds 0-2: (planner, informed prior) -> curves
    ("frontier", True): [(0.40, 0.50), (0.41, 0.50), (0.40, 0.49)],
    ("frontier", False): [(0.45, 0.55), (0.47, 0.56), (0.46, 0.55)],
    ("cmaes", True): [(0.50, 0.60), (0.52, 0.61), (0.50, 0.60)],
    ("cmaes", False): [(0.45, 0.55), (0.46, 0.57), (0.44, 0.55)],
}
ACQUISITION = {  # study_acquisition, synthetic, cmaes only (no bald_ensemble, no mcts), seeds 0-2
    "bald_mc": PLANNERS["cmaes", "bald_mc"],
    "entropy": [(0.45, 0.55), (0.46, 0.56), (0.44, 0.53)],
    "novelty": [(0.44, 0.52), (0.45, 0.55), (0.43, 0.50)],
    "random": PLANNERS["cmaes", "random"],
}
DUBAI = {  # study_planners_dubai, seed 0
    ("coverage", "bald_mc"): [(0.30, 0.35)],
    ("cmaes", "bald_mc"): [(0.34, 0.39)],
    ("cmaes", "random"): [(0.33, 0.38)],
}


def auc(curve: tuple[float, float]) -> float:
    return (0.30 + 2 * curve[0] + curve[1]) / 4


def ci(values: list[float]) -> tuple[float, float]:
    """Mean and 95 % t half width of three values, sample std (ddof = 1)."""
    m = sum(values) / 3
    s = math.sqrt(sum((v - m) ** 2 for v in values) / 2)
    return m, T_975_2 * s / math.sqrt(3)


def write_job(folder: Path, config: dict, curve: tuple[float, float], seed: int, copied: bool = False) -> None:
    rows = [
        {"iteration": k, "labelled_images": x, "miou": y}
        for k, (x, y) in enumerate(zip((0, 50, 100), (0.3, *curve), strict=True))
    ]
    name = f"{config['planner']}-{config['acquisition']}-{config['dataset']}-s{seed}-{len(list(folder.glob('*')))}"
    record = {"config": {**config, "seed": seed}, "iterations": rows, "job": name, "seconds": {"job": 300.0}}
    if copied:
        record["reused_from"] = f"study_planners/{name}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps(record))


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    """docs/studies: study_planners, study_mapping, study_acquisition (cmaes only) and study_planners_dubai records."""
    root = tmp_path_factory.mktemp("docs") / "studies"
    for (planner, acquisition), curves in PLANNERS.items():
        for seed, curve in enumerate(curves):
            config = {"planner": planner, "acquisition": acquisition, "dataset": "synthetic"}
            if planner == "coverage" and seed == 1:  # an int rate (as an override gives it) pairs with 0.0
                config["mapping.sensor_rate_hz"] = 0
            write_job(root / "study_planners" / "jobs", config, curve, seed)
    # another sensor rate in the planner study: it pairs with nothing (every other factor must match)
    write_job(
        root / "study_planners" / "jobs",
        {"planner": "local", "acquisition": "bald_mc", "dataset": "synthetic", "mapping.sensor_rate_hz": 1.0},
        (0.9, 0.9),
        0,
    )
    for (planner, informed), curves in MAPPING.items():
        for seed, curve in enumerate(curves):
            config = {"planner": planner, "acquisition": "bald_mc", "dataset": "synthetic"}
            write_job(root / "study_mapping" / "jobs", {**config, "mapping.informed_prior": informed}, curve, seed)
    for acquisition, curves in ACQUISITION.items():
        for seed, curve in enumerate(curves):
            config = {"planner": "cmaes", "acquisition": acquisition, "dataset": "synthetic"}
            write_job(root / "study_acquisition" / "jobs", config, curve, seed, copied=acquisition == "bald_mc")
    for (planner, acquisition), curves in DUBAI.items():
        config = {"planner": planner, "acquisition": acquisition, "dataset": "dubai"}
        write_job(root / "study_planners_dubai" / "jobs", config, curves[0], 0)
    return root


@pytest.fixture(scope="module")
def data(root) -> dict:
    study.main(["--all", str(root)])  # the one rebuild command: every study report, then the findings page
    return json.loads((root.parent / "findings.json").read_text())


def paired(treatment: list, reference: list) -> tuple[float, float]:
    return ci([auc(t) - auc(r) for t, r in zip(treatment, reference, strict=True)])


def check(result: dict, treatment: list, reference: list) -> None:
    mean, half = paired(treatment, reference)
    assert result["auc_miou"]["n"] == 3 and result["seeds"] == [0, 1, 2]
    assert result["auc_miou"]["mean"] == pytest.approx(mean)
    assert result["auc_miou"]["half"] == pytest.approx(half)
    assert result["auc_miou"]["ci95"] == pytest.approx([mean - half, mean + half])
    final, final_half = ci([t[1] - r[1] for t, r in zip(treatment, reference, strict=True)])
    assert result["final_miou"]["mean"] == pytest.approx(final)
    assert result["final_miou"]["half"] == pytest.approx(final_half)
    assert result["common_range"] == [0.0, 100.0]


def by_label(claim: dict) -> dict[str, dict]:
    return {r["label"]: r for r in claim["comparisons"]}


def test_c1_supported_with_effects_and_images_to_reach(data):
    c1 = data["worlds"]["synthetic"]["C1"]
    results = by_label(c1)
    check(results["cmaes vs coverage"], PLANNERS["cmaes", "bald_mc"], PLANNERS["coverage", "bald_mc"])
    check(results["mcts vs coverage"], PLANNERS["mcts", "bald_mc"], PLANNERS["coverage", "bald_mc"])
    assert results["cmaes vs coverage"]["result"] == results["mcts vs coverage"]["result"] == "above"
    # frontier is optional: no records, left out of the verdict
    assert results["frontier vs coverage"]["result"] == "not measured" and c1["verdict"] == "supported"
    # coverage's final mIoU per seed 0.50, 0.52, 0.48; cmaes has 0.50, 0.51, 0.49 at 50 images
    reach = results["cmaes vs coverage"]["to_reach"]
    assert reach["per_seed"] == {"0": 50.0, "1": 100.0, "2": 50.0} and reach["reached"] == 3
    assert reach["mean_images"] == pytest.approx(200 / 3) and reach["reference_final_images"] == 100.0
    # mcts: 0.48 < 0.50, 0.55 at 100; 0.46 < 0.52, 0.58; 0.47 < 0.48, 0.54
    assert results["mcts vs coverage"]["to_reach"]["per_seed"] == {"0": 100.0, "1": 100.0, "2": 100.0}


def test_mechanism_words_follow_the_controls(data):
    mechanism = {m["planner"]: m for m in data["worlds"]["synthetic"]["C1"]["mechanism"]}
    cmaes = mechanism["cmaes"]
    check(cmaes["versus"]["random"], PLANNERS["cmaes", "bald_mc"], PLANNERS["cmaes", "random"])
    check(cmaes["versus"]["uniform"], PLANNERS["cmaes", "bald_mc"], PLANNERS["cmaes", "uniform"])
    assert cmaes["versus"]["random"]["result"] == "overlaps" and cmaes["versus"]["uniform"]["result"] == "above"
    # The win survives the control: cmaes with random in bald_mc's place beats coverage too.
    (own,) = cmaes["controls_win"]["random"]
    check(own, PLANNERS["cmaes", "random"], PLANNERS["coverage", "bald_mc"])
    assert own["result"] == "above"
    won, won_half = paired(PLANNERS["cmaes", "random"], PLANNERS["coverage", "bald_mc"])
    assert (
        "bald_mc does not beat random, and cmaes with random beats coverage as well (with random vs coverage: "
        f"{won:+.3f} [{won - won_half:+.3f}, {won + won_half:+.3f}] (n=3)): cmaes's win over coverage does not need "
        "the uncertainty score: it comes from where cmaes flies" in cmaes["text"]
    )
    mean, half = paired(PLANNERS["cmaes", "bald_mc"], PLANNERS["cmaes", "random"])
    assert f"bald_mc − random: {mean:+.3f} [{mean - half:+.3f}, {mean + half:+.3f}] (n=3)" in cmaes["text"]
    mcts = mechanism["mcts"]
    assert mcts["versus"]["random"]["result"] == mcts["versus"]["uniform"]["result"] == "above"
    assert "bald_mc beats random and uniform: the uncertainty score adds to where mcts flies" in mcts["text"]
    assert "not measured" in mechanism["frontier"]["text"]


def test_a_win_the_control_does_not_share_is_not_put_down_to_the_flight():
    """bald_mc does not beat random, but the planner with random does not beat coverage: the mechanism stays open."""
    claim = next(c for c in findings.CLAIMS if c.key == "C1")
    overlaps = {"n": 3, "mean": 0.01, "half": 0.02, "ci95": [-0.01, 0.03]}
    versus = {"random": {"result": "overlaps", "auc_miou": overlaps}, "uniform": {"result": "not measured"}}
    own = {"result": "overlaps", "auc_miou": overlaps, "reference": {"planner": "coverage", "acquisition": "bald_mc"}}
    text = findings._mechanism_words("cmaes", claim, versus, ["cmaes vs coverage"], {"random": [own]})
    assert "but cmaes with random is not shown to beat coverage (with random vs coverage: +0.010" in text
    assert "what cmaes's win owes to the uncertainty score is open" in text and "flies" not in text
    shared = {**own, "result": "above"}
    text = findings._mechanism_words("cmaes", claim, versus, ["cmaes vs coverage"], {"random": [shared]})
    assert "cmaes with random beats coverage as well" in text and "comes from where cmaes flies" in text


def test_c2_not_supported_when_one_comparison_lies_below_zero(data):
    c2 = data["worlds"]["synthetic"]["C2"]
    results = by_label(c2)
    frontier = results["frontier, informed prior on vs off, sensor 0 Hz"]
    check(frontier, MAPPING["frontier", True], MAPPING["frontier", False])
    assert frontier["result"] == "below"
    cmaes = results["cmaes, informed prior on vs off, sensor 0 Hz"]
    check(cmaes, MAPPING["cmaes", True], MAPPING["cmaes", False])
    assert cmaes["result"] == "above"
    assert results["mcts, informed prior on vs off, sensor 0 Hz"]["result"] == "not measured"
    assert c2["verdict"] == "not supported" and c2["mechanism"] == []


def test_c3_inconclusive(data):
    synthetic = data["worlds"]["synthetic"]
    results = by_label(synthetic["C3"])
    check(results["mcts vs local"], PLANNERS["mcts", "bald_mc"], PLANNERS["local", "bald_mc"])
    check(results["cmaes vs local"], PLANNERS["cmaes", "bald_mc"], PLANNERS["local", "bald_mc"])
    assert results["mcts vs local"]["result"] == "overlaps" and results["cmaes vs local"]["result"] == "above"
    assert synthetic["C3"]["verdict"] == "inconclusive"


def test_c4_missing_required_groups_and_its_mechanism_words(data):
    c4 = data["worlds"]["synthetic"]["C4"]
    results = by_label(c4)
    for other in ("entropy", "novelty"):
        check(results[f"cmaes: bald_mc vs {other}"], ACQUISITION["bald_mc"], ACQUISITION[other])
        assert results[f"cmaes: bald_mc vs {other}"]["result"] == "above"
    assert results["cmaes: bald_ensemble vs entropy"]["result"] == "not measured"
    assert results["mcts: bald_mc vs novelty"]["result"] == "not measured"
    assert c4["verdict"] == "inconclusive" and c4["jobs"] == 12  # wins, but required groups ran no job
    cmaes = {m["planner"]: m for m in c4["mechanism"]}["cmaes"]
    assert cmaes["versus"]["random"]["result"] == "overlaps" and cmaes["versus"]["uniform"]["auc_miou"]["n"] == 0
    assert [r["reference"]["acquisition"] for r in cmaes["controls_win"]["random"]] == ["entropy", "novelty"]
    for own, other in zip(cmaes["controls_win"]["random"], ("entropy", "novelty"), strict=True):
        check(own, ACQUISITION["random"], ACQUISITION[other])
        assert own["result"] == "above"
    assert "bald_mc does not beat random, and cmaes with random beats entropy and novelty as well (" in cmaes["text"]
    assert cmaes["text"].endswith(
        "cmaes's win over entropy and novelty says that they do worse than a score "
        "without uncertainty, not that the Bayesian score helps (uniform not measured)."
    )


def test_dubai_one_pair_is_inconclusive_and_its_other_studies_are_not_measured(data):
    dubai = data["worlds"]["dubai"]
    results = by_label(dubai["C1"])
    one = results["cmaes vs coverage"]
    assert one["auc_miou"]["n"] == 1 and one["result"] == "too few"
    assert one["auc_miou"]["mean"] == pytest.approx(auc((0.34, 0.39)) - auc((0.30, 0.35)))
    assert results["mcts vs coverage"]["result"] == "not measured"  # required: the verdict cannot be supported
    assert dubai["C1"]["verdict"] == "inconclusive"
    assert [dubai[k]["verdict"] for k in ("C2", "C3", "C4")] == ["not measured"] * 3
    assert all(r["auc_miou"]["n"] == 0 for r in dubai["C4"]["comparisons"])
    cmaes = {m["planner"]: m for m in dubai["C1"]["mechanism"]}["cmaes"]
    assert (
        "one pair against random: too few to tell what the uncertainty score adds (uniform not measured)"
        in cmaes["text"]
    )
    assert (
        dubai["C2"]["commands"][0]
        == "python -m ippal.sweep -m experiment=study_mapping dataset=dubai seed=0,1,2 sweep.name=study_mapping_dubai"
    )


def test_the_page(root, data):
    text = (root.parent / "findings.md").read_text()
    assert "| [study_planners](studies/study_planners/report.md) | 25 | 2.1 h; 5.0 min (25 timed) |" in text
    assert "| [study_planners_dubai](studies/study_planners_dubai/report.md) | 3 |" in text
    assert "| [study_acquisition](studies/study_acquisition/report.md) | 12 (3) |" in text, "3 copies of the 12"
    assert "52 records in all: 49 jobs run, 3 copies of a job of another study." in text
    assert "## World: synthetic" in text and "## World: dubai" in text
    assert (
        "### C1 (synthetic): Active (map-based) planners need fewer labelled images than coverage — supported" in text
    )
    mean, half = paired(PLANNERS["cmaes", "bald_mc"], PLANNERS["coverage", "bald_mc"])
    assert f"| cmaes vs coverage | 3 | {mean:+.3f} [{mean - half:+.3f}, {mean + half:+.3f}] (n=3) |" in text
    assert "67 (3/3 seeds; coverage ends at 100) | above |" in text
    assert "+0.030 (n=1, no interval)" in text  # dubai: (0.34 - 0.30) * 2 / 4 + (0.39 - 0.35) / 4
    assert (
        "python -m ippal.sweep -m experiment=study_acquisition dataset=dubai seed=0,1,2"
        " sweep.name=study_acquisition_dubai\n" in text
    )
    assert "Verdict rule:" in text and (root / "study_planners" / "report.md").is_file()


def test_no_records_every_claim_not_measured(tmp_path):
    (tmp_path / "studies").mkdir()
    study.main(["--all", str(tmp_path / "studies")])  # no study folder: only the findings page
    data = json.loads((tmp_path / "findings.json").read_text())
    assert data["studies"] == []
    assert {w: {k: c["verdict"] for k, c in claims.items()} for w, claims in data["worlds"].items()} == {
        w: dict.fromkeys(("C1", "C2", "C3", "C4"), "not measured") for w in ("synthetic", "dubai")
    }
    text = (tmp_path / "findings.md").read_text()
    assert "Records used: none yet" in text
    findings.main([str(tmp_path / "studies"), "--out", str(tmp_path / "page" / "claims.md")])
    assert (tmp_path / "page" / "claims.md").read_text() == text
    assert json.loads((tmp_path / "page" / "claims.json").read_text()) == data
    assert (
        "python -m ippal.report.study --collect sweeps/study_planners_dubai docs/studies/study_planners_dubai" in text
    )


def test_the_committed_page_is_what_the_committed_records_give(tmp_path):
    """docs/findings.md is generated: rebuild it (`python -m ippal.report.study --all docs/studies`) when the
    records or this module change."""
    docs = Path(__file__).resolve().parents[2] / "docs"
    findings.write_findings(docs / "studies", tmp_path / "findings.md")
    for name in ("findings.md", "findings.json"):
        assert (tmp_path / name).read_text() == (docs / name).read_text(), f"rebuild docs/{name}"


def test_verdict_rule():
    def result(side: str, required: bool = True) -> dict:
        return {"result": side, "required": required}

    assert findings.verdict([result("above"), result("above"), result("not measured", required=False)]) == "supported"
    assert findings.verdict([result("above"), result("too few")]) == "inconclusive"
    assert findings.verdict([result("above"), result("not measured")]) == "inconclusive"  # a required one missing
    assert findings.verdict([result("overlaps"), result("below"), result("not measured")]) == "not supported"
    assert findings.verdict([result("not measured"), result("not measured", required=False)]) == "not measured"
    assert findings.verdict([result("not measured", required=False), result("above", required=False)]) == "supported"
    assert findings.side_of({"n": 3, "ci95": [0.001, 0.2]}) == "above"
    assert findings.side_of({"n": 3, "ci95": [-0.2, 0.0]}) == "overlaps"  # touching 0 is not below it
    assert findings.side_of({"n": 1, "ci95": [math.nan, math.nan]}) == "too few"


def test_a_bad_record_or_folder_is_named(tmp_path):
    with pytest.raises(DataError, match="no such studies folder"):
        findings.write_findings(tmp_path / "typo")

    (tmp_path / "study_mapping" / "jobs").mkdir(parents=True)
    (tmp_path / "study_mapping" / "jobs" / "x.json").write_text(json.dumps({"config": {}, "iterations": []}))
    with pytest.raises(DataError, match=r"x\.json: 'config' must hold"):
        findings.findings(tmp_path)


def test_where_the_difference_comes_from_class_by_class(tmp_path):
    """Treatment and reference differ in one class only: that class's share is the whole Δ AUC mIoU, the other's is
    0, and the shares sum to Δ AUC mIoU (mIoU the plain mean of the two classes' IoU)."""
    folder = tmp_path / "study_planners" / "jobs"
    folder.mkdir(parents=True)
    water = {"coverage": [(0.2, 0.3), (0.1, 0.3), (0.2, 0.2)], "cmaes": [(0.5, 0.7), (0.3, 0.6), (0.6, 0.6)]}
    for planner, curves in water.items():
        for seed, (w50, w100) in enumerate(curves):
            rows = []
            for k, (x, w) in enumerate(zip((0, 50, 100), (0.1, w50, w100), strict=True)):
                ious = {"land": 0.6 + 0.01 * seed, "water": w}
                rows.append(
                    {"iteration": k, "labelled_images": x, "miou": sum(ious.values()) / 2, "per_class_iou": ious}
                )
            name = f"{planner}-bald_mc-synthetic-s{seed}"
            config = {"planner": planner, "acquisition": "bald_mc", "dataset": "synthetic", "seed": seed}
            (folder / f"{name}.json").write_text(json.dumps({"config": config, "iterations": rows, "job": name}))
    result = by_label(findings.findings(tmp_path)["worlds"]["synthetic"]["C1"])["cmaes vs coverage"]
    shares = result["auc_miou_by_class"]
    assert shares["land"]["mean"] == pytest.approx(0.0) and shares["land"]["n"] == 3
    # water's AUC over [0, 100]: (0.1 + 2 w50 + w100) / 4; its share is half of the paired difference
    expected = [
        ((2 * t[0] + t[1]) - (2 * r[0] + r[1])) / 4 / 2 for t, r in zip(water["cmaes"], water["coverage"], strict=True)
    ]
    assert shares["water"]["mean"] == pytest.approx(sum(expected) / 3)
    assert shares["water"]["half"] == pytest.approx(ci(expected)[1])
    assert shares["water"]["mean"] + shares["land"]["mean"] == pytest.approx(result["auc_miou"]["mean"])
    page = findings.markdown(findings.findings(tmp_path))
    assert "| comparison | land | water |" in page
    assert f"| cmaes vs coverage | +0.000 [+0.000, +0.000] | {findings._short(shares['water'])} |" in page
    assert "The largest share where the interval of Δ AUC mIoU excludes 0: cmaes vs coverage: water, " in page
    # without water, what is left is land's share: 0 in every pair
    rest = result["auc_miou_without_largest"]
    assert rest["class"] == "water" and rest["mean"] == pytest.approx(0.0) and rest["n"] == 3
    assert re.search(r"\(100 %; the other classes together [+-]0\.000 \[[+-]0\.000, [+-]0\.000\], overlaps 0\)\.", page)


def test_a_job_without_per_class_iou_gives_no_rest_and_no_crash(tmp_path):
    """One side's records lack ``per_class_iou`` (records of an older format): the class split has no pairs and
    the page names no largest share."""
    folder = tmp_path / "study_planners" / "jobs"
    folder.mkdir(parents=True)
    for planner, level in (("coverage", 0.4), ("cmaes", 0.5)):
        for seed in range(3):
            rows = []
            for k, x in enumerate((0, 50, 100)):
                row = {"iteration": k, "labelled_images": x, "miou": level + 0.01 * (seed + k)}
                if planner == "cmaes":
                    row["per_class_iou"] = {"land": row["miou"], "water": row["miou"]}
                rows.append(row)
            name = f"{planner}-bald_mc-synthetic-s{seed}"
            config = {"planner": planner, "acquisition": "bald_mc", "dataset": "synthetic", "seed": seed}
            (folder / f"{name}.json").write_text(json.dumps({"config": config, "iterations": rows, "job": name}))
    data = findings.findings(tmp_path)
    result = by_label(data["worlds"]["synthetic"]["C1"])["cmaes vs coverage"]
    assert result["result"] == "above" and result["auc_miou_without_largest"] is None
    assert all(d["n"] == 0 for d in result["auc_miou_by_class"].values())
    assert "The largest share" not in findings.markdown(data)

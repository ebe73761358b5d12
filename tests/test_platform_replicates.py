"""The platform-replicates benchmark (benchmarks/platform_replicates.py): pairs, differences, seed spread."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

from ippal.config.platform import LEGACY
from tests.conftest import PROJECT_ROOT

_spec = importlib.util.spec_from_file_location(
    "platform_replicates", PROJECT_ROOT / "benchmarks" / "platform_replicates.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

NEW = {**LEGACY, "cpu_vendor": "AuthenticAMD", "cpu_model": "AMD EPYC"}


def _record(root: Path, study: str, name: str, seed: int, curve: list[float], digest: str, platform: dict) -> None:
    rows = [{"iteration": k, "labelled_images": 50 * k, "miou": v} for k, v in enumerate(curve)]
    config = {"planner": "cmaes", "acquisition": "bald_mc", "dataset": "dubai", "seed": seed, "pretrain.seed": seed}
    data = {"job": name, "config": config, "iterations": rows, "results_digest": digest, "platform": platform}
    (root / study / "jobs").mkdir(parents=True, exist_ok=True)
    (root / study / "jobs" / f"{name}.json").write_text(json.dumps(data))


def test_configs_made_on_two_platforms_pair_and_the_seed_spread_is_the_old_platforms(tmp_path):
    _record(tmp_path, "planners", "a-s0", 0, [0.50, 0.60, 0.70], "d0", LEGACY)
    _record(tmp_path, "planners", "a-s1", 1, [0.52, 0.62, 0.74], "d1", LEGACY)
    _record(tmp_path, "acquisition", "3-a-s0", 0, [0.48, 0.60, 0.66], "d0", NEW)  # run again on the new one
    _record(tmp_path, "acquisition", "4-a-s1", 1, [0.52, 0.62, 0.74], "d1", LEGACY)  # a copy: one platform
    rows = bench.replicates([tmp_path])
    assert len(rows) == 1 and rows[0]["job"] == "a-s0" and rows[0]["studies"] == ["planners", "acquisition"]
    assert rows[0]["start_miou"] == [0.50, 0.48] and rows[0]["final_miou"] == [0.70, 0.66]
    # AUC over 0-100 images, trapezoids: (0.50 + 2 * 0.60 + 0.70) / 4 against (0.48 + 1.20 + 0.66) / 4
    assert rows[0]["auc_miou"] == pytest.approx([0.6, 0.585])
    stats = bench.summary(rows, [tmp_path])
    assert stats["final_miou"]["difference"]["mean"] == pytest.approx(-0.04)
    assert stats["auc_miou"]["absolute"]["mean"] == pytest.approx(0.015)
    spread = stats["old_platform_seed_spread"]
    # the old platform's config over seeds 0 and 1 (in "planners"; "acquisition" holds one seed of it)
    assert spread["configs"] == 1 and spread["final_miou_sd"] == pytest.approx(math.sqrt(2) * 0.02)
    assert "a-s0 | 0.5000 → 0.4800" in bench.markdown(rows, stats)


def test_the_interval_is_over_seeds_because_the_pairs_of_a_seed_share_its_networks(tmp_path):
    """Seed 0 has two pairs (final mIoU -0.04 and 0.00: mean -0.02), seed 1 one (+0.02): the mean over
    seeds is 0 with a t-interval of 1 degree of freedom, t(0.975, 1) = 12.706 times 0.02; the three pairs'
    mean (-0.0067) is printed without an interval."""
    for name, seed, old, new, digest in (
        ("a-s0", 0, 0.70, 0.66, "d0"),
        ("b-s0", 0, 0.70, 0.70, "d2"),
        ("a-s1", 1, 0.70, 0.72, "d1"),
    ):
        _record(tmp_path, "planners", name, seed, [0.5, 0.6, old], digest, LEGACY)
        _record(tmp_path, "acquisition", f"9-{name}", seed, [0.5, 0.6, new], digest, NEW)
    _record(tmp_path, "planners", "c-s0", 0, [0.5, 0.6, 0.7], "d3", LEGACY)  # the old platform holds the most
    rows = bench.replicates([tmp_path])
    stats = bench.summary(rows, [tmp_path])
    seeds = stats["final_miou"]["over_seeds"]
    assert seeds["n"] == 2 and seeds["mean"] == pytest.approx(0.0, abs=1e-12)
    assert seeds["ci95"] == pytest.approx([-12.7062 * 0.02, 12.7062 * 0.02], abs=1e-4)
    assert stats["per_seed"]["dubai s0"]["final_miou"] == pytest.approx(-0.02)
    line = next(s for s in bench.markdown(rows, stats).splitlines() if s.startswith("- final mIoU"))
    assert "+0.0000 [-0.2541, +0.2541] over 2 seeds" in line and "over the 3 pairs" in line and "-0.0067" in line


def test_records_kept_under_a_second_root_pair_once_and_each_pair_of_platforms_is_its_own_comparison(tmp_path):
    """A study run again on a third platform replaces its records under docs/studies (same names); the old
    ones, kept under a second root, still pair. A record under both roots is one job (the seed spread would
    otherwise count it twice), and a config made on three platforms gives a row to each pair of them."""
    third = {**NEW, "isa": ["avx2"]}  # another AMD EPYC: AVX2 only
    studies, kept = tmp_path / "studies", tmp_path / "kept"
    _record(studies, "planners", "a-s0", 0, [0.50, 0.60, 0.70], "d0", LEGACY)
    _record(studies, "planners", "a-s1", 1, [0.50, 0.60, 0.74], "d1", LEGACY)
    _record(studies, "acquisition", "3-a-s0", 0, [0.50, 0.60, 0.66], "d0", NEW)
    _record(kept, "planners", "a-s1", 1, [0.50, 0.60, 0.74], "d1", LEGACY)  # the same job, kept twice
    _record(kept, "labelling", "b-s0", 0, [0.50, 0.60, 0.68], "d2", LEGACY)  # replaced in studies by:
    _record(studies, "labelling", "b-s0", 0, [0.50, 0.60, 0.69], "d2", third)
    _record(studies, "robustness", "a-s0", 0, [0.50, 0.60, 0.71], "d0", third)  # d0 on all three
    rows = bench.replicates([studies, kept])
    pairs = sorted((r["job"], r["final_miou"][0], r["final_miou"][1]) for r in rows)
    assert pairs == [("a-s0", 0.70, 0.66), ("a-s0", 0.70, 0.71), ("a-s0", 0.71, 0.66), ("b-s0", 0.68, 0.69)]
    found = bench.comparisons(rows, [studies, kept])
    assert [len(c["rows"]) for c in found] == [2, 1, 1]
    assert [len({tuple(r["platforms"]) for r in c["rows"]}) for c in found] == [1, 1, 1]
    spread = found[0]["summary"]["old_platform_seed_spread"]
    assert spread["configs"] == 1 and spread["final_miou_sd"] == pytest.approx(math.sqrt(2) * 0.02)  # 0.70, 0.74

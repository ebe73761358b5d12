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
    rows = bench.replicates(tmp_path)
    assert len(rows) == 1 and rows[0]["job"] == "a-s0" and rows[0]["studies"] == ["planners", "acquisition"]
    assert rows[0]["start_miou"] == [0.50, 0.48] and rows[0]["final_miou"] == [0.70, 0.66]
    # AUC over 0-100 images, trapezoids: (0.50 + 2 * 0.60 + 0.70) / 4 against (0.48 + 1.20 + 0.66) / 4
    assert rows[0]["auc_miou"] == pytest.approx([0.6, 0.585])
    stats = bench.summary(rows, tmp_path)
    assert stats["final_miou"]["difference"]["mean"] == pytest.approx(-0.04)
    assert stats["auc_miou"]["absolute"]["mean"] == pytest.approx(0.015)
    spread = stats["old_platform_seed_spread"]
    # the old platform's config over seeds 0 and 1 (in "planners"; "acquisition" holds one seed of it)
    assert spread["configs"] == 1 and spread["final_miou_sd"] == pytest.approx(math.sqrt(2) * 0.02)
    assert "a-s0 | 0.5000 → 0.4800" in bench.markdown(rows, stats)

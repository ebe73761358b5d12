"""DVC composes conf/ itself for `dvc exp run -S ...`: it must give exactly what `ippal compose` gives."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ippal.config.compose import HEADER, compose, to_yaml
from tests.conftest import PROJECT_ROOT

DVC_COMPOSE = """
import sys
from dvc.utils.hydra import compose_and_dump
compose_and_dump(sys.argv[1], sys.argv[2], None, "config", sys.argv[3], sys.argv[4:])
"""


@pytest.mark.parametrize(
    "overrides",
    [[], ["planner=mcts"], ["acquisition=novelty", "seed=3", "mission.budget_s=900"], ["experiment=tiny"]],
    ids=lambda o: " ".join(o) or "default",
)
def test_dvc_composition_equals_ippal_compose(tmp_path, overrides):
    out = tmp_path / "params.yaml"
    # A fresh interpreter, as DVC runs it: the schema is registered only through the Hydra plugin.
    result = subprocess.run(
        [sys.executable, "-c", DVC_COMPOSE, str(out), str(PROJECT_ROOT / "conf"), str(PROJECT_ROOT), *overrides],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    ours = to_yaml(compose(overrides, PROJECT_ROOT / "conf"))
    assert ours.startswith(HEADER)
    assert out.read_text() == ours[len(HEADER) :]

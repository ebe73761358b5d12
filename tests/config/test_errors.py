"""Bad configuration fails at `ippal compose` (or when a stage loads params.yaml) with the full key."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ippal.config.compose import compose, dvc_lock_free, to_yaml, write_params
from ippal.config.params import load_params, typed_section
from ippal.core.errors import ConfigError, DataError, IppalError
from ippal.mission.config import MissionConfig
from tests.conftest import PROJECT_ROOT, compose_params


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ("mission.budget_s=-5", r"'mission\.budget_s' = -5\.0: expected a positive flight-time budget"),
        ("mission.budget_s=abc", r"'mission\.budget_s' = 'abc': expected a number"),
        (
            "uav.camera.fov_deg=90",
            r"'uav\.camera\.fov_deg' = '90': expected a list \[\.\.\.\] \(a single value was given\)",
        ),
        ("uav.camera.resolution_px=[60,64]", r"'uav\.camera\.resolution_px' = \(60, 64\): expected .*multiple of 8"),
        ("labelling.mode=robot", r"'labelling\.mode' = 'robot': expected one of \['oracle', 'human'\]"),
        ("labelling.tool=cvat", r"'labelling\.tool' = 'cvat': expected one of \['png', 'labelstudio'\]"),
        ("dataset.sets.val_fraction=2", r"'dataset\.sets\.val_fraction' = 2\.0: expected a fraction in \(0, 1\)"),
        ("num_missions=0", r"'num_missions' = 0: expected at least 1 mission"),
        ("planner.horizon=0", r"'planner' = .*horizon.*0.*expected valid arguments for CMAESPlanner"),
        ("planner.horizon=abc", r"'planner\.horizon' = 'abc': expected an integer"),
        ("model.dropout=abc", r"'model\.dropout' = 'abc': expected a number"),
        # BALD needs T >= 2 samples: a deterministic pass is refused before pre-training, not at mission@0.
        ("inference.method=deterministic", r"'inference\.method' = 'deterministic': expected .*T >= 2 .*BALD"),
        (
            "acquisition=bald_ensemble model.ensemble_size=1",
            r"'model\.ensemble_size' = 1: expected at least 2 ensemble members",
        ),
    ],
)
def test_bad_values_fail_at_compose_naming_the_full_key(override, pattern):
    with pytest.raises(ConfigError, match=pattern):
        compose_params(override.split())


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ("+mision.budget_s=5", r"'mision' = \{'budget_s': 5\}: expected one of the known keys"),
        ("+mission.budgett_s=5", r"'mission\.budgett_s' = 5: expected one of the known keys of 'mission'"),
        ("+uav.camera.zoom=2", r"'uav\.camera\.zoom' = 2: expected one of the known keys of 'uav\.camera'"),
        ("+planner.bogus=1", r"'planner\.bogus' = 1: expected one of the parameters of CMAESPlanner: horizon"),
        ("+model.depth=3", r"'model\.depth' = 3: expected one of the parameters of UNet: base, dropout"),
        ("mision.budget_s=5", r"'mision' = '5': expected a known key"),
    ],
)
def test_unknown_keys_are_refused_even_with_plus(override, pattern):
    with pytest.raises(ConfigError, match=pattern):
        compose_params([override])


def test_unimportable_target_lists_the_group_choices():
    with pytest.raises(
        ConfigError, match=r"'planner\._target_' = 'ippal\.planning\.nope\.X'.*choices: cmaes, coverage"
    ):
        compose_params(["planner._target_=ippal.planning.nope.X"])


def test_unknown_option_lists_the_available_ones():
    with pytest.raises(ConfigError, match=r"(?s)overrides.*Available options in 'planner'.*cmaes"):
        compose_params(["planner=nonexistent"])


def test_sweep_primary_has_its_own_schema():
    cfg = compose(["experiment=planner_grid"], PROJECT_ROOT / "conf", config_name="sweep")
    assert cfg.sweep.name == "planner_grid" and cfg.tracking.experiment == "planner_grid"
    with pytest.raises(ConfigError, match=r"'sweep\.nmae'"):
        compose(["+sweep.nmae=x"], PROJECT_ROOT / "conf", config_name="sweep")
    with pytest.raises(ConfigError, match=r"'sweep\.tracking' = 'cloud': expected one of \['sqlite', 'server'\]"):
        compose(["sweep.tracking=cloud"], PROJECT_ROOT / "conf", config_name="sweep")
    with pytest.raises(ConfigError, match=r"'sweep'"):  # the experiment's tree has no sweep section
        compose(["+sweep.name=x"], PROJECT_ROOT / "conf")


# --------------------------------------------------------------------------- params.yaml in stages
def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_hand_edited_num_missions_is_refused(tmp_path):
    data = yaml.safe_load(to_yaml(compose_params()))
    data["num_missions"] = 3  # edited by hand, iterations left at 10
    with pytest.raises(
        DataError, match=r"'iterations' \(10 items\) do not match num_missions = 3.*run `ippal compose`"
    ):
        load_params(_write(tmp_path, data))
    data["iterations"] = data["iterations"][:3]
    assert load_params(_write(tmp_path, data)).num_missions == 3


def test_stage_sections_are_checked_with_full_keys(tmp_path):
    data = yaml.safe_load(to_yaml(compose_params()))
    data["mission"]["budget_s"] = "soon"
    params = load_params(_write(tmp_path, data))
    with pytest.raises(ConfigError, match=r"'mission\.budget_s' = 'soon': expected a number"):
        typed_section(params, "mission", MissionConfig)
    data["mission"] = {"budget_s": 60, "typo": 1}
    params = load_params(_write(tmp_path, data))
    with pytest.raises(ConfigError, match=r"'mission\.typo' = 1: expected one of the known keys"):
        typed_section(params, "mission", MissionConfig)
    del data["mission"]
    with pytest.raises(ConfigError, match=r"'mission' = None: expected a section"):
        typed_section(load_params(_write(tmp_path, data)), "mission", MissionConfig)


# --------------------------------------------------------------------------- IPPAL_REALDATA
def test_missing_real_data_says_to_compose_again(tmp_path, monkeypatch):
    from ippal.config.structured import build
    from ippal.world.config import DatasetConfig
    from ippal.world.sources import build_worlds

    monkeypatch.setenv("IPPAL_REALDATA", str(tmp_path / "nowhere"))
    cfg = compose_params(["dataset=dubai"])
    assert cfg.dataset.root == f"{tmp_path / 'nowhere'}/dubai-mbrsc-hitl", "resolved when composing"
    dataset = build(DatasetConfig, cfg.dataset, "dataset")
    monkeypatch.setenv("IPPAL_REALDATA", str(PROJECT_ROOT))  # set too late: params are fixed
    with pytest.raises(DataError, match=r"IPPAL_REALDATA.*run `ippal compose dataset=dubai` again") as info:
        build_worlds(dataset, tmp_path)
    assert "only for `dvc repro` has no effect" in str(info.value)


# --------------------------------------------------------------------------- DVC's repository lock
HOLD_LOCK = """
import sys, time
from dvc.lock import make_lock
lock = make_lock(sys.argv[1])
lock.lock()
print("locked", flush=True)
sys.stdin.readline()
lock.unlock()
"""


def test_compose_refuses_while_dvc_holds_the_repository_lock(tmp_path):
    (tmp_path / ".dvc" / "tmp").mkdir(parents=True)
    out = tmp_path / "params.yaml"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(tmp_path / ".dvc" / "tmp" / "lock")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(IppalError, match="DVC is running in .*params.yaml was not changed"):
            write_params(out, [], PROJECT_ROOT / "conf")
        assert not out.exists()
        env = {**os.environ, "IPPAL_ROOT": str(PROJECT_ROOT)}
        cli = [sys.executable, "-m", "ippal.cli", "compose", "--output", str(out)]
        result = subprocess.run(cli, env=env, capture_output=True, text=True, timeout=300)
        assert result.returncode == 2 and result.stderr.startswith("error: DVC is running")
        assert len(result.stderr.strip().splitlines()) == 1
    finally:
        holder.communicate("\n", timeout=30)
    write_params(out, [], PROJECT_ROOT / "conf")
    assert yaml.safe_load(out.read_text())["planner"]["name"] == "cmaes"
    with dvc_lock_free(tmp_path):  # and DVC cannot start while compose writes
        from dvc.lock import LockError, make_lock

        with pytest.raises(LockError):
            make_lock(str(tmp_path / ".dvc" / "tmp" / "lock")).lock()


def test_compose_refuses_while_dvc_holds_a_hardlink_lock(tmp_path):
    """DVC with core.hardlink_lock takes a flufl lock: a hard link to its claim file."""
    from dvc.lock import make_lock

    (tmp_path / ".dvc" / "tmp").mkdir(parents=True)
    lock = make_lock(
        str(tmp_path / ".dvc" / "tmp" / "lock"), tmp_dir=str(tmp_path / ".dvc" / "tmp"), hardlink_lock=True
    )
    lock.lock()
    try:
        with pytest.raises(IppalError, match="DVC is running"):
            write_params(tmp_path / "params.yaml", [], PROJECT_ROOT / "conf")
    finally:
        lock.unlock()
    write_params(tmp_path / "params.yaml", [], PROJECT_ROOT / "conf")


@pytest.mark.parametrize(
    "override", ["evaluation.inference={method: deterministic}", "evaluation.inference.method=deterministic"]
)
def test_override_into_a_null_section_says_how_to_set_it(override):
    """OmegaConf cannot merge into a null typed section: a clear error with the form that works, not a traceback."""
    with pytest.raises(ConfigError, match=r"evaluation=\{inference: \{method: deterministic\}\}"):
        compose([override])
    cfg = compose(["evaluation={inference: {method: deterministic}}"])  # the form the message gives works
    assert cfg.evaluation.inference.method == "deterministic"

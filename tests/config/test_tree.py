"""The typed tree: every option of every conf/ group composes and builds; every default has one home."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import typing
from pathlib import Path

import pytest
import torch
import yaml
from omegaconf import OmegaConf

from ippal.config.structured import build
from ippal.config.targets import instantiate
from ippal.learning.models import NetworkSpec
from ippal.schema import TARGET_GROUPS, ExperimentConfig, target_schema
from ippal.world.config import DatasetConfig
from tests.conftest import PROJECT_ROOT, compose_params

CONF = PROJECT_ROOT / "conf"
GROUPS = ("dataset", "model", "acquisition", "planner", "experiment")
OPTIONS = [(group, path.stem) for group in GROUPS for path in sorted((CONF / group).glob("*.yaml"))]


def _primary(group: str, name: str) -> str:
    """Options that configure the sweep runner (``sweep``/``hydra`` keys) compose with conf/sweep.yaml."""
    raw = yaml.safe_load((CONF / group / f"{name}.yaml").read_text()) or {}
    return "sweep" if {"sweep", "hydra"} & set(raw) else "config"


def test_every_group_has_options():
    assert {g for g, _ in OPTIONS} == set(GROUPS)


@pytest.mark.parametrize(("group", "name"), OPTIONS, ids=[f"{g}={n}" for g, n in OPTIONS])
def test_every_option_composes_and_builds(group, name):
    from ippal.config.compose import compose

    cfg = compose([f"{group}={name}"], CONF, config_name=_primary(group, name))  # validates the whole tree
    dataset = build(DatasetConfig, cfg.dataset, "dataset")
    planner = instantiate(cfg.planner, "planner", "planner", TARGET_GROUPS["planner"].base_class())
    acquisition = instantiate(cfg.acquisition, "acquisition", "acquisition", TARGET_GROUPS["acquisition"].base_class())
    assert planner.name == cfg.planner.name
    assert cfg.acquisition._target_.endswith(type(acquisition).__name__)
    spec = NetworkSpec.from_config(cfg.model, "model")
    network = spec.build(len(dataset.classes)).eval()
    with torch.inference_mode():
        logits = network(torch.zeros(1, 3, 32, 32))
    assert tuple(logits.shape) == (1, len(dataset.classes), 32, 32)
    if group in ("dataset", "model", "acquisition", "planner"):
        assert cfg[group].name == name


# --------------------------------------------------------------------------- one home per default
_NO_DEFAULT = object()


def _unwrap(hint):
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if dataclasses.is_dataclass(hint):
        return hint
    return next((a for a in args if dataclasses.is_dataclass(a)), None)


def _default_at(cls, parts: list[str], instance=None):
    """The schema default at ``parts`` below dataclass ``cls`` (or ``_NO_DEFAULT``)."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if parts[0] not in fields:
        return _NO_DEFAULT
    f = fields[parts[0]]
    if instance is not None:
        value = getattr(instance, f.name)
    elif f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        value = _NO_DEFAULT
    if len(parts) == 1:
        return value
    nested = _unwrap(typing.get_type_hints(cls)[f.name])
    if nested is None:
        return _NO_DEFAULT
    return _default_at(nested, parts[1:], value if dataclasses.is_dataclass(value) else None)


def _plain(value):
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _leaves(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict) and value:
            yield from _leaves(value, (*prefix, str(key)))
        else:
            yield (*prefix, str(key)), value


def _target_defaults(raw_defaults, package: str | None) -> dict[str, type]:
    """Target schemas named in a defaults list (``/target/<path>@<package>``), by package."""
    out = {}
    for entry in raw_defaults or []:
        if isinstance(entry, str) and entry.startswith("/target/"):
            path, _, at = entry[len("/target/") :].partition("@")
            where = package if at == "_here_" else at
            group = where
            module, _, cls = path.rpartition(".")
            target = getattr(__import__(module, fromlist=[cls]), cls)
            out[where] = target_schema(group, target)
    return out


def restated_defaults(path: Path) -> list[str]:
    text = path.read_text()
    raw = yaml.safe_load(text) or {}
    group = path.parent.name if path.parent != CONF else None
    package = None if (group is None or "@package _global_" in text) else group
    targets = _target_defaults(raw.get("defaults"), package)
    default_cfg = compose_params()
    found = []
    body = {k: v for k, v in raw.items() if k not in ("defaults", "hydra")}
    if package is not None:
        body = {package: body}
    for parts, value in _leaves(body):
        if parts[-1] in ("_target_", "name"):
            continue
        section = parts[0]
        if section in targets:
            schema = targets[section]
            default = _default_at(schema, list(parts[1:]))
        elif section in TARGET_GROUPS:  # e.g. model.base in a preset: the default choice's constructor
            module, _, cls = str(default_cfg[section]._target_).rpartition(".")
            target = getattr(__import__(module, fromlist=[cls]), cls)
            default = _default_at(target_schema(section, target), list(parts[1:]))
        else:
            from ippal.schema import SweepConfig

            default = _default_at(SweepConfig, list(parts))
        if default is not _NO_DEFAULT and _plain(default) == _plain(value):
            found.append(f"{path.relative_to(PROJECT_ROOT)}: {'.'.join(parts)} = {value!r}")
    return found


YAMLS = sorted(CONF.rglob("*.yaml"))


@pytest.mark.parametrize("path", YAMLS, ids=[str(p.relative_to(CONF)) for p in YAMLS])
def test_no_conf_file_restates_a_default(path):
    if "hydra" in path.parts:
        pytest.skip("launcher settings belong to Hydra's plugins, not to the experiment schema")
    assert restated_defaults(path) == [], "a value equal to the schema default is a second copy: remove it"


def test_restated_default_is_detected(tmp_path, monkeypatch):
    """The check above can fail: a file that repeats the budget's default is reported."""
    import tests.config.test_tree as me

    (tmp_path / "experiment").mkdir()
    bad = tmp_path / "experiment" / "bad.yaml"
    bad.write_text("# @package _global_\nmission:\n  budget_s: 600.0\n  max_images: 5\n")
    monkeypatch.setattr(me, "CONF", tmp_path)
    monkeypatch.setattr(me, "PROJECT_ROOT", tmp_path)
    assert me.restated_defaults(bad) == ["experiment/bad.yaml: mission.budget_s = 600.0"]


def test_config_yaml_holds_no_values():
    raw = yaml.safe_load((CONF / "config.yaml").read_text())
    assert set(raw) == {"defaults"}, "defaults belong to the typed tree (ippal.schema), not conf/config.yaml"


def test_schema_defaults_are_what_compose_gives():
    cfg = compose_params()
    assert cfg.uav.camera.altitude_m == 16.0
    assert cfg.mission.budget_s == ExperimentConfig.__dataclass_fields__["mission"].default_factory().budget_s
    assert cfg.planner.horizon == 5 and cfg.planner.popsize == 12  # CMAESPlanner's constructor defaults
    assert OmegaConf.to_container(cfg.iterations)[0]["mission"] == "mission_00"


def test_changing_a_default_in_one_place_changes_params(tmp_path):
    """Edit one default in a copy of the sources: the composed params.yaml follows it."""
    src = tmp_path / "src"
    shutil.copytree(PROJECT_ROOT / "src", src, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    mission = src / "ippal" / "mission" / "config.py"
    mission.write_text(mission.read_text().replace("budget_s: float = 600.0", "budget_s: float = 777.0"))
    planner = src / "ippal" / "planning" / "cmaes_planner.py"
    planner.write_text(planner.read_text().replace("popsize: int = 12,", "popsize: int = 17,"))
    env = {**os.environ, "PYTHONPATH": str(src), "IPPAL_ROOT": str(PROJECT_ROOT)}
    out = subprocess.run(
        [sys.executable, "-m", "ippal.cli", "compose", "--print"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    params = yaml.safe_load(out.stdout)
    assert params["mission"]["budget_s"] == 777.0
    assert params["planner"]["popsize"] == 17


def test_composed_config_unpickles_in_a_fresh_process():
    """Launchers (joblib, submitit) pickle the composed config: the schema classes must be importable."""
    import pickle

    cfg = compose_params(["planner=mcts", "acquisition=novelty"])
    code = (
        "import pickle, sys; c = pickle.loads(sys.stdin.buffer.read()); "
        "print(c.planner.simulations, c.dataset.encoding.kind, type(c.acquisition._metadata.object_type).__name__)"
    )
    result = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(cfg), capture_output=True, timeout=300)
    assert result.returncode == 0, result.stderr.decode()[-3000:]
    assert result.stdout.decode().split() == ["1000", "colour", "type"]

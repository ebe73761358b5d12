"""Loading ``params.yaml`` (what the DVC stages read) with clear errors."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

from omegaconf import DictConfig, OmegaConf

from ippal.config.iterations import iteration_items
from ippal.config.resolvers import register_resolvers
from ippal.core.errors import ConfigError, DataError

T = TypeVar("T")


def load_params(path: str | Path = "params.yaml") -> DictConfig:
    """Read the composed experiment config; raise :class:`DataError` if missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "params file not found: run `ippal compose` in the project root")
    register_resolvers()
    try:
        cfg = OmegaConf.load(path)
    except Exception as exc:  # yaml.YAMLError and OmegaConf errors
        raise DataError(path, f"not valid YAML: {exc}") from None
    if not isinstance(cfg, DictConfig):
        raise DataError(path, "expected a mapping at the top level")
    check_iterations(cfg, path)
    return cfg


def check_iterations(cfg: DictConfig, path: Path) -> None:
    """Refuse params whose ``iterations`` are not those of ``num_missions`` (a hand-edited params.yaml).

    DVC's foreach runs one mission per item of ``iterations`` while ``evaluate`` reads ``num_missions``:
    if they disagree the pipeline would silently evaluate the wrong number of models.
    """
    if "num_missions" not in cfg and "iterations" not in cfg:
        return
    num = cfg.get("num_missions")
    try:
        expected = iteration_items(int(num))
    except (TypeError, ValueError):
        raise ConfigError("num_missions", num, "an integer >= 1", source=str(path)) from None
    found = OmegaConf.to_container(cfg.iterations, resolve=True) if "iterations" in cfg else None
    if found != expected:
        count = len(found) if isinstance(found, list) else found
        raise DataError(
            path,
            f"'iterations' ({count} items) do not match num_missions = {num}: params.yaml is generated; "
            f"run `ippal compose` (with your overrides, e.g. num_missions={num}) instead of editing it",
        )


def section(cfg: DictConfig, key: str):
    """``cfg.<key>`` (dotted), raising a :class:`ConfigError` naming the key if it is missing."""
    node = OmegaConf.select(cfg, key, default=None)
    if node is None:
        raise ConfigError(key, None, "a value (the key is missing from params.yaml; compose it again)")
    return node


def typed_section(params: DictConfig, key: str, cls: type[T], required: bool = True) -> T:
    """The typed section ``cls`` at ``key`` (dotted) of ``params``, validated with full-key errors.

    This is how a stage reads its configuration: ``typed_section(params, "mission", MissionConfig)``.
    Defaults of keys absent from ``params`` come from ``cls``; unknown keys, wrong types and values out
    of range raise a :class:`ConfigError` naming e.g. ``mission.budget_s``. With ``required=False`` a
    missing section means all defaults.
    """
    from ippal.config.structured import build

    node = OmegaConf.select(params, key, default=None)
    if node is None:
        if required:
            raise ConfigError(key, None, "a section (the key is missing from params.yaml; compose it again)")
        node = {}
    return build(cls, node, key)

"""OmegaConf resolvers used in ``conf/`` (registered by ippal and by its Hydra plugin for DVC)."""

from __future__ import annotations

from omegaconf import OmegaConf

from ippal.config.iterations import iteration_items


def _iterations(num_missions: object):
    return OmegaConf.create(iteration_items(int(num_missions)))  # type: ignore[arg-type]


def register_resolvers() -> None:
    """Register ``${ippal_iterations:N}`` (idempotent)."""
    if not OmegaConf.has_resolver("ippal_iterations"):
        OmegaConf.register_new_resolver("ippal_iterations", _iterations)

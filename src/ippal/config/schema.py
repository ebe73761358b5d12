"""Range checks of typed config sections, reporting the full config key.

The section dataclasses call :func:`check` in ``__post_init__``; :func:`ippal.config.structured.build`
records where in the config each instance comes from, so that the error names ``mission.budget_s``
rather than ``budget_s``. Types, unknown keys and defaults are handled by the structured configs
(:mod:`ippal.config.structured`).
"""

from __future__ import annotations

from ippal.core.errors import ConfigError

PREFIX_ATTR = "__ippal_config_prefix__"


def check(condition: bool, obj: object, field: str, expected: str) -> None:
    """Raise a :class:`ConfigError` for ``obj.field`` unless ``condition`` holds."""
    if not condition:
        prefix = getattr(obj, PREFIX_ATTR, "")
        key = f"{prefix}.{field}" if prefix else field
        raise ConfigError(key, getattr(obj, field, None), expected)

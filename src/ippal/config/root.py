"""Finding the project root (the folder holding ``conf/config.yaml``).

Kept apart from :mod:`ippal.config.compose`, which imports the whole typed tree when it composes:
code that only needs the root (the ``_target_`` error messages listing a group's choices) must not
make every stage depend on every section's module.
"""

from __future__ import annotations

import os
from pathlib import Path

from ippal.core.errors import IppalError


def find_project_root(start: Path | None = None) -> Path:
    """The project root: ``$IPPAL_ROOT`` or the nearest parent holding ``conf/config.yaml``."""
    env = os.environ.get("IPPAL_ROOT")
    if env:
        return Path(env).resolve()
    here = (start or Path.cwd()).resolve()
    for candidate in (here, *here.parents):
        if (candidate / "conf" / "config.yaml").is_file():
            return candidate
    raise IppalError(f"no conf/config.yaml found in {here} or its parents; run from the project root or set IPPAL_ROOT")

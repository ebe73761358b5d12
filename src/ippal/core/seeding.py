"""Seeds derived from one configured seed, so that every random choice is fixed by the config.

``derive_seed(seed, "mission", 3, "planner")`` gives a stable 63-bit integer that differs for every
key path; components never share a random stream and adding a component never shifts another's stream.
"""

from __future__ import annotations

import hashlib

import numpy as np


def derive_seed(seed: int, *keys: object) -> int:
    """Return a deterministic 63-bit seed for the component named by ``keys`` under ``seed``."""
    text = "/".join([str(int(seed)), *map(str, keys)])
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


def rng_for(seed: int, *keys: object) -> np.random.Generator:
    """A NumPy generator seeded with :func:`derive_seed`."""
    return np.random.default_rng(derive_seed(seed, *keys))

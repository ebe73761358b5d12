"""Seeds derived from one configured seed, so that every random choice is fixed by the config.

``derive_seed(seed, "mission", 3, "planner")`` gives a stable 63-bit integer that differs for every
key path; components never share a random stream and adding a component never shifts another's stream.
This is the one way component seeds are derived (network initialisation, training, MC masks, sets,
missions): no ``seed + k`` offsets or modulo reductions elsewhere. APIs that take narrower seeds
(Lightning's ``seed_everything`` and NumPy's legacy seeding accept 32 bits) get
``derive_seed(..., bits=32)``, the low bits of the same hash. (The synthetic world generator's seed,
``1000 * dataset.seed + source.seed``, is part of a dataset's definition, see docs/datasets.md.)
"""

from __future__ import annotations

import hashlib

import numpy as np


def derive_seed(seed: int, *keys: object, bits: int = 63) -> int:
    """Return a deterministic ``bits``-bit seed (1 to 63) for the component named by ``keys`` under ``seed``."""
    if not 1 <= bits <= 63:
        raise ValueError(f"bits must be between 1 and 63, got {bits}")
    text = "/".join([str(int(seed)), *map(str, keys)])
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << bits) - 1)


def rng_for(seed: int, *keys: object) -> np.random.Generator:
    """A NumPy generator seeded with :func:`derive_seed`."""
    return np.random.default_rng(derive_seed(seed, *keys))

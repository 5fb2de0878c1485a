"""Independent, reproducible random streams derived from one scenario seed (and, for campaigns, a cell)."""
from __future__ import annotations

import hashlib


def derive_seed(seed: int, *names: object) -> int:
    """A 63-bit seed for the stream ``names`` of run ``seed``: stable across processes and Python versions."""
    key = ":".join([str(int(seed)), *map(str, names)]).encode()
    return int.from_bytes(hashlib.sha256(key).digest()[:8], "little") >> 1

"""Bad input for decoder tests (seeded, so a failure replays)."""

from typing import List

import numpy as np


def truncations(data: bytes) -> List[bytes]:
    """Every proper prefix of ``data`` and ``data`` plus one byte: all malformed."""
    return [data[:cut] for cut in range(len(data))] + [data + b'\0']


def corruptions(good: bytes, rng: np.random.Generator, count: int = 2000) -> List[bytes]:
    """Alternately random bytes (up to 3000) and ``good`` with three random bytes changed:
    a decoder must parse them or raise its documented error, nothing else."""
    out = []
    for k in range(count):
        if k % 2:
            out.append(bytes(rng.integers(0, 256, rng.integers(0, 3000), dtype=np.uint8)))
        else:
            arr = np.frombuffer(good, dtype=np.uint8).copy()
            arr[rng.integers(0, len(arr), 3)] = rng.integers(0, 256, 3)
            out.append(arr.tobytes())
    return out

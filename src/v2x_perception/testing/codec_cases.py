"""Shared pieces of the list codec tests: edge cases, bad input (seeded, so a failure replays)
and an exact comparison of object batches."""

from typing import List, Tuple

import numpy as np

from v2x_perception.v2x.objects import EgoState, StationType


def list_head_case(rng: np.random.Generator, seed: int) -> Tuple[EgoState, str, StationType]:
    """The list head of case ``seed``: a random ego state, and a frame id (empty, unicode,
    500 characters, ...) and station type cycling with the seed."""
    ego = EgoState(position=rng.normal(0, 100, 2), yaw=float(rng.uniform(-4, 4)),
                   velocity=rng.normal(0, 5, 2), position_cov=rng.normal(0, 1, (2, 2)))
    frame = ['map', 'base_link', 'ünï/frame', 'f' * 500, ''][seed % 5]
    stype = [StationType.ROADSIDE_UNIT, StationType.PASSENGER_CAR, StationType.UNKNOWN][seed % 3]
    return ego, frame, stype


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


def assert_batches_equal(got, ref):
    """Every column of two :class:`~v2x_perception.rsu.batch.ObjectBatch` equal, bit for bit,
    with the same shapes and dtypes, and the same source ids."""
    for name in ('station', 'object_id', 'stamp', 'cls', 'cls_conf', 'pos', 'pos_cov', 'vel',
                 'vel_cov', 'yaw', 'z', 'dims', 'sensors', 'existence'):
        a, b = getattr(got, name), getattr(ref, name)
        assert a.shape == b.shape and a.dtype == b.dtype, name
        assert np.array_equal(a, b), name
    assert got.source_ids == ref.source_ids

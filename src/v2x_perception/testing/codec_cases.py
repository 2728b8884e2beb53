"""Shared pieces of the list codec tests: edge cases, bad input (seeded, so a failure replays)
and an exact comparison of object batches."""

import io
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
    """Every column of two :class:`~v2x_perception.v2x.batch.ObjectBatch` equal, bit for bit,
    with the same shapes and dtypes, and the same source ids."""
    for name in ('station', 'object_id', 'stamp', 'cls', 'cls_conf', 'pos', 'pos_cov', 'vel',
                 'vel_cov', 'yaw', 'z', 'dims', 'sensors', 'existence'):
        a, b = getattr(got, name), getattr(ref, name)
        assert a.shape == b.shape and a.dtype == b.dtype, name
        assert np.array_equal(a, b), name
    assert got.source_ids == ref.source_ids


def fill_random_head(m, rng: np.random.Generator, n: int, nsecs_below: int = 10 ** 9):
    """Random header stamp, frame id and station of a genpy object list (V2XObjectList or
    V2XCompactObjectList); ``nsecs_below`` 2**32 also gives non-canonical stamps."""
    m.header.stamp.secs = int(rng.integers(0, 2 ** 32))
    m.header.stamp.nsecs = int(rng.integers(0, nsecs_below))
    m.header.frame_id = ['map', 'ünï', ''][n % 3]
    m.station_id = int(rng.integers(0, 2 ** 32))
    m.station_type = int(rng.choice([0, 5, 15, 99]))


def fill_random_object_head(o, rng: np.random.Generator, nsecs_below: int = 10 ** 9):
    """Random id, measurement time and class of a genpy V2XObject or V2XCompactObject."""
    o.object_id = int(rng.integers(0, 2 ** 32))
    o.measurement_time.secs = int(rng.integers(0, 2 ** 32))
    o.measurement_time.nsecs = int(rng.integers(0, nsecs_below))
    o.classification = int(rng.integers(0, 4))
    o.classification_confidence = float(rng.uniform(0, 1))


def shared_scene_part(batch, station: int, object_id, rng: np.random.Generator):
    """The first ``len(object_id)`` rows of ``batch`` as station ``station``'s detections of
    one 40 m square at t = 100 s (one class, tight covariances): fusing several such parts
    gives objects with several sources."""
    n = len(object_id)
    b = batch.take(np.arange(n))
    b.station[:] = station
    b.object_id = np.asarray(object_id, dtype=np.int64)
    b.stamp[:] = 100.0
    b.pos = rng.uniform(0, 40, (n, 2))
    b.pos_cov = np.eye(2)[None].repeat(n, 0) * 0.2
    b.vel_cov = b.pos_cov.copy()
    b.cls[:] = 1
    return b


def serialize(m) -> bytes:
    """genpy's serialization of message ``m``."""
    buf = io.BytesIO()
    m.serialize(buf)
    return buf.getvalue()

"""V2XObjectList payloads written straight from :class:`~.batch.ObjectBatch` arrays.

The RSU publishes thousands of fused objects per cycle on ``rsu/fused_objects``, and the OBU
link republishes each list the RSU sends it (:func:`write_list`); one genpy ``V2XObject`` per
object (plus the ROS-free ``V2XObject`` in between) is far too slow for that. This module writes
the same ROS 1 serialization with numpy structured arrays and ``struct``: the bytes are
identical to genpy's ``serialize`` of the message :mod:`.conversions` builds from the same
objects (``test/python/test_rsu_codec.py`` checks it against genpy). It only writes: a received
V2XObjectList is a genpy message (:func:`.conversions.batch_from_msg` reads it as a batch).

Layout (little-endian, as every ROS 1 serialization): the list head (Header, station_id,
station_type, ego pose and velocity with covariances), the object count, then per object a
fixed 730-byte record (:data:`OBJECT_DTYPE`, up to and including the ``source_ids`` count)
followed by its source ids (uint32 length + UTF-8 bytes each).

No rospy or genpy here. :data:`MD5SUM` is the md5sum of the message definition this layout
implements; ``rsu_node`` refuses to start when the built message differs.
"""

import dataclasses
import itertools
import math
import struct
from typing import Dict, Optional, Sequence

import numpy as np

from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.conversions import checked_uint, new_object_records
from v2x_perception.v2x.objects import EgoState

#: md5sum of v2x_perception/V2XObjectList (with V2XObject) that this layout implements.
MD5SUM = '3e2fe19ed1a49ac6b9abfe23a33b7771'

#: One V2XObject up to and including the length of ``source_ids`` (packed, little-endian).
OBJECT_DTYPE = np.dtype([
    ('object_id', '<u4'), ('secs', '<u4'), ('nsecs', '<u4'), ('cls', 'u1'), ('cls_conf', '<f4'),
    ('position', '<f8', (3,)), ('orientation', '<f8', (4,)), ('pose_cov', '<f8', (36,)),
    ('linear', '<f8', (3,)), ('angular', '<f8', (3,)), ('twist_cov', '<f8', (36,)),
    ('dims', '<f8', (3,)), ('sensors', 'u1'), ('existence', '<f4'), ('n_ids', '<u4')])
RECORD_BYTES = OBJECT_DTYPE.itemsize  # 730
assert RECORD_BYTES == 730

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<3I')  # header seq, stamp secs, stamp nsecs
#: station_id, station_type, ego pose, its covariance, ego twist, its covariance.
STATION_EGO = struct.Struct('<IB7d36d6d36d')
#: Flat indices of the planar 2x2 block in a row-major 6x6 covariance.
COV2_INDEX = np.array([0, 1, 6, 7])


def _cov36(cov2) -> np.ndarray:
    """(N, 36) row-major 6x6 covariances holding (N, 2, 2) planar blocks, zero elsewhere."""
    cov2 = np.asarray(cov2, dtype=float).reshape(-1, 4)
    out = np.zeros((len(cov2), 36))
    out[:, COV2_INDEX] = cov2
    return out


def write_head(stamp_secs: int, stamp_nsecs: int, frame_id: str, station_id: int,
               station_type: int, ego: Optional[EgoState] = None, seq: int = 0) -> bytes:
    """The list's bytes before the object count (as ``conversions.object_list_to_msg``)."""
    ego = ego if ego is not None else EgoState()
    frame = frame_id.encode('utf-8')
    half = ego.yaw / 2.0
    return b''.join((
        _STAMP.pack(seq, stamp_secs, stamp_nsecs), _U32.pack(len(frame)), frame,
        STATION_EGO.pack(station_id, station_type, float(ego.position[0]),
                         float(ego.position[1]), 0.0, 0.0, 0.0, math.sin(half), math.cos(half),
                         *_cov36(ego.position_cov)[0], float(ego.velocity[0]),
                         float(ego.velocity[1]), 0.0, 0.0, 0.0, 0.0, *([0.0] * 36))))


def fixed_records(batch: ObjectBatch, n_ids=None) -> np.ndarray:
    """The fixed part of every object of ``batch`` (N records of :data:`OBJECT_DTYPE`), as
    ``conversions.object_to_msg`` fills it; ``n_ids``: each object's number of source ids.

    :raises ValueError: on values genpy could not serialise either (ids out of range, ...).
    """
    n = len(batch)
    rec = new_object_records(OBJECT_DTYPE, batch, 'n_ids', n_ids)
    rec['position'][:, :2] = batch.pos
    rec['position'][:, 2] = batch.z
    # math.sin/cos, not numpy's: SIMD builds of numpy may differ in the last bit.
    half = (np.asarray(batch.yaw, dtype=float) / 2.0).tolist()
    rec['orientation'][:, 2] = np.fromiter(map(math.sin, half), dtype=float, count=n)
    rec['orientation'][:, 3] = np.fromiter(map(math.cos, half), dtype=float, count=n)
    rec['pose_cov'][:, COV2_INDEX] = batch.pos_cov.reshape(n, 4)
    rec['linear'][:, :2] = batch.vel
    rec['twist_cov'][:, COV2_INDEX] = batch.vel_cov.reshape(n, 4)
    rec['dims'] = batch.dims
    return rec


def string_entry(text: str) -> bytes:
    """One serialised string (uint32 length + UTF-8)."""
    data = text.encode('utf-8')
    return _U32.pack(len(data)) + data


@dataclasses.dataclass
class Tails:
    """The serialised ``source_ids`` strings of each record: record ``i``'s bytes are
    ``data[start[i]:stop[i]]`` and it has ``count[i]`` strings."""

    data: bytes
    start: np.ndarray
    stop: np.ndarray
    count: np.ndarray

    def take(self, index) -> 'Tails':
        index = np.asarray(index, dtype=np.int64)
        return Tails(self.data, self.start[index], self.stop[index], self.count[index])

    @classmethod
    def from_strings(cls, ids: Sequence[Sequence[str]]) -> 'Tails':
        parts = [b''.join(string_entry(s) for s in group) for group in ids]
        sizes = np.array([len(p) for p in parts], dtype=np.int64)
        stop = np.cumsum(sizes)
        return cls(b''.join(parts), stop - sizes, stop,
                   np.array([len(g) for g in ids], dtype=np.int64))


class SourceIdTails:
    """Serialised ``source_ids`` ("station:object", "station:ego" for
    :data:`~.batch.EGO_OBJECT_ID`) of fused objects. Each (station, object) string is
    encoded once and cached across cycles (objects keep their ids from list to list).

    :param max_cached: the cache is cleared when it holds more entries than this.
    """

    def __init__(self, max_cached: int = 1000000):
        self.max_cached = max_cached
        self._cache: Dict[int, bytes] = {}

    def tails(self, station: np.ndarray, object_id: np.ndarray, order: np.ndarray,
              starts: np.ndarray) -> Tails:
        """The source ids of groups of input rows: group ``k`` holds the rows
        ``order[starts[k]:starts[k + 1]]`` (as :class:`~.fusion.FusedObjects`)."""
        if len(self._cache) > self.max_cached:
            self._cache.clear()
        cache = self._cache
        order = np.asarray(order, dtype=np.int64)
        keys = ((checked_uint(np.take(station, order), 32, 'station').astype(np.uint64) << 32) |
                checked_uint(np.take(object_id, order), 32, 'object_id').astype(np.uint64)
                ).tolist()
        entries = []
        for key in keys:
            entry = cache.get(key)
            if entry is None:
                oid = key & 0xFFFFFFFF
                entry = cache[key] = string_entry('%d:%s' % (
                    key >> 32, 'ego' if oid == EGO_OBJECT_ID else oid))
            entries.append(entry)
        ends = np.zeros(len(entries) + 1, dtype=np.int64)
        np.cumsum(np.fromiter(map(len, entries), dtype=np.int64, count=len(entries)),
                  out=ends[1:])
        groups = np.append(np.asarray(starts, dtype=np.int64), len(order))
        bounds = ends[groups]
        return Tails(b''.join(entries), bounds[:-1], bounds[1:], np.diff(groups))


def _payload(head: bytes, view: memoryview, tails: Optional[Tails], a: int, b: int) -> bytes:
    if tails is None:
        return b''.join((head, _U32.pack(b - a), view[a * RECORD_BYTES:b * RECORD_BYTES]))
    data = memoryview(tails.data)
    records = [view[i:i + RECORD_BYTES] for i in range(a * RECORD_BYTES, b * RECORD_BYTES,
                                                        RECORD_BYTES)]
    ids = [data[s:e] for s, e in zip(tails.start[a:b].tolist(), tails.stop[a:b].tolist())]
    return b''.join(itertools.chain((head, _U32.pack(b - a)),
                                    itertools.chain.from_iterable(zip(records, ids))))


def write(head: bytes, records: np.ndarray, tails: Optional[Tails],
          rows: Optional[range] = None) -> bytes:
    """One list: ``head`` (:func:`write_head`) + objects ``rows`` of ``records`` with their
    source-id ``tails``; the bytes genpy's ``serialize`` writes for the equivalent message.

    :param records: from :func:`fixed_records` (``n_ids`` = ``tails.count``).
    :param tails: serialised source ids per record, None if no record has any.
    """
    rows = range(len(records)) if rows is None else rows
    view = memoryview(np.ascontiguousarray(records).view(np.uint8))
    return _payload(head, view, tails, rows.start, rows.stop)


def write_list(d) -> bytes:
    """A whole list as a serialised V2XObjectList: ``d`` holds its head fields and objects as
    :class:`~v2x_perception.link.compact_codec.DecodedList` does (a list the RSU sent, for the
    OBU's ``rsu/objects``)."""
    tails = None
    if d.objects.source_ids is not None:
        tails = Tails.from_strings(d.objects.source_ids)
    head = write_head(d.stamp_secs, d.stamp_nsecs, d.frame_id, d.station_id,
                      int(d.station_type), d.ego)
    return write(head, fixed_records(d.objects, None if tails is None else tails.count), tails)

"""V2XObjectList payloads straight from and to :class:`~.batch.ObjectBatch` arrays.

The RSU publishes thousands of fused objects per cycle on ``rsu/fused_objects``, and the OBU
link converts each vehicle's list between V2XObjectList and the link's compact form
(:mod:`.compact_codec`); one genpy ``V2XObject`` per object (plus the ROS-free ``V2XObject``
in between) is far too slow for that. This module writes and parses the same ROS 1
serialization with numpy structured arrays and ``struct``: the bytes are identical to genpy's
``serialize`` of the message :mod:`v2x_perception.v2x.conversions` builds from the same
objects, and parsing gives the same values as genpy ``deserialize`` followed by
``object_list_from_msg`` (``test/python/test_rsu_codec.py`` checks both against genpy).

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
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.objects import EgoState, ObjectClass, StationType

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
_EGO = struct.Struct('<IB7d36d6d36d')  # station_id, station_type, ego pose, cov, twist, cov
#: Flat indices of the planar 2x2 block in a row-major 6x6 covariance.
_COV2 = np.array([0, 1, 6, 7])
_MAX_U32 = 2 ** 32


@dataclasses.dataclass
class DecodedList:
    """A received V2XObjectList: the fields the RSU uses, objects as one batch."""

    station_id: int
    stamp_s: float
    frame_id: str
    station_type: StationType
    ego: EgoState
    objects: ObjectBatch
    stamp_secs: int = 0  # header.stamp as sent
    stamp_nsecs: int = 0
    dropped: int = 0  # objects left out (non-finite state)


def time_from_sec(t) -> (np.ndarray, np.ndarray):
    """(secs, nsecs) of float seconds as ``rospy.Time.from_sec(max(t, 0))`` gives them."""
    t = np.maximum(np.asarray(t, dtype=float), 0.0)
    if not np.all(np.isfinite(t)) or np.any(t >= _MAX_U32):
        raise ValueError('time stamps must be finite and below 2^32 s')
    secs = np.trunc(t)
    nsecs = np.trunc((t - secs) * 1000000000).astype(np.int64)
    secs = secs.astype(np.int64) + nsecs // 1000000000  # genpy's canonical form
    return secs, nsecs % 1000000000


def time_to_sec(secs, nsecs) -> np.ndarray:
    """``Time(secs, nsecs).to_sec()`` (canonicalised as genpy does), vectorised."""
    secs = np.asarray(secs, dtype=np.int64)
    nsecs = np.asarray(nsecs, dtype=np.int64)
    over = nsecs // 1000000000
    return (secs + over).astype(float) + (nsecs - over * 1000000000).astype(float) / 1e9


def _cov36(cov2) -> np.ndarray:
    """(N, 36) row-major 6x6 covariances holding (N, 2, 2) planar blocks, zero elsewhere."""
    cov2 = np.asarray(cov2, dtype=float).reshape(-1, 4)
    out = np.zeros((len(cov2), 36))
    out[:, _COV2] = cov2
    return out


def _checked(values, bits: int, name: str) -> np.ndarray:
    values = np.asarray(values, dtype=np.int64)
    if len(values) and (values.min() < 0 or values.max() >= 2 ** bits):
        raise ValueError('%s out of range for uint%d' % (name, bits))
    return values


def encode_head(stamp_secs: int, stamp_nsecs: int, frame_id: str, station_id: int,
                station_type: int, ego: Optional[EgoState] = None, seq: int = 0) -> bytes:
    """The list's bytes before the object count (as ``conversions.object_list_to_msg``)."""
    ego = ego if ego is not None else EgoState()
    frame = frame_id.encode('utf-8')
    half = ego.yaw / 2.0
    return b''.join((
        _STAMP.pack(seq, stamp_secs, stamp_nsecs), _U32.pack(len(frame)), frame,
        _EGO.pack(station_id, station_type, float(ego.position[0]), float(ego.position[1]), 0.0,
                  0.0, 0.0, math.sin(half), math.cos(half), *_cov36(ego.position_cov)[0],
                  float(ego.velocity[0]), float(ego.velocity[1]), 0.0, 0.0, 0.0, 0.0,
                  *([0.0] * 36))))


def object_records(batch: ObjectBatch, n_ids=None) -> np.ndarray:
    """The fixed part of every object of ``batch`` (N records of :data:`OBJECT_DTYPE`), as
    ``conversions.object_to_msg`` fills it; ``n_ids``: each object's number of source ids.

    :raises ValueError: on values genpy could not serialise either (ids out of range, ...).
    """
    n = len(batch)
    rec = np.zeros(n, dtype=OBJECT_DTYPE)
    rec['object_id'] = _checked(batch.object_id, 32, 'object_id')
    rec['secs'], rec['nsecs'] = time_from_sec(batch.stamp)
    rec['cls'] = _checked(batch.cls, 8, 'classification')
    rec['cls_conf'] = batch.cls_conf
    rec['position'][:, :2] = batch.pos
    rec['position'][:, 2] = batch.z
    # math.sin/cos, not numpy's: SIMD builds of numpy may differ in the last bit.
    half = (np.asarray(batch.yaw, dtype=float) / 2.0).tolist()
    rec['orientation'][:, 2] = np.fromiter(map(math.sin, half), dtype=float, count=n)
    rec['orientation'][:, 3] = np.fromiter(map(math.cos, half), dtype=float, count=n)
    rec['pose_cov'][:, _COV2] = batch.pos_cov.reshape(n, 4)
    rec['linear'][:, :2] = batch.vel
    rec['twist_cov'][:, _COV2] = batch.vel_cov.reshape(n, 4)
    rec['dims'] = batch.dims
    rec['sensors'] = _checked(batch.sensors, 8, 'source_sensors')
    rec['existence'] = batch.existence
    if n_ids is not None:
        rec['n_ids'] = n_ids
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
        keys = ((_checked(np.take(station, order), 32, 'station').astype(np.uint64) << 32) |
                _checked(np.take(object_id, order), 32, 'object_id').astype(np.uint64)).tolist()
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


def encode(head: bytes, records: np.ndarray, tails: Optional[Tails],
           rows: Optional[range] = None) -> bytes:
    """One list: ``head`` + objects ``rows`` of ``records`` with their source-id ``tails``;
    the bytes genpy's ``serialize`` writes for the equivalent message.

    :param records: from :func:`object_records` (``n_ids`` = ``tails.count``).
    :param tails: serialised source ids per record, None if no record has any.
    """
    rows = range(len(records)) if rows is None else rows
    view = memoryview(np.ascontiguousarray(records).view(np.uint8))
    return _payload(head, view, tails, rows.start, rows.stop)


def _text(data) -> str:
    # genpy decodes with its 'rosmsg' handler, which replaces undecodable bytes.
    return bytes(data).decode('utf-8', 'replace')


def _yaw(q: np.ndarray) -> np.ndarray:
    """``quaternion_to_yaw`` of (N, 4) (x, y, z, w), with math.atan2 for identical results."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    num = (2.0 * (w * z + x * y)).tolist()
    den = (1.0 - 2.0 * (y * y + z * z)).tolist()
    return np.fromiter(map(math.atan2, num, den), dtype=float, count=len(num))


def parse_header(data) -> Tuple[int, int, str, int]:
    """A serialised std_msgs/Header at the start of ``data``: (stamp secs, nsecs, frame_id,
    offset after it).

    :raises struct.error: if ``data`` is too short; ValueError if frame_id runs past it.
    """
    _, secs, nsecs = _STAMP.unpack_from(data, 0)
    (flen,) = _U32.unpack_from(data, 12)
    p = 16 + flen
    if p > len(data):
        raise ValueError('frame_id runs past the payload')
    return secs, nsecs, _text(data[16:p]), p


def _parse(payload):
    """(head fields, records, source ids or None) of one payload; ValueError if malformed."""
    data = memoryview(payload).cast('B') if not isinstance(payload, bytes) else payload
    end = len(data)
    try:
        secs, nsecs, frame_id, p = parse_header(data)
        ego_fields = _EGO.unpack_from(data, p)
        p += _EGO.size
        (n,) = _U32.unpack_from(data, p)
        p += 4
    except struct.error as e:
        raise ValueError('truncated list head: %s' % e)
    if n * RECORD_BYTES > end - p:
        raise ValueError('%d objects need %d bytes, %d present' % (n, n * RECORD_BYTES, end - p))
    head = (secs, nsecs, frame_id, ego_fields)
    if end - p == n * RECORD_BYTES:  # no object has source ids: one zero-copy view
        rec = np.frombuffer(data, dtype=OBJECT_DTYPE, count=n, offset=p)
        if n and rec['n_ids'].any():
            raise ValueError('source ids run past the payload')
        return head, rec, None
    starts = np.empty(n, dtype=np.int64)
    ids = []
    for i in range(n):
        if p + RECORD_BYTES > end:
            raise ValueError('object %d runs past the payload' % i)
        starts[i] = p
        (count,) = _U32.unpack_from(data, p + RECORD_BYTES - 4)
        p += RECORD_BYTES
        strings = []
        for _ in range(count):
            if p + 4 > end:
                raise ValueError('source id of object %d runs past the payload' % i)
            (length,) = _U32.unpack_from(data, p)
            p += 4
            if p + length > end:
                raise ValueError('source id of object %d runs past the payload' % i)
            strings.append(_text(data[p:p + length]))
            p += length
        ids.append(strings)
    if p != end:
        raise ValueError('%d trailing bytes' % (end - p))
    raw = np.frombuffer(data, dtype=np.uint8)
    rec = raw[starts[:, None] + np.arange(RECORD_BYTES)].reshape(-1).view(OBJECT_DTYPE)
    return head, rec, ids


_MAX_CLASS = max(int(c) for c in ObjectClass)  # classes are 0 .. _MAX_CLASS


def decode_list(payload, station: Optional[int] = None) -> DecodedList:
    """Parse one V2XObjectList (``station`` fills the batch's station column; default: the
    list's ``station_id``).

    :raises ValueError: on truncated, oversized or trailing data and on unknown object classes
        (where ``object_list_from_msg`` fails too); never anything else.
    """
    (secs, nsecs, frame_id, ego_fields), rec, ids = _parse(payload)
    n = len(rec)
    if n and rec['cls'].max() > _MAX_CLASS:
        raise ValueError('unknown object class %d' % rec['cls'].max())
    sid = ego_fields[0]
    objects = ObjectBatch(
        station=np.full(n, sid if station is None else station, dtype=np.int64),
        object_id=rec['object_id'].astype(np.int64),
        stamp=time_to_sec(rec['secs'], rec['nsecs']), cls=rec['cls'].astype(np.int64),
        cls_conf=rec['cls_conf'].astype(float), pos=rec['position'][:, :2].copy(),
        pos_cov=rec['pose_cov'][:, _COV2].reshape(n, 2, 2), vel=rec['linear'][:, :2].copy(),
        vel_cov=rec['twist_cov'][:, _COV2].reshape(n, 2, 2), yaw=_yaw(rec['orientation']),
        z=rec['position'][:, 2].copy(), dims=rec['dims'].copy(),
        sensors=rec['sensors'].astype(np.int64), existence=rec['existence'].astype(float),
        source_ids=ids)
    x, y, z, w = ego_fields[5:9]
    cov = ego_fields[9:45]
    ego = EgoState(position=ego_fields[2:4],
                   yaw=math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
                   velocity=ego_fields[45:47],
                   position_cov=[cov[i] for i in _COV2.tolist()])
    stype = ego_fields[1]
    return DecodedList(station_id=sid, stamp_s=float(time_to_sec(secs, nsecs)), frame_id=frame_id,
                       station_type=StationType(stype) if stype in StationType._value2member_map_
                       else StationType.UNKNOWN, ego=ego, objects=objects, stamp_secs=secs,
                       stamp_nsecs=nsecs)

"""V2XCompactObjectList: the object lists of the OBU<->RSU link, written and read as arrays.

A V2XObjectList spends 730 bytes per object (two 6x6 float64 covariances, a quaternion) plus
its source ids as strings; 200 objects take three datagrams, three signatures and three
verifications. The link carries ``msg/V2XCompactObjectList.msg`` instead: the same content
(what :class:`~.batch.ObjectBatch` holds) in fixed 146-byte records, with the source ids as two
flat uint32 arrays after the objects, so 200 objects fit one datagram and a list is written and
read with a few numpy copies. The bytes are the ROS 1 serialization of that message (genpy
reads and writes the same, ``test/python/test_rsu_compact_codec.py`` checks it).

Layout (little-endian): Header, station_id, station_type, the ego state (8 float64), the object
count, N records (:data:`RECORD_DTYPE`), then ``source_station_ids`` and ``source_object_ids``
(uint32 count + values each). Covariances are planar and symmetric (xx, xy, yy).

The OBU sends its V2XObjectList (a genpy message) with :func:`from_msg`, field by field, and
republishes the lists it receives (:class:`DecodedList`) with
:func:`v2x_perception.v2x.list_writer.write_list`; list stamps keep their (secs, nsecs),
measurement times go through float seconds (as :class:`~.batch.ObjectBatch` holds them),
everything else keeps its float64 value. No rospy or genpy here.
"""

import dataclasses
import math
import struct
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from v2x_perception.v2x import conversions
from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch, source_id_string
from v2x_perception.v2x.conversions import checked_uint, new_object_records, time_to_sec
from v2x_perception.v2x.objects import EgoState, ObjectClass, StationType

#: md5sum of v2x_perception/V2XCompactObjectList (with V2XCompactObject) this layout implements.
MD5SUM = '1f3cf316378275ce60a3f23c42993d57'

RECORD_DTYPE = np.dtype([
    ('object_id', '<u4'), ('secs', '<u4'), ('nsecs', '<u4'), ('cls', 'u1'), ('cls_conf', '<f4'),
    ('x', '<f8'), ('y', '<f8'), ('z', '<f8'), ('yaw', '<f8'), ('pos_cov', '<f8', (3,)),
    ('vx', '<f8'), ('vy', '<f8'), ('vel_cov', '<f8', (3,)), ('dims', '<f8', (3,)),
    ('sensors', 'u1'), ('existence', '<f4'), ('source_count', '<u4')])
RECORD_BYTES = RECORD_DTYPE.itemsize
assert RECORD_BYTES == 146

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<3I')  # header seq, stamp secs, stamp nsecs
_STATION_EGO = struct.Struct('<IB8d')  # station_id, station_type, x, y, yaw, cov(3), vx, vy
_MAX_CLASS = max(int(c) for c in ObjectClass)


@dataclasses.dataclass
class DecodedList:
    """A received object list: the fields the RSU uses, objects as one batch."""

    station_id: int
    stamp_s: float
    frame_id: str
    station_type: StationType
    ego: EgoState
    objects: ObjectBatch
    stamp_secs: int = 0  # header.stamp as sent
    stamp_nsecs: int = 0
    dropped: int = 0  # objects left out (non-finite state)


def decode_text(data) -> str:
    """A serialised string's bytes as genpy decodes them (its 'rosmsg' handler replaces
    undecodable bytes)."""
    return bytes(data).decode('utf-8', 'replace')


def parse_head(data, fields: struct.Struct) -> Tuple[int, int, str, tuple, int, int]:
    """The head of a serialised object list at the start of ``data``: its std_msgs/Header,
    the ``fields`` after it (station, ego state) and the object count. Returns (stamp secs,
    nsecs, frame_id, the fields' values, object count, offset after the count).

    :raises struct.error: if ``data`` is too short; ValueError if frame_id runs past it.
    """
    _, secs, nsecs = _STAMP.unpack_from(data, 0)
    (flen,) = _U32.unpack_from(data, 12)
    p = 16 + flen
    if p > len(data):
        raise ValueError('frame_id runs past the payload')
    values = fields.unpack_from(data, p)
    (n,) = _U32.unpack_from(data, p + fields.size)
    return secs, nsecs, decode_text(data[16:p]), values, n, p + fields.size + 4


def _sym3(cov) -> np.ndarray:
    """(N, 2, 2) -> (N, 3) (xx, xy, yy); xy is the mean of the two off-diagonal terms."""
    cov = np.asarray(cov, dtype=float).reshape(-1, 4)
    return np.stack((cov[:, 0], 0.5 * (cov[:, 1] + cov[:, 2]), cov[:, 3]), axis=1)


def _full(cov3) -> np.ndarray:
    """(N, 3) (xx, xy, yy) -> (N, 2, 2)."""
    cov3 = np.asarray(cov3, dtype=float)
    return cov3[:, [0, 1, 1, 2]].reshape(-1, 2, 2)


@dataclasses.dataclass
class Sources:
    """The source ids of N records: record ``i`` owns entries ``bounds[i]:bounds[i + 1]`` of
    the parallel ``station`` / ``object_id`` arrays (uint32)."""

    station: np.ndarray
    object_id: np.ndarray
    bounds: np.ndarray

    @property
    def count(self) -> np.ndarray:
        return np.diff(self.bounds)

    @classmethod
    def from_groups(cls, station, object_id, order, starts) -> 'Sources':
        """Groups of input rows, as :class:`~.fusion.FusedObjects` holds them: group ``k`` is
        rows ``order[starts[k]:starts[k + 1]]``."""
        order = np.asarray(order, dtype=np.int64)
        return cls(checked_uint(np.take(station, order), 32, 'station').astype('<u4'),
                   checked_uint(np.take(object_id, order), 32, 'object_id').astype('<u4'),
                   np.append(np.asarray(starts, dtype=np.int64), len(order)))

    @classmethod
    def from_strings(cls, ids: Sequence[Sequence[str]]) -> Tuple['Sources', int]:
        """Parse ``"station:object"`` / ``"station:ego"`` strings; returns the sources and the
        number of strings that are neither (left out)."""
        stations, objects, counts, bad = [], [], [], 0
        for group in ids:
            n = 0
            for text in group:
                s, _, o = text.partition(':')
                try:
                    station = int(s)
                    oid = EGO_OBJECT_ID if o == 'ego' else int(o)
                    if not (0 <= station < 2 ** 32 and 0 <= oid < 2 ** 32):
                        raise ValueError(text)
                except ValueError:
                    bad += 1
                    continue
                stations.append(station)
                objects.append(oid)
                n += 1
            counts.append(n)
        bounds = np.zeros(len(counts) + 1, dtype=np.int64)
        np.cumsum(counts, out=bounds[1:])
        return cls(np.array(stations, dtype='<u4'), np.array(objects, dtype='<u4'), bounds), bad

    def take(self, index) -> 'Sources':
        """The sources of records ``index``, in that order."""
        index = np.asarray(index, dtype=np.int64)
        first, counts = self.bounds[index], np.diff(self.bounds)[index]
        bounds = np.zeros(len(index) + 1, dtype=np.int64)
        np.cumsum(counts, out=bounds[1:])
        # Entry j of record i comes from first[i] + j.
        rows = np.repeat(first - bounds[:-1], counts) + np.arange(bounds[-1])
        return Sources(self.station[rows], self.object_id[rows], bounds)

    def strings(self) -> List[List[str]]:
        """``V2XObject.source_ids`` of every record."""
        flat = [source_id_string(s, o) for s, o in zip(self.station.tolist(),
                                                        self.object_id.tolist())]
        b = self.bounds.tolist()
        return [flat[b[i]:b[i + 1]] for i in range(len(b) - 1)]


def encode_head(stamp_secs: int, stamp_nsecs: int, frame_id: str, station_id: int,
                station_type: int, ego: Optional[EgoState] = None, seq: int = 0) -> bytes:
    """The list's bytes before the object count."""
    frame = frame_id.encode('utf-8')
    if ego is None:
        ego_values = [0.0] * 8
    else:
        cov = _sym3(ego.position_cov)[0]
        ego_values = [float(ego.position[0]), float(ego.position[1]), float(ego.yaw),
                      *cov.tolist(), float(ego.velocity[0]), float(ego.velocity[1])]
    return b''.join((_STAMP.pack(seq, stamp_secs, stamp_nsecs), _U32.pack(len(frame)), frame,
                     _STATION_EGO.pack(station_id, station_type, *ego_values)))


def object_records(batch: ObjectBatch, source_count=None) -> np.ndarray:
    """The N records of ``batch``; ``source_count``: each object's number of sources.

    :raises ValueError: on values the message cannot hold (ids out of range, ...).
    """
    rec = new_object_records(RECORD_DTYPE, batch, 'source_count', source_count)
    rec['x'], rec['y'] = batch.pos[:, 0], batch.pos[:, 1]
    rec['z'] = batch.z
    rec['yaw'] = batch.yaw
    rec['pos_cov'] = _sym3(batch.pos_cov)
    rec['vx'], rec['vy'] = batch.vel[:, 0], batch.vel[:, 1]
    rec['vel_cov'] = _sym3(batch.vel_cov)
    rec['dims'] = batch.dims
    return rec


def _payload(head: bytes, records: np.ndarray, sources: Optional[Sources], a: int, b: int
             ) -> bytes:
    if sources is None:
        sa = sb = 0
        station = object_id = b''
    else:
        sa, sb = int(sources.bounds[a]), int(sources.bounds[b])
        station, object_id = sources.station[sa:sb].data, sources.object_id[sa:sb].data
    count = _U32.pack(sb - sa)
    return b''.join((head, _U32.pack(b - a), records[a:b].data, count, station, count,
                     object_id))


def encode_segments(head: bytes, records: np.ndarray, sources: Optional[Sources],
                    max_payload_bytes: Optional[int], rows: Optional[range] = None
                    ) -> List[bytes]:
    """One list (``head`` + records ``rows`` with their ``sources``) as few payloads as fit
    ``max_payload_bytes`` each; each segment is a complete list holding a run of the objects
    (CPM segmentation does the same), so a receiver can use each one alone.

    :param records: from :func:`object_records` (``source_count`` = ``sources.count``).
    :param sources: None if no record has any.
    :param max_payload_bytes: None: one payload, whatever its size.
    :raises ValueError: if the list does not fit 255 segments.
    """
    rows = range(len(records)) if rows is None else rows
    a0, n = rows.start, len(rows)
    records = np.ascontiguousarray(records)
    fixed = len(head) + 12

    def size(a, b):  # payload bytes of rows a0 + a .. a0 + b
        src = 0 if sources is None else int(sources.bounds[a0 + b] - sources.bounds[a0 + a])
        return fixed + (b - a) * RECORD_BYTES + 8 * src

    whole = size(0, n)
    if max_payload_bytes is None or whole <= max_payload_bytes:
        return [_payload(head, records, sources, a0, a0 + n)]
    for count in range(max(2, int(math.ceil(whole / float(max_payload_bytes)))),
                       min(255, max(n, 1)) + 1):
        step = int(math.ceil(n / float(count)))
        cuts = list(range(0, n, step)) + [n]
        if all(size(a, b) <= max_payload_bytes for a, b in zip(cuts[:-1], cuts[1:])):
            return [_payload(head, records, sources, a0 + a, a0 + b)
                    for a, b in zip(cuts[:-1], cuts[1:])]
    raise ValueError('object list of %d bytes cannot be split into 255 segments of %d bytes'
                     % (whole, max_payload_bytes))


def _parse(payload):
    """(head fields, records, (station, object) source arrays) of one payload."""
    data = payload if isinstance(payload, bytes) else bytes(payload)
    end = len(data)
    try:
        secs, nsecs, frame_id, station, n, p = parse_head(data, _STATION_EGO)
        if n * RECORD_BYTES > end - p:
            raise ValueError('%d objects need %d bytes, %d present' % (
                n, n * RECORD_BYTES, end - p))
        rec = np.frombuffer(data, dtype=RECORD_DTYPE, count=n, offset=p)
        p += n * RECORD_BYTES
        arrays = []
        for _ in range(2):
            (m,) = _U32.unpack_from(data, p)
            p += 4
            if 4 * m > end - p:
                raise ValueError('%d source ids run past the payload' % m)
            arrays.append(np.frombuffer(data, dtype='<u4', count=m, offset=p))
            p += 4 * m
    except struct.error as e:
        raise ValueError('truncated list: %s' % e)
    if p != end:
        raise ValueError('%d trailing bytes' % (end - p))
    if len(arrays[0]) != len(arrays[1]):
        raise ValueError('%d source stations but %d source objects' % (len(arrays[0]),
                                                                        len(arrays[1])))
    if int(rec['source_count'].sum(dtype=np.int64)) != len(arrays[0]):
        raise ValueError('objects claim %d sources, the list has %d' % (
            int(rec['source_count'].sum(dtype=np.int64)), len(arrays[0])))
    return (secs, nsecs, frame_id, station), rec, arrays


@dataclasses.dataclass
class ParsedList:
    """A checked list before conversion: head fields, record count and sources (or None)."""

    head: tuple  # (secs, nsecs, frame_id, (station_id, station_type, 8 ego values))
    count: int
    sources: Optional[Sources]


def parse_lists(payloads: Sequence) -> Tuple[ParsedList, np.ndarray]:
    """Check the segments of one list (or a single payload): the list with the head of the
    first segment, and the records of all segments.

    :raises ValueError: on truncated, inconsistent or trailing data and on unknown object
        classes; never anything else.
    """
    parsed = [_parse(p) for p in payloads]
    if not parsed:
        raise ValueError('no payload')
    rec = parsed[0][1] if len(parsed) == 1 else np.concatenate([r for _, r, _ in parsed])
    n = len(rec)
    if n and rec['cls'].max() > _MAX_CLASS:
        raise ValueError('unknown object class %d' % rec['cls'].max())
    sources = None
    if any(len(a[0]) for _, _, a in parsed):
        bounds = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(rec['source_count'], out=bounds[1:])
        sources = Sources(np.concatenate([a[0] for _, _, a in parsed]),
                          np.concatenate([a[1] for _, _, a in parsed]), bounds)
    return ParsedList(parsed[0][0], n, sources), rec


def record_columns(rec: np.ndarray) -> Dict[str, np.ndarray]:
    """The records as contiguous :class:`~.batch.ObjectBatch` columns (no station), plus
    ``finite``: the rows whose position and velocity are finite."""
    pos = np.stack((rec['x'], rec['y']), axis=1)
    vel = np.stack((rec['vx'], rec['vy']), axis=1)
    return dict(
        object_id=rec['object_id'].astype(np.int64), stamp=time_to_sec(rec['secs'], rec['nsecs']),
        cls=rec['cls'].astype(np.int64), cls_conf=rec['cls_conf'].astype(float), pos=pos,
        pos_cov=_full(rec['pos_cov']), vel=vel, vel_cov=_full(rec['vel_cov']),
        yaw=rec['yaw'].astype(float), z=rec['z'].astype(float), dims=rec['dims'].astype(float),
        sensors=rec['sensors'].astype(np.int64), existence=rec['existence'].astype(float),
        finite=np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1))


def decode_columns(lists: Sequence[ParsedList], columns: Dict[str, np.ndarray],
                   stations: Optional[Sequence[int]] = None) -> List[DecodedList]:
    """Convert checked lists whose rows are consecutive in ``columns`` (from
    :func:`record_columns`; the RSU converts a cycle's hundred lists at once, its receiver
    process does the column pass). ``stations`` fill the batches' station column (default:
    each list's ``station_id``). Objects with a non-finite position or velocity are left out
    and counted in ``dropped``.

    :raises ValueError: if the lists' object counts do not add up to the rows.
    """
    counts = np.array([p.count for p in lists], dtype=np.int64)
    if counts.sum() != len(columns['finite']):
        raise ValueError('%d rows for lists of %d objects' % (len(columns['finite']),
                                                              counts.sum()))
    ids = np.array([p.head[3][0] for p in lists] if stations is None else stations,
                   dtype=np.int64)
    columns = dict(columns, station=np.repeat(ids, counts))
    finite = columns.pop('finite')
    out = []
    a = 0
    for p in lists:
        b = a + p.count
        objects = ObjectBatch(**{k: v[a:b] for k, v in columns.items()})
        sources = p.sources
        keep = finite[a:b]
        dropped = p.count - int(np.count_nonzero(keep))
        if dropped:
            keep = np.flatnonzero(keep)
            objects = objects.take(keep)
            sources = sources.take(keep) if sources is not None else None
        if sources is not None:
            objects.source_ids = sources.strings()
        secs, nsecs, frame_id, fields = p.head
        x, y, yaw, cxx, cxy, cyy, vx, vy = fields[2:]
        ego = EgoState(position=(x, y), yaw=yaw, velocity=(vx, vy),
                       position_cov=[[cxx, cxy], [cxy, cyy]])
        out.append(DecodedList(
            station_id=fields[0], stamp_s=float(time_to_sec(secs, nsecs)), frame_id=frame_id,
            station_type=conversions.station_type(fields[1]), ego=ego, objects=objects,
            stamp_secs=secs, stamp_nsecs=nsecs, dropped=dropped))
        a = b
    return out


def decode_lists(payloads: Sequence, station: Optional[int] = None) -> DecodedList:
    """Parse the segments of one list (or a single payload) into one :class:`DecodedList`
    (:func:`parse_lists`, :func:`record_columns`, :func:`decode_columns`).

    :raises ValueError: as :func:`parse_lists`.
    """
    parsed, rec = parse_lists(payloads)
    return decode_columns([parsed], record_columns(rec),
                          None if station is None else [station])[0]


def from_msg(msg, max_payload_bytes: Optional[int]) -> Tuple[List[bytes], int]:
    """A V2XObjectList (the genpy message, read field by field) as compact payloads, as few as
    fit ``max_payload_bytes`` (:func:`encode_segments`); returns them and the number of
    ``source_ids`` strings that are not "station:object" / "station:ego" (left out).

    :raises ValueError: on values the compact list cannot hold (unknown classes, ids or times
        out of range, ...).
    """
    objects = conversions.batch_from_msg(msg)
    sources, bad = (None, 0) if objects.source_ids is None else \
        Sources.from_strings(objects.source_ids)
    stamp = msg.header.stamp
    head = encode_head(stamp.secs, stamp.nsecs, msg.header.frame_id, msg.station_id,
                       int(conversions.station_type(msg.station_type)),
                       conversions.ego_from_msg(msg))
    records = object_records(objects, None if sources is None else sources.count)
    return encode_segments(head, records, sources, max_payload_bytes), bad

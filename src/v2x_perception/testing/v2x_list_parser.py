"""V2XObjectList payloads parsed straight into :class:`~v2x_perception.v2x.batch.ObjectBatch`
arrays: the receive side of version 1 of the OBU<->RSU link, which carried V2XObjectList.

Not used by any node: the link carries V2XCompactObjectList
(:mod:`v2x_perception.link.compact_codec`), and a node receives a V2XObjectList as a genpy
message (:func:`v2x_perception.v2x.conversions.batch_from_msg` reads it as a batch).
``test/bench/bench_rsu_node.py`` parses version-1 payloads with it for its reference figures,
and ``test/python/test_rsu_codec.py`` reads what :mod:`v2x_perception.v2x.list_writer` writes
back with it. Parsing gives the same values as genpy ``deserialize`` followed by
``object_list_from_msg`` (the test checks it), and malformed input only ever raises ValueError.
"""

import math
import struct
from typing import Optional

import numpy as np

from v2x_perception.link.compact_codec import DecodedList, decode_text, parse_head
from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.v2x.conversions import station_type, time_to_sec
from v2x_perception.v2x.list_writer import COV2_INDEX, OBJECT_DTYPE, RECORD_BYTES, STATION_EGO
from v2x_perception.v2x.objects import EgoState, ObjectClass

_U32 = struct.Struct('<I')


def _yaw(q: np.ndarray) -> np.ndarray:
    """``quaternion_to_yaw`` of (N, 4) (x, y, z, w), with math.atan2 for identical results."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    num = (2.0 * (w * z + x * y)).tolist()
    den = (1.0 - 2.0 * (y * y + z * z)).tolist()
    return np.fromiter(map(math.atan2, num, den), dtype=float, count=len(num))


def _parse(payload):
    """(head fields, records, source ids or None) of one payload; ValueError if malformed."""
    data = memoryview(payload).cast('B') if not isinstance(payload, bytes) else payload
    end = len(data)
    try:
        secs, nsecs, frame_id, ego_fields, n, p = parse_head(data, STATION_EGO)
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
            strings.append(decode_text(data[p:p + length]))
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
        pos_cov=rec['pose_cov'][:, COV2_INDEX].reshape(n, 2, 2), vel=rec['linear'][:, :2].copy(),
        vel_cov=rec['twist_cov'][:, COV2_INDEX].reshape(n, 2, 2), yaw=_yaw(rec['orientation']),
        z=rec['position'][:, 2].copy(), dims=rec['dims'].copy(),
        sensors=rec['sensors'].astype(np.int64), existence=rec['existence'].astype(float),
        source_ids=ids)
    x, y, z, w = ego_fields[5:9]
    cov = ego_fields[9:45]
    ego = EgoState(position=ego_fields[2:4],
                   yaw=math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
                   velocity=ego_fields[45:47],
                   position_cov=[cov[i] for i in COV2_INDEX.tolist()])
    return DecodedList(station_id=sid, stamp_s=float(time_to_sec(secs, nsecs)), frame_id=frame_id,
                       station_type=station_type(ego_fields[1]), ego=ego, objects=objects,
                       stamp_secs=secs, stamp_nsecs=nsecs)

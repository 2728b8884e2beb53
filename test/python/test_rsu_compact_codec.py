"""compact_codec, the object lists of the OBU<->RSU link, against genpy's V2XCompactObjectList:
payloads written from arrays are byte-identical to genpy's serialize of the same message,
segments each hold a run of the objects and fit the limit, parsing gives genpy's values,
the OBU link's V2XObjectList -> compact conversion (from_msg, field by field) writes genpy's
bytes of the compact list holding what the object model reads of the message, the way back
(list_writer.write_list) keeps every value the object model holds, and bad payloads only ever
raise ValueError.

Needs the built workspace (generated message classes); skipped with a message otherwise.
"""

import math

import numpy as np
import pytest

from v2x_perception.link import compact_codec
from v2x_perception.v2x import list_writer
from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.conversions import time_from_sec
from v2x_perception.link.compact_codec import Sources
from v2x_perception.testing.codec_cases import (assert_batches_equal, corruptions,
                                                fill_random_head, fill_random_object_head,
                                                list_head_case, serialize, shared_scene_part,
                                                truncations)
from v2x_perception.v2x.objects import EgoState, ObjectList

msg = pytest.importorskip('v2x_perception.msg', reason='needs the built workspace (make build)')
conversions = pytest.importorskip('v2x_perception.v2x.conversions')

GOOD_IDS = ['1:2', '100:ego', '4294967295:4294967294', '0:0']


def random_batch(rng, n, with_ids):
    sym = rng.normal(0, 1, (n, 2, 2))
    sym = sym + sym.transpose(0, 2, 1)  # the wire carries symmetric covariances
    return ObjectBatch(
        station=np.full(n, 7, dtype=np.int64),
        object_id=rng.choice([0, 1, 12345, 2 ** 31, 2 ** 32 - 1], n).astype(np.int64),
        stamp=rng.choice([0.0, 0.999999999, 1.7e9 + 0.123456789, 4.2e9], n),
        cls=rng.integers(0, 4, n).astype(np.int64), cls_conf=rng.uniform(0, 1, n),
        pos=rng.normal(0, 1e3, (n, 2)), pos_cov=sym, vel=rng.normal(0, 10, (n, 2)),
        vel_cov=sym[::-1].copy(), yaw=rng.uniform(-10, 10, n), z=rng.normal(0, 1, n),
        dims=rng.uniform(0, 20, (n, 3)), sensors=rng.integers(0, 256, n).astype(np.int64),
        existence=rng.uniform(0, 1, n),
        source_ids=[[GOOD_IDS[j] for j in rng.integers(0, len(GOOD_IDS), rng.integers(0, 4))]
                    for _ in range(n)] if with_ids else None)


def reference_message(batch, secs, nsecs, frame_id, station_id, stype, ego):
    """A plain genpy V2XCompactObjectList, field by field from the batch."""
    m = msg.V2XCompactObjectList()
    m.header.stamp.secs, m.header.stamp.nsecs = secs, nsecs
    m.header.frame_id = frame_id
    m.station_id, m.station_type = station_id, int(stype)
    m.ego_x, m.ego_y = (float(v) for v in ego.position)
    m.ego_yaw = float(ego.yaw)
    c = ego.position_cov
    m.ego_position_covariance = [c[0, 0], 0.5 * (c[0, 1] + c[1, 0]), c[1, 1]]
    m.ego_vx, m.ego_vy = (float(v) for v in ego.velocity)
    for i in range(len(batch)):
        o = msg.V2XCompactObject()
        o.object_id = int(batch.object_id[i])
        s, ns = time_from_sec([batch.stamp[i]])
        o.measurement_time.secs, o.measurement_time.nsecs = int(s[0]), int(ns[0])
        o.classification = int(batch.cls[i])
        o.classification_confidence = float(batch.cls_conf[i])
        o.x, o.y = (float(v) for v in batch.pos[i])
        o.z, o.yaw = float(batch.z[i]), float(batch.yaw[i])
        for name, cov in (('position_covariance', batch.pos_cov[i]),
                          ('velocity_covariance', batch.vel_cov[i])):
            setattr(o, name, [cov[0, 0], 0.5 * (cov[0, 1] + cov[1, 0]), cov[1, 1]])
        o.vx, o.vy = (float(v) for v in batch.vel[i])
        o.dimensions = [float(v) for v in batch.dims[i]]
        o.source_sensors = int(batch.sensors[i])
        o.existence_confidence = float(batch.existence[i])
        ids = batch.source_ids[i] if batch.source_ids is not None else []
        o.source_count = len(ids)
        for text in ids:
            st, _, ob = text.partition(':')
            m.source_station_ids.append(int(st))
            m.source_object_ids.append(EGO_OBJECT_ID if ob == 'ego' else int(ob))
        m.objects.append(o)
    return m


def codec_inputs(batch):
    sources = Sources.from_strings(batch.source_ids)[0] if batch.source_ids is not None \
        else None
    return compact_codec.object_records(batch, None if sources is None else sources.count), \
        sources


def test_md5sum_is_the_built_message():
    assert msg.V2XCompactObjectList._md5sum == compact_codec.MD5SUM
    assert len(serialize(msg.V2XCompactObject())) == compact_codec.RECORD_BYTES


@pytest.mark.parametrize('seed', range(10))
def test_encode_byte_identical_to_genpy(seed):
    rng = np.random.default_rng(seed)
    n = [0, 1, 2, 37, 200][seed % 5]
    batch = random_batch(rng, n, with_ids=seed % 2 == 1)
    ego, frame, stype = list_head_case(rng, seed)
    head = compact_codec.encode_head(1700000000, 123456789, frame, 4242, int(stype), ego)
    records, sources = codec_inputs(batch)
    ref = reference_message(batch, 1700000000, 123456789, frame, 4242, stype, ego)
    assert compact_codec.encode_segments(head, records, sources, None) == [serialize(ref)]
    if n > 4:  # a run of rows: one vehicle's share of everything the RSU sends
        part = reference_message(batch.take(np.arange(2, n - 1)), 1700000000, 123456789, frame,
                                 4242, stype, ego)
        assert compact_codec.encode_segments(head, records, sources, None, range(2, n - 1)) == \
            [serialize(part)]
    # A 200-object list is one datagram of the link (65000 bytes less the envelope).
    if n == 200:
        assert len(compact_codec.encode_segments(head, records, sources, 65000 - 105)) == 1


@pytest.mark.parametrize('with_ids', [False, True])
def test_segments_fit_and_decode_alone(with_ids):
    rng = np.random.default_rng(9)
    batch = random_batch(rng, 300, with_ids)
    records, sources = codec_inputs(batch)
    head = compact_codec.encode_head(5, 6, 'map', 3, 5, EgoState())
    whole = compact_codec.encode_segments(head, records, sources, None)[0]
    full = compact_codec.decode_lists([whole])
    for limit in (len(whole), len(whole) - 1, 20000, 6000, 1000):
        for rows in (range(300), range(17, 230)):
            parts = compact_codec.encode_segments(head, records, sources, limit, rows)
            assert all(len(p) <= limit for p in parts)
            assert len(parts) == 1 or limit < len(whole)
            alone = [compact_codec.decode_lists([p]) for p in parts]
            assert sum(len(d.objects) for d in alone) == len(rows)
            merged = compact_codec.decode_lists(parts)
            want = full.objects.take(np.arange(rows.start, rows.stop))
            assert_batches_equal(merged.objects, want)
    with pytest.raises(ValueError):  # one object per segment would need more than 255
        compact_codec.encode_segments(head, records, sources, len(head) + 12 + 146 + 50)


def random_message(rng, n, with_ids):
    """A genpy compact list with arbitrary field values."""
    m = msg.V2XCompactObjectList()
    fill_random_head(m, rng, n)
    m.ego_x, m.ego_y, m.ego_yaw, m.ego_vx, m.ego_vy = rng.normal(0, 100, 5).tolist()
    m.ego_position_covariance = rng.normal(0, 1, 3).tolist()
    for _ in range(n):
        o = msg.V2XCompactObject()
        fill_random_object_head(o, rng)
        o.x, o.y, o.z, o.yaw, o.vx, o.vy = rng.normal(0, 1e3, 6).tolist()
        o.position_covariance = rng.normal(0, 1, 3).tolist()
        o.velocity_covariance = rng.normal(0, 1, 3).tolist()
        o.dimensions = rng.uniform(0, 9, 3).tolist()
        o.source_sensors = int(rng.integers(0, 256))
        o.existence_confidence = float(rng.uniform(0, 1))
        if with_ids:
            o.source_count = int(rng.integers(0, 3))
            m.source_station_ids.extend(rng.integers(0, 2 ** 32, o.source_count).tolist())
            m.source_object_ids.extend(rng.integers(0, 2 ** 32, o.source_count).tolist())
        m.objects.append(o)
    return m


@pytest.mark.parametrize('seed', range(8))
def test_decode_equals_genpy(seed):
    rng = np.random.default_rng(100 + seed)
    n = [0, 1, 5, 80][seed % 4]
    with_ids = seed % 2 == 1
    m = random_message(rng, n, with_ids)
    data = serialize(m)
    ref = msg.V2XCompactObjectList().deserialize(data)
    got = compact_codec.decode_lists([data], station=33)
    assert (got.station_id, got.stamp_secs, got.stamp_nsecs, got.frame_id) == (
        ref.station_id, ref.header.stamp.secs, ref.header.stamp.nsecs, ref.header.frame_id)
    assert got.stamp_s == ref.header.stamp.to_sec() and got.dropped == 0
    assert int(got.station_type) == (ref.station_type if ref.station_type in (0, 5, 15) else 0)
    assert got.ego.position.tolist() == [ref.ego_x, ref.ego_y] and got.ego.yaw == ref.ego_yaw
    c = ref.ego_position_covariance
    assert got.ego.position_cov.tolist() == [[c[0], c[1]], [c[1], c[2]]]
    b = got.objects
    assert b.station.tolist() == [33] * n
    k = 0
    for i, o in enumerate(ref.objects):
        assert b.object_id[i] == o.object_id and b.cls[i] == o.classification
        assert b.stamp[i] == o.measurement_time.to_sec()
        assert b.pos[i].tolist() == [o.x, o.y] and b.vel[i].tolist() == [o.vx, o.vy]
        assert (b.z[i], b.yaw[i]) == (o.z, o.yaw)
        p, v = o.position_covariance, o.velocity_covariance
        assert b.pos_cov[i].tolist() == [[p[0], p[1]], [p[1], p[2]]]
        assert b.vel_cov[i].tolist() == [[v[0], v[1]], [v[1], v[2]]]
        assert b.dims[i].tolist() == list(o.dimensions)
        assert (b.sensors[i], b.cls_conf[i], b.existence[i]) == (
            o.source_sensors, o.classification_confidence, o.existence_confidence)
        if with_ids:
            want = ['%d:%s' % (s, 'ego' if x == EGO_OBJECT_ID else x) for s, x in zip(
                ref.source_station_ids[k:k + o.source_count],
                ref.source_object_ids[k:k + o.source_count])]
            assert b.source_ids[i] == want
            k += o.source_count
    if not with_ids or not k:
        assert b.source_ids is None


def test_non_finite_objects_left_out_and_counted():
    rng = np.random.default_rng(3)
    batch = random_batch(rng, 6, True)
    batch.pos[1, 0] = np.nan
    batch.vel[4, 1] = np.inf
    records, sources = codec_inputs(batch)
    head = compact_codec.encode_head(1, 0, 'map', 2, 5)
    got = compact_codec.decode_lists(compact_codec.encode_segments(head, records, sources, None))
    assert got.dropped == 2
    keep = [0, 2, 3, 5]
    assert got.objects.object_id.tolist() == batch.object_id[keep].tolist()
    assert got.objects.source_ids == [batch.source_ids[i] for i in keep]


def test_bad_payloads_raise_value_error_only():
    rng = np.random.default_rng(11)
    for with_ids in (False, True):
        data = serialize(random_message(rng, 4, with_ids))
        for bad in truncations(data):
            with pytest.raises(ValueError):
                compact_codec.decode_lists([bad])
    # Random bytes and random corruptions of a valid list: parsed or ValueError, nothing else.
    for data in corruptions(serialize(random_message(rng, 3, True)), rng):
        try:
            compact_codec.decode_lists([data])
        except ValueError:
            pass
    with pytest.raises(ValueError):
        compact_codec.decode_lists([])
    m = random_message(rng, 2, False)
    m.objects[1].classification = 9
    with pytest.raises(ValueError, match='class'):
        compact_codec.decode_lists([serialize(m)])
    m = random_message(rng, 2, False)
    m.objects[0].source_count = 1  # claims a source the arrays do not hold
    with pytest.raises(ValueError, match='sources'):
        compact_codec.decode_lists([serialize(m)])
    m.source_station_ids, m.source_object_ids = [1], []
    with pytest.raises(ValueError, match='source'):
        compact_codec.decode_lists([serialize(m)])


def v2x_message(rng, n):
    """A V2XObjectList as an OBU publishes it (planar covariances, yaw quaternions)."""
    batch = random_batch(rng, n, True)
    batch.stamp = rng.uniform(1.6e9, 1.8e9, n)
    batch.source_ids[0] = ['camera:3', '5:7', '8:x', '1:99999999999']  # three not station:object
    olist_objects = batch.to_objects()
    ego = EgoState(position=(3.0, -4.0), yaw=2.0, velocity=(1.0, 0.5),
                   position_cov=[[0.2, 0.01], [0.01, 0.3]])
    m = conversions.object_list_to_msg(ObjectList(station_id=12, stamp_s=0.0, frame_id='map',
                                                  ego=ego, objects=olist_objects))
    m.header.stamp.secs, m.header.stamp.nsecs = 1700000123, 987654321
    return m, batch


def test_v2x_list_round_trip_keeps_the_object_model():
    rng = np.random.default_rng(21)
    m, batch = v2x_message(rng, 200)
    payloads, bad = compact_codec.from_msg(m, 65000 - 105)
    assert bad == 3 and len(payloads) == 1
    decoded = compact_codec.decode_lists(payloads)
    assert (decoded.stamp_secs, decoded.stamp_nsecs) == (1700000123, 987654321)
    back = msg.V2XObjectList().deserialize(list_writer.write_list(decoded))
    assert back.header.stamp == m.header.stamp and back.header.frame_id == 'map'
    assert (back.station_id, back.station_type) == (12, m.station_type)
    assert back.objects[0].source_ids == ['5:7']
    assert [o.source_ids for o in back.objects[1:]] == [o.source_ids for o in m.objects[1:]]
    ref = conversions.object_list_from_msg(msg.V2XObjectList().deserialize(serialize(m)))
    got = conversions.object_list_from_msg(back)
    assert got.ego.yaw == pytest.approx(ref.ego.yaw, abs=1e-12)
    np.testing.assert_array_equal(got.ego.position, ref.ego.position)
    np.testing.assert_array_equal(got.ego.position_cov, ref.ego.position_cov)
    for a, b in zip(got.objects, ref.objects):
        assert (a.object_id, a.classification, a.source_sensors) == (
            b.object_id, b.classification, b.source_sensors)
        assert abs(a.stamp_s - b.stamp_s) < 1e-6  # float64 seconds on the way
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.velocity, b.velocity)
        np.testing.assert_allclose(a.position_cov, b.position_cov, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.velocity_cov, b.velocity_cov, rtol=0, atol=1e-15)
        assert math.cos(a.yaw - b.yaw) == pytest.approx(1.0, abs=1e-12)
        assert (a.z, a.dimensions) == (b.z, b.dimensions)
        assert a.existence_confidence == b.existence_confidence
    # The compact payload is about a fifth of the V2XObjectList's size.
    assert len(payloads[0]) < len(serialize(m)) / 4.5


@pytest.mark.parametrize('seed', range(6))
def test_from_msg_byte_identical_to_genpy(seed):
    """The OBU's uplink: from_msg writes, straight from the V2XObjectList's fields, the bytes
    genpy serializes for the compact list of what the object model reads of that message
    (object_list_from_msg); segments hold the same objects."""
    rng = np.random.default_rng(40 + seed)
    n = [0, 1, 7, 200, 450, 3][seed]
    batch = random_batch(rng, n, with_ids=seed % 2 == 1)
    batch.stamp = rng.uniform(0, 4.2e9, n)
    ego = EgoState(position=rng.normal(0, 100, 2), yaw=float(rng.uniform(-4, 4)),
                   velocity=rng.normal(0, 5, 2), position_cov=rng.normal(0, 1, (2, 2)))
    m = conversions.object_list_to_msg(ObjectList(
        station_id=int(rng.integers(0, 2 ** 32)), stamp_s=0.0, frame_id=['map', 'ünï', ''][n % 3],
        ego=ego, objects=batch.to_objects()))
    m.header.stamp.secs = int(rng.integers(0, 2 ** 32))
    m.header.stamp.nsecs = int(rng.integers(0, 2 ** 32))  # also non-canonical: kept as sent
    m.station_type = [0, 5, 15, 99][seed % 4]
    for o in m.objects[::3]:  # any quaternion, not only yaw rotations
        q = o.pose.pose.orientation
        q.x, q.y, q.z, q.w = rng.normal(0, 1, 4).tolist()
    model = conversions.object_list_from_msg(msg.V2XObjectList().deserialize(serialize(m)))
    whole = serialize(reference_message(
        ObjectBatch.from_objects(model.objects, m.station_id), m.header.stamp.secs,
        m.header.stamp.nsecs, m.header.frame_id, m.station_id, model.station_type, model.ego))
    assert compact_codec.from_msg(m, None) == ([whole], 0)
    assert compact_codec.from_msg(msg.V2XObjectList().deserialize(serialize(m)), None) == (
        [whole], 0)
    segments, bad = compact_codec.from_msg(m, 6000)
    assert bad == 0 and all(len(p) <= 6000 for p in segments)
    assert (len(segments) > 1) == (len(whole) > 6000)
    assert_batches_equal(compact_codec.decode_lists(segments).objects,
                         compact_codec.decode_lists([whole]).objects)


def test_sources_from_fusion_groups_equal_fused_source_ids():
    from v2x_perception.rsu.fusion import Fuser

    rng = np.random.default_rng(3)
    parts = []
    for s in (1, 9, 2 ** 32 - 1):
        ids = np.arange(30)
        ids[-1] = EGO_OBJECT_ID
        parts.append(shared_scene_part(random_batch(rng, 30, False), s, ids, rng))
    fused = Fuser().fuse(ObjectBatch.concat(parts), 100.0)
    sources = Sources.from_groups(fused.station, fused.object_id, fused.order, fused.starts)
    assert sources.strings() == fused.source_ids()
    assert any(c > 1 for c in sources.count)
    pick = rng.permutation(len(fused.batch))[:25]
    assert sources.take(pick).strings() == [fused.source_ids()[i] for i in pick]
    assert sources.take(np.zeros(0, dtype=np.int64)).strings() == []

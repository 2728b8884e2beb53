"""list_writer against genpy: the V2XObjectList payloads written from arrays are byte-identical
to genpy's serialize of the message conversions.object_list_to_msg builds;
conversions.batch_from_msg reads a message's objects as exactly what object_list_from_msg gives
(from_objects of it); and the version-1 parser
(testing/v2x_list_parser, the bench's reference) gives exactly what genpy deserialize +
object_list_from_msg give.
Random lists (seeded) plus edge cases: empty lists, unicode and long strings, id and time
limits, non-canonical nanoseconds; truncated and random payloads only ever raise ValueError.

Needs the built workspace (generated message classes); skipped with a message otherwise.
"""

import math

import numpy as np
import pytest

from v2x_perception.testing import v2x_list_parser
from v2x_perception.v2x import list_writer
from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.conversions import time_from_sec
from v2x_perception.testing.codec_cases import (assert_batches_equal, corruptions,
                                                fill_random_head, fill_random_object_head,
                                                list_head_case, serialize, shared_scene_part,
                                                truncations)
from v2x_perception.v2x.objects import EgoState, ObjectList, StationType

msg = pytest.importorskip('v2x_perception.msg', reason='needs the built workspace (make build)')
conversions = pytest.importorskip('v2x_perception.v2x.conversions')

IDS = ['1:2', '100:ego', 'ünïcødé:ß→✓', 'x' * 3000, '', '4294967295:4294967294']


def random_batch(rng, n, with_ids):
    """n objects with values over their full ranges; every few with source ids."""
    ids = [[IDS[j] for j in rng.integers(0, len(IDS), rng.integers(0, 4))] for _ in range(n)]
    return ObjectBatch(
        station=np.full(n, 7, dtype=np.int64),
        object_id=rng.choice([0, 1, 12345, 2 ** 31, 2 ** 32 - 1], n).astype(np.int64),
        stamp=rng.choice([0.0, -5.0, 0.999999999, 1.7e9 + 0.123456789, 4.2e9], n) +
        rng.uniform(0, 1, n) * rng.integers(0, 2, n),
        cls=rng.integers(0, 4, n).astype(np.int64), cls_conf=rng.uniform(0, 1, n),
        pos=rng.normal(0, 1e3, (n, 2)), pos_cov=rng.normal(0, 1, (n, 2, 2)),
        vel=rng.normal(0, 10, (n, 2)), vel_cov=rng.normal(0, 1, (n, 2, 2)),
        yaw=rng.uniform(-10, 10, n), z=rng.normal(0, 1, n), dims=rng.uniform(0, 20, (n, 3)),
        sensors=rng.integers(0, 256, n).astype(np.int64), existence=rng.uniform(0, 1, n),
        source_ids=ids if with_ids else None)


def reference_payload(batch, stamp_s, frame_id, station_id, stype, ego):
    """The RSU's former path: V2XObject per row, genpy message, genpy serialize."""
    objs = batch.to_objects()
    olist = ObjectList(station_id=station_id, stamp_s=stamp_s, frame_id=frame_id,
                       station_type=stype, ego=ego, objects=objs)
    return conversions.object_list_to_msg(olist)


def codec_inputs(batch):
    if batch.source_ids is None:
        return list_writer.fixed_records(batch), None
    tails = list_writer.Tails.from_strings(batch.source_ids)
    return list_writer.fixed_records(batch, tails.count), tails


def codec_head(stamp_s, frame_id, station_id, stype, ego):
    secs, nsecs = time_from_sec([stamp_s])
    return list_writer.write_head(int(secs[0]), int(nsecs[0]), frame_id, station_id, int(stype),
                                  ego)


def test_md5sum_is_the_built_message():
    assert msg.V2XObjectList._md5sum == list_writer.MD5SUM


@pytest.mark.parametrize('seed', range(12))
def test_encode_byte_identical_to_genpy(seed):
    rng = np.random.default_rng(seed)
    n = [0, 1, 2, 37, 200][seed % 5]
    batch = random_batch(rng, n, with_ids=seed % 2 == 1)
    ego, frame, stype = list_head_case(rng, seed)
    stamp = float(rng.choice([0.0, 1.7e9 + 0.5, 12.000000001]))
    ref = reference_payload(batch, stamp, frame, 4242, stype, ego)
    head = codec_head(stamp, frame, 4242, stype, ego)
    records, tails = codec_inputs(batch)
    assert list_writer.write(head, records, tails) == serialize(ref)
    # A sub-range of rows (one vehicle's share of all sent objects).
    if n > 4:
        part = reference_payload(batch.take(np.arange(2, n - 1)), stamp, frame, 4242, stype, ego)
        assert list_writer.write(head, records, tails, range(2, n - 1)) == serialize(part)


def test_encode_rejects_what_genpy_cannot_serialise():
    rng = np.random.default_rng(5)
    for field, value in (('object_id', 2 ** 32), ('object_id', -1), ('cls', 256),
                         ('sensors', -1), ('stamp', float('nan')), ('stamp', 2.0 ** 32)):
        batch = random_batch(rng, 3, False)
        getattr(batch, field)[1] = value
        with pytest.raises(ValueError):
            list_writer.fixed_records(batch)


def test_source_id_tails_equal_fused_source_ids():
    from v2x_perception.rsu.fusion import Fuser

    rng = np.random.default_rng(3)
    parts = []
    for s in (1, 9, 10, 99, 12345, 2 ** 32 - 1):  # every digit count edge
        b = random_batch(rng, 30, False)
        ids = rng.choice([0, 9, 10, 99, 100, 2 ** 32 - 2], 30).astype(np.int64)
        ids[:6] = [0, 1, 9, 10, 2 ** 32 - 2, EGO_OBJECT_ID]
        parts.append(shared_scene_part(b, s, np.unique(ids), rng))
    fused = Fuser().fuse(ObjectBatch.concat(parts), 100.0)
    expected = fused.source_ids()
    ref = list_writer.Tails.from_strings(expected)
    cache = list_writer.SourceIdTails()
    for _ in range(2):  # the second time from the cache
        tails = cache.tails(fused.station, fused.object_id, fused.order, fused.starts)
        assert tails.count.tolist() == ref.count.tolist()
        assert [tails.data[a:b] for a, b in zip(tails.start, tails.stop)] == \
            [ref.data[a:b] for a, b in zip(ref.start, ref.stop)]
    assert any(len(e) > 1 for e in expected) and any('ego' in s for e in expected for s in e)
    empty = cache.tails(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
    assert empty.data == b'' and len(empty.count) == 0


def random_message(rng, n, with_ids):
    """A genpy list with arbitrary field values (also ones no encoder of ours writes)."""
    m = msg.V2XObjectList()
    m.header.seq = int(rng.integers(0, 2 ** 32))
    fill_random_head(m, rng, n, nsecs_below=2 ** 32)  # also non-canonical (>= 1e9)
    m.ego_pose.pose.position.x, m.ego_pose.pose.position.y = rng.normal(0, 100, 2).tolist()
    q = rng.normal(0, 1, 4)
    (m.ego_pose.pose.orientation.x, m.ego_pose.pose.orientation.y,
     m.ego_pose.pose.orientation.z, m.ego_pose.pose.orientation.w) = q.tolist()
    m.ego_pose.covariance = rng.normal(0, 1, 36).tolist()
    m.ego_velocity.twist.linear.x, m.ego_velocity.twist.linear.y = rng.normal(0, 5, 2).tolist()
    for i in range(n):
        o = msg.V2XObject()
        fill_random_object_head(o, rng, nsecs_below=2 ** 32)
        o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = \
            rng.normal(0, 1e3, 3).tolist()
        (o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
         o.pose.pose.orientation.w) = rng.normal(0, 1, 4).tolist()
        o.pose.covariance = rng.normal(0, 1, 36).tolist()
        o.velocity.twist.linear.x, o.velocity.twist.linear.y = rng.normal(0, 10, 2).tolist()
        o.velocity.covariance = rng.normal(0, 1, 36).tolist()
        o.dimensions.x, o.dimensions.y, o.dimensions.z = rng.uniform(0, 9, 3).tolist()
        o.source_sensors = int(rng.integers(0, 256))
        o.existence_confidence = float(rng.uniform(0, 1))
        if with_ids:
            o.source_ids = [IDS[j] for j in rng.integers(0, len(IDS), rng.integers(0, 3))]
        m.objects.append(o)
    return m


@pytest.mark.parametrize('seed', range(10))
def test_decode_equals_genpy_and_object_list_from_msg(seed):
    rng = np.random.default_rng(100 + seed)
    n = [0, 1, 5, 80, 200][seed % 5]
    m = random_message(rng, n, with_ids=seed % 2 == 1)
    data = serialize(m)
    received = msg.V2XObjectList().deserialize(data)
    ref = conversions.object_list_from_msg(received)
    ref_objects = ObjectBatch.from_objects(ref.objects, 33)
    got = v2x_list_parser.decode_list(data, station=33)
    assert_batches_equal(got.objects, ref_objects)
    assert (got.station_id, got.stamp_s, got.frame_id, got.station_type) == (
        ref.station_id, ref.stamp_s, ref.frame_id, ref.station_type)
    for name in ('position', 'velocity', 'position_cov'):
        assert np.array_equal(getattr(got.ego, name), getattr(ref.ego, name)), name
    assert got.ego.yaw == ref.ego.yaw
    stations = v2x_list_parser.decode_list(memoryview(data)).objects.station
    assert stations.tolist() == [m.station_id] * n
    # What the OBU link reads of a message (the one it was built as, float32 fields not yet
    # rounded, and the one received): the same batch.
    for source in (m, received):
        assert_batches_equal(conversions.batch_from_msg(source, 33), ref_objects)
    assert conversions.batch_from_msg(m).station.tolist() == [m.station_id] * n


def test_bad_payloads_raise_value_error_only():
    rng = np.random.default_rng(11)
    for with_ids in (False, True):
        data = serialize(random_message(rng, 4, with_ids))
        for bad in truncations(data):
            with pytest.raises(ValueError):
                v2x_list_parser.decode_list(bad)
    # Random bytes and random corruptions of a valid list: parsed or ValueError, nothing else.
    for data in corruptions(serialize(random_message(rng, 3, True)), rng):
        try:
            v2x_list_parser.decode_list(data)
        except ValueError:
            pass
    # An unknown class is refused like object_list_from_msg refuses it.
    m = random_message(rng, 2, False)
    m.objects[1].classification = 9
    with pytest.raises(ValueError):
        conversions.object_list_from_msg(m)
    with pytest.raises(ValueError):
        v2x_list_parser.decode_list(serialize(m))
    with pytest.raises(ValueError):
        conversions.batch_from_msg(m)


def test_invalid_utf8_replaced_as_genpy_does():
    m = random_message(np.random.default_rng(2), 1, True)
    m.objects[0].source_ids = ['ok']
    data = serialize(m).replace(b'\x02\x00\x00\x00ok', b'\x02\x00\x00\x00\xff\xfe')
    ref = msg.V2XObjectList().deserialize(data)
    got = v2x_list_parser.decode_list(data).objects.source_ids
    assert got == [list(ref.objects[0].source_ids)]


def test_round_trip_through_codec():
    rng = np.random.default_rng(4)
    batch = random_batch(rng, 50, True)
    batch.stamp = np.abs(batch.stamp) % 4e9
    records, tails = codec_inputs(batch)
    head = codec_head(1.5e9, 'map', 9, StationType.PASSENGER_CAR, EgoState())
    payload = list_writer.write(head, records, tails)
    back = v2x_list_parser.decode_list(payload, station=7)
    np.testing.assert_allclose(back.objects.pos, batch.pos)
    np.testing.assert_allclose(np.cos(back.objects.yaw - batch.yaw), 1.0)
    assert back.objects.source_ids == [list(i) for i in batch.source_ids]
    assert math.isclose(back.stamp_s, 1.5e9)
    # genpy reads the written bytes as batch_from_msg reads them.
    assert_batches_equal(conversions.batch_from_msg(msg.V2XObjectList().deserialize(payload), 7),
                         back.objects)

"""Integration: one RSU and three OBU links, each station with its own ROS master, over
loopback UDP through seeded lossy relays (loss, duplication, reordering), plus a forger.

Checks: the occluded vehicle 1 receives the pedestrian (fused from vehicles 2 and 3, one object
with both source ids) within the stated latency; while datagrams are lost/duplicated/reordered
no fused pedestrian disappears at vehicle 1 for longer than the expiry time and it never
appears twice; the forged, garbage and unsigned datagrams are rejected and counted.

Needs the built workspace (``make build``); skipped with a message otherwise. Bounded: every
wait is a condition with a deadline; about 25 s in total.
"""

import math
import os
import shutil
import socket
import time

import numpy as np
import pytest

from v2x_perception.link import security
from v2x_perception.link.envelope import Envelope, decode, encode
from v2x_perception.testing.multimaster import DEVEL_SETUP, Harness, free_port
from v2x_perception.testing.lossy_relay import LossyRelay

pytestmark = pytest.mark.skipif(
    not os.path.exists(DEVEL_SETUP) or not shutil.which('rosmaster', path='/usr/bin'),
    reason='needs the built workspace (make build) and rosmaster')

RSU_ID = 1000
EXPIRY_S = 1.0
#: Stated end-to-end bound: RSU fusion stamp -> list republished at the vehicle's ROS master.
LATENCY_BOUND_S = 0.5
#: The first fused pedestrian must reach vehicle 1 this soon after its OBU link is up.
FIRST_DELIVERY_S = 15.0
#: The RSU node's start-up (its first diagnostics) [s].
STARTUP_S = 30.0


def pedestrians(rec):
    return [o for o in rec.get('objects', []) if o['cls'] == 1]


def test_three_obus_one_rsu_lossy_link(tmp_path):
    keys = str(tmp_path / 'keys')
    rogue = str(tmp_path / 'rogue')
    for sid in (RSU_ID, 1, 2, 3):
        security.generate_station_key(keys, sid)
    security.generate_station_key(rogue, 2)  # claims to be vehicle 2, key not trusted
    h = Harness(str(tmp_path))
    relays = []
    try:
        rsu_port = free_port(socket.SOCK_DGRAM)
        rsu_master = h.master()
        h.node('rsu_node', 'rsu', rsu_master, {
            'station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': rsu_port,
            'private_key': security.private_key_path(keys, RSU_ID), 'trust_store': keys,
            'expiry_s': EXPIRY_S, 'cycle_hz': 10.0})
        h.probe('rsu_probe', rsu_master, [('/diagnostics', 'DiagnosticArray')])
        # The RSU's diagnostics mean its socket is bound: only then the vehicles' sockets.
        diag = next((rec for rec in h.records(STARTUP_S) if rec['probe'] == 'rsu_probe'), None)
        h.check_alive()
        assert diag is not None, 'no RSU diagnostics within %.0f s\n%s' % (STARTUP_S,
                                                                          h.log_tails())
        captured = []
        t0 = time.time()
        for k, sid in enumerate((1, 2, 3)):
            tap = (lambda d, data: captured.append(data) if d == 'up' else None) if sid == 2 \
                else None
            relay = LossyRelay(('127.0.0.1', rsu_port), loss=0.2, duplicate=0.1, reorder=0.2,
                               max_delay_s=0.05, seed=k, tap=tap)
            relays.append(relay)
            uri = h.master()
            h.node('obu_link_node', 'obu_link', uri, {
                'station_id': sid, 'rsu_address': '127.0.0.1', 'rsu_port': relay.address[1],
                'rsu_station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': 0,
                'private_key': security.private_key_path(keys, sid), 'trust_store': keys})
            h.node('synthetic_obu', 'perception', uri, {
                'vehicle_index': k, 'station_id': sid, 'rate_hz': 10.0, 't0': t0})
            if sid == 1:
                h.probe('vehicle1_probe', uri, [('/rsu/objects', 'V2XObjectList'),
                                                ('/rsu/advisory', 'Advisory')])

        # 1. The occluded vehicle learns of the pedestrian.
        first = None
        start = time.monotonic()
        first_delivery = None
        lists, sources = 0, set()  # what vehicle 1 got instead, for the failure message
        for rec in h.records(FIRST_DELIVERY_S):
            if rec['probe'] == 'rsu_probe':
                diag = rec
            elif rec['probe'] == 'vehicle1_probe' and rec['type'] == 'V2XObjectList':
                lists += 1
                sources.update(tuple(sorted(p['src'])) for p in pedestrians(rec))
                if pedestrians(rec) and first_delivery is None:
                    first_delivery = time.monotonic() - start
                # Once both seeing vehicles' lists are in: one object with both source ids.
                if pedestrians(rec) and len(pedestrians(rec)[0]['src']) == 2:
                    first = rec
                    break
        h.check_alive()
        assert first is not None, (
            'vehicle 1 never received the pedestrian fused from 2 and 3 within %.0f s: %d lists '
            'at vehicle 1, pedestrian sources %s, first pedestrian after %s s; RSU %s\n%s' % (
                FIRST_DELIVERY_S, lists, sorted(sources), first_delivery,
                diag['status'][0]['values'], h.log_tails()))
        assert len(pedestrians(first)) == 1
        ped = pedestrians(first)[0]
        assert sorted(s for s in ped['src']) == ['2:1', '3:1'], ped  # vehicle 1 cannot see it
        assert first['frame_id'] == 'base_link'
        # Vehicle 1 stands at (-30, -2) facing +x; the pedestrian at (0, -5) is ~30 m ahead.
        assert abs(ped['x'] - 30.0) < 1.0 and abs(ped['y'] + 3.0) < 1.0, ped

        # 2. Forged (re-signed real payload, untrusted key), garbage and unsigned datagrams.
        forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        signer = security.Signer.from_file(security.private_key_path(rogue, 2))
        real = decode(captured[-1])
        n_forged = 20
        for i in range(n_forged):
            fake = Envelope(msg_type=real.msg_type, station_id=2,
                            sequence=real.sequence + 10**6 + i,
                            timestamp_ns=time.time_ns(), payload=real.payload,
                            destination_id=real.destination_id, type_hash=real.type_hash)
            forger.sendto(encode(fake, signer), ('127.0.0.1', rsu_port))
            forger.sendto(os.urandom(100), ('127.0.0.1', rsu_port))
            fake.sequence += 10**5
            forger.sendto(encode(fake), ('127.0.0.1', rsu_port))
        forger.close()

        # 3. Observe the lossy link: gaps, duplicates, latency.
        seen, latencies, ids, advisories, diag = [], [], set(), [], None
        for rec in h.records(8.0):
            if rec['probe'] == 'vehicle1_probe' and rec['type'] == 'V2XObjectList':
                latencies.append(rec['t'] - rec['stamp'])
                p = pedestrians(rec)
                assert len(p) <= 1, 'duplicate pedestrian tracks: %s' % p
                if p:
                    seen.append(rec['t'])
                    ids.add(p[0]['id'])
            elif rec['probe'] == 'vehicle1_probe':
                advisories.append(rec)
            elif rec['probe'] == 'rsu_probe':
                diag = rec
        h.check_alive()
        gaps = np.diff(seen)
        assert len(seen) > 30
        assert gaps.max() <= EXPIRY_S + 0.3, 'pedestrian lost for %.2f s' % gaps.max()
        assert len(ids) == 1, 'fused id changed: %s' % ids
        lat = np.percentile(latencies, [50, 95, 100])
        assert lat[2] < LATENCY_BOUND_S, lat
        assert advisories and all(a['station_id'] == 1 for a in advisories)
        values = diag['status'][0]['values']
        assert int(values['forged']) >= n_forged * 0.9  # all but the odd kernel-dropped one
        assert int(values['garbage']) >= n_forged * 0.9
        assert int(values['unsigned']) >= n_forged * 0.9
        assert int(values['replayed']) > 0  # the relays' duplicates
        assert int(values['accepted']) > 50
        print('first delivery %.2f s after start; latency p50 %.0f ms p95 %.0f ms max %.0f ms; '
              'max gap %.2f s; relay stats %s; rsu counters %s' % (
                  first_delivery, lat[0] * 1e3, lat[1] * 1e3, lat[2] * 1e3, gaps.max(),
                  [r.stats for r in relays],
                  {k: values[k] for k in ('accepted', 'forged', 'garbage', 'unsigned',
                                          'replayed', 'stale')}))
    finally:
        h.close()
        for r in relays:
            r.close()


def test_rsu_node_publishes_codec_lists_that_genpy_reads(tmp_path):
    """rsu_node's pre-serialised rsu/fused_objects (list_writer) and its compact downlink lists
    (compact_codec) are read by genpy subscribers and by genpy deserialize, with the expected
    content."""
    from v2x_perception.msg import V2XCompactObjectList
    from v2x_perception.link import compact_codec
    from v2x_perception.v2x.batch import ObjectBatch
    from v2x_perception.v2x.conversions import time_from_sec
    from v2x_perception.link.envelope import MsgType, SecurityPolicy
    from v2x_perception.link.transport import SecureLink, UdpEndpoint
    from v2x_perception.v2x.objects import EgoState

    keys = str(tmp_path / 'keys')
    for sid in (RSU_ID, 7):
        security.generate_station_key(keys, sid)
    h = Harness(str(tmp_path))
    vehicle = UdpEndpoint('127.0.0.1', 0)
    link = SecureLink(vehicle, 7, security.Signer.from_file(security.private_key_path(keys, 7)),
                      SecurityPolicy(security.TrustStore.load(keys), own_station_id=7))
    try:
        rsu_port = free_port(socket.SOCK_DGRAM)
        uri = h.master()
        h.node('rsu_node', 'rsu', uri, {
            'station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': rsu_port,
            'private_key': security.private_key_path(keys, RSU_ID), 'trust_store': keys})
        h.probe('fused_probe', uri, [('/rsu/fused_objects', 'V2XObjectList')])
        n = 3
        objects = ObjectBatch(
            station=np.full(n, 7), object_id=np.arange(n) + 40, stamp=np.zeros(n),
            cls=np.array([1, 2, 3]), cls_conf=np.full(n, 0.8),
            pos=np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0]]),
            pos_cov=np.eye(2)[None].repeat(n, 0) * 0.1, vel=np.zeros((n, 2)),
            vel_cov=np.eye(2)[None].repeat(n, 0) * 0.1, yaw=np.zeros(n), z=np.zeros(n),
            dims=np.ones((n, 3)), sensors=np.full(n, 4), existence=np.full(n, 0.9))
        ego = EgoState(position=(0.0, 0.0), yaw=math.pi / 2)
        rec, down = None, []
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and (rec is None or not down):
            now = time.time()
            objects.stamp[:] = now
            secs, nsecs = time_from_sec([now])
            head = compact_codec.encode_head(int(secs[0]), int(nsecs[0]), 'map', 7, 5, ego)
            link.send(MsgType.OBJECT_LIST_UP, compact_codec.encode_segments(
                head, compact_codec.object_records(objects), None, 60000),
                ('127.0.0.1', rsu_port), RSU_ID, int(compact_codec.MD5SUM[:8], 16))
            for r in h.records(0.3):
                if r['probe'] == 'fused_probe' and len(r['objects']) == n + 1:
                    rec = r
                break
            for envelopes, _ in link.poll(0.05):
                if envelopes[0].msg_type == MsgType.OBJECT_LIST_DOWN:
                    down.append([V2XCompactObjectList().deserialize(e.payload)
                                 for e in envelopes])
        h.check_alive()
        assert rec is not None, 'no rsu/fused_objects with the 3 objects and the ego state'
        srcs = sorted(s for o in rec['objects'] for s in o['src'])
        assert srcs == ['7:40', '7:41', '7:42', '7:ego'], srcs
        assert down, 'no downlink list reached the vehicle'
        msg = down[-1][0]
        assert msg.header.frame_id == 'base_link' and msg.station_id == RSU_ID
        # The vehicle faces +y: the object at (0, 5) is 5 m ahead; its own ego is excluded.
        ids = ['%d:%d' % st for st in zip(msg.source_station_ids, msg.source_object_ids)]
        assert [o.source_count for o in msg.objects] == [1, 1, 1]
        local = {(i,): (o.x, o.y) for i, o in zip(ids, msg.objects)}
        assert set(local) == {('7:40',), ('7:41',), ('7:42',)}, local
        assert np.allclose(local[('7:41',)], (5.0, 0.0), atol=0.1)
        assert np.allclose(local[('7:40',)], (0.0, -5.0), atol=0.1)
    finally:
        h.close()
        vehicle.close()

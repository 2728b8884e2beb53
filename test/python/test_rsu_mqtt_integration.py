"""Integration over MQTT (issue 22): the three-vehicle occlusion scene of test_rsu_integration
with every station on its own ROS master and the link through a real mosquitto broker (started
here on a free loopback port) instead of direct UDP.

Checks: the occluded vehicle 1 receives the pedestrian fused from vehicles 2 and 3 (one object,
both source ids); forged (untrusted key), replayed and garbage messages published straight into
the broker are rejected and counted by the RSU; a broker restart mid-run is reconnected by every
node (counted in the RSU's diagnostics), the pedestrian comes back at vehicle 1 and lists are lost
only while the broker was down.

Skipped with a message without the built workspace, mosquitto or python3-paho-mqtt. Every wait
is a condition with a deadline; about 40 s in total.
"""

import os
import shutil
import time

import pytest

from v2x_perception.link import mqtt, security
from v2x_perception.link.envelope import Envelope, decode, encode
from v2x_perception.testing.broker import Mosquitto, mosquitto_path
from v2x_perception.testing.multimaster import DEVEL_SETUP, Harness

paho = pytest.importorskip('paho.mqtt.client', reason='python3-paho-mqtt is not installed')
pytestmark = [
    pytest.mark.skipif(not os.path.exists(DEVEL_SETUP) or not shutil.which('rosmaster', path='/usr/bin'),
                       reason='needs the built workspace (make build) and rosmaster'),
    pytest.mark.skipif(mosquitto_path() is None, reason='mosquitto is not installed')]

RSU_ID = 1000
AREA = 'crossing'
STARTUP_S = 30.0
FIRST_DELIVERY_S = 20.0
#: After the broker is back: reconnect (paho retries after 1 s, 2 s, ...) and the next lists.
RECOVERY_S = 20.0


def pedestrians(rec):
    return [o for o in rec.get('objects', []) if o['cls'] == 1]


def link_params(keys, sid, port):
    return {'station_id': sid, 'transport': 'mqtt', 'broker_host': '127.0.0.1', 'broker_port': port,
            'areas': [AREA], 'private_key': security.private_key_path(keys, sid), 'trust_store': keys}


def values(diag):
    return diag['status'][0]['values']


def test_three_obus_one_rsu_over_the_broker(tmp_path):
    keys = str(tmp_path / 'keys')
    rogue = str(tmp_path / 'rogue')
    for sid in (RSU_ID, 1, 2, 3):
        security.generate_station_key(keys, sid)
    security.generate_station_key(rogue, 2)  # claims to be vehicle 2, key not trusted
    broker = Mosquitto(str(tmp_path / 'broker'))
    h = Harness(str(tmp_path))
    # A tap on vehicle 2's up topic (for a real list to replay and re-sign) and the intruder.
    tapped = []
    intruder = paho.Client()
    intruder.on_message = lambda c, u, m: tapped.append(bytes(m.payload))
    intruder.connect('127.0.0.1', broker.port)
    intruder.subscribe(mqtt.up_topic('v2x', AREA, 2))
    intruder.loop_start()
    try:
        rsu_master = h.master()
        params = link_params(keys, RSU_ID, broker.port)
        params.update(expiry_s=1.0, cycle_hz=10.0)
        h.node('rsu_node', 'rsu', rsu_master, params)
        h.probe('rsu_probe', rsu_master, [('/diagnostics', 'DiagnosticArray')])
        diag = next((rec for rec in h.records(STARTUP_S) if rec['probe'] == 'rsu_probe'), None)
        h.check_alive()
        assert diag is not None, 'no RSU diagnostics within %.0f s\n%s' % (STARTUP_S, h.log_tails())
        t0 = time.time()
        for k, sid in enumerate((1, 2, 3)):
            uri = h.master()
            params = link_params(keys, sid, broker.port)
            params.update(rsu_station_id=RSU_ID)
            h.node('obu_link_node', 'obu_link', uri, params)
            h.node('synthetic_obu', 'perception', uri, {'vehicle_index': k, 'station_id': sid,
                                                        'rate_hz': 10.0, 't0': t0})
            if sid == 1:
                h.probe('vehicle1_probe', uri, [('/rsu/objects', 'V2XObjectList')])

        def first_fused(timeout_s):
            got = None
            for rec in h.records(timeout_s):
                if rec['probe'] == 'rsu_probe':
                    nonlocal diag
                    diag = rec
                elif rec['probe'] == 'vehicle1_probe':
                    p = pedestrians(rec)
                    if p and len(p[0]['src']) == 2:
                        got = rec
                        break
            return got

        # 1. The occluded vehicle learns of the pedestrian, through the broker.
        first = first_fused(FIRST_DELIVERY_S)
        h.check_alive()
        assert first is not None, 'vehicle 1 never got the fused pedestrian; RSU %s\n%s\n%s' % (
            values(diag), h.log_tails(), broker.log_tail())
        ped, = pedestrians(first)
        assert sorted(ped['src']) == ['2:1', '3:1'], ped
        assert abs(ped['x'] - 30.0) < 1.0 and abs(ped['y'] + 3.0) < 1.0, ped

        # 2. Injected straight into the broker: a replay of a real list, the same re-signed with
        # an untrusted key, unsigned, garbage.
        assert tapped, 'the tap saw no list of vehicle 2'
        genuine = list(tapped[-10:])  # (the tap also hears what the intruder publishes next)
        intruder.unsubscribe(mqtt.up_topic('v2x', AREA, 2))
        real = decode(genuine[-1])
        signer = security.Signer.from_file(security.private_key_path(rogue, 2))
        up = mqtt.up_topic('v2x', AREA, 2)
        n = 10
        for i in range(n):
            fake = Envelope(msg_type=real.msg_type, station_id=2, sequence=real.sequence + 10**6 + i,
                            timestamp_ns=time.time_ns(), payload=real.payload,
                            destination_id=real.destination_id, type_hash=real.type_hash)
            intruder.publish(up, genuine[-1 - (i % len(genuine))])
            intruder.publish(up, encode(fake, signer))
            fake.sequence += 10**5
            intruder.publish(up, encode(fake))
            intruder.publish(up, os.urandom(100))

        def counted(rec):
            v = values(rec)
            return all(int(v.get(k, 0)) >= n for k in ('forged', 'unsigned', 'garbage', 'replayed'))

        for rec in h.records(15.0):
            if rec['probe'] == 'rsu_probe':
                diag = rec
                if counted(rec):
                    break
        h.check_alive()
        assert counted(diag), 'RSU counters %s\n%s' % (
            {k: v for k, v in values(diag).items() if k in ('accepted', 'forged', 'unsigned', 'garbage', 'replayed',
                                                             'stale', 'verify_budget', 'receive_errors')},
            h.log_tails(8))

        # 3. The broker goes away and comes back on the same port.
        before = int(values(diag)['broker_connects'])
        accepted_before = int(values(diag)['accepted'])
        broker.stop()
        down_since = time.monotonic()
        saw_down = False
        for rec in h.records(10.0):
            if rec['probe'] == 'rsu_probe':
                diag = rec
                if values(rec).get('broker_connected') == '0':
                    saw_down = True
                    break
        assert saw_down, 'the RSU never reported the broker gone: %s' % values(diag)
        assert diag['status'][0]['level'] >= 1 and 'broker' in diag['status'][0]['message'], diag
        time.sleep(max(0.0, 2.0 - (time.monotonic() - down_since)))
        broker.start()
        again = first_fused(RECOVERY_S)
        h.check_alive()
        assert again is not None, 'no fused pedestrian at vehicle 1 after the broker restart\n%s' % (
            h.log_tails())
        diag = next((rec for rec in h.records(10.0) if rec['probe'] == 'rsu_probe' and
                     int(values(rec)['broker_connects']) > before and
                     int(values(rec)['accepted']) > accepted_before), diag)
        v = values(diag)
        assert int(v['broker_connects']) == before + 1 and v['broker_connected'] == '1', v
        assert int(v['broker_disconnects']) >= 1, v
        h.check_alive()  # no node ended with the broker
        print('rsu counters %s' % {k: v[k] for k in ('accepted', 'forged', 'garbage', 'unsigned', 'replayed',
                                                     'broker_connects', 'broker_disconnects')})
    finally:
        intruder.loop_stop()
        h.close()
        broker.close()


def test_two_rsus_by_tiles_fuse_a_pedestrian_on_their_border_once_per_vehicle(tmp_path):
    """Tiles of 100 m with the border x = 0 through the pedestrian at (0, -5): RSU A owns x < 0
    (vehicle 1's home), RSU B x >= 0 (vehicles 2 and 3). Vehicles 2 and 3 send to both tiles (within
    share_radius_m), so RSU A fuses the pedestrian from both for vehicle 1; each vehicle gets its
    lists from its home RSU alone, and the pedestrian once in each of them, although the noisy
    estimates fall on both sides of the border."""
    rsu_a, rsu_b = 1000, 1001
    keys = str(tmp_path / 'keys')
    for sid in (rsu_a, rsu_b, 1, 2, 3):
        security.generate_station_key(keys, sid)
    broker = Mosquitto(str(tmp_path / 'broker'))
    h = Harness(str(tmp_path))
    tiles = {'tile_size_m': 100.0, 'tile_origin_m': [0.0, -50.0], 'share_radius_m': 100.0}
    try:
        diags = {}
        for sid, tile in ((rsu_a, 'x-1y0'), (rsu_b, 'x0y0')):
            uri = h.master()
            params = link_params(keys, sid, broker.port)
            params.update(tiles, areas=[tile], expiry_s=1.0, cycle_hz=10.0)
            h.node('rsu_node', 'rsu', uri, params)
            h.probe('rsu%d' % sid, uri, [('/diagnostics', 'DiagnosticArray')])
        for rec in h.records(STARTUP_S):
            if rec['probe'].startswith('rsu'):
                diags[rec['probe']] = rec
            if len(diags) == 2:
                break
        h.check_alive()
        assert len(diags) == 2, 'RSU diagnostics %s within %.0f s\n%s' % (sorted(diags), STARTUP_S, h.log_tails())
        t0 = time.time()
        for k, sid in enumerate((1, 2, 3)):
            uri = h.master()
            params = link_params(keys, sid, broker.port)
            params.update(tiles, rsu_station_id=0)  # any trusted RSU (the home tile's)
            h.node('obu_link_node', 'obu_link', uri, params)
            h.node('synthetic_obu', 'perception', uri, {'vehicle_index': k, 'station_id': sid,
                                                        'rate_hz': 10.0, 't0': t0})
            if sid in (1, 2):
                h.probe('vehicle%d' % sid, uri, [('/rsu/objects', 'V2XObjectList')])
        senders = {1: set(), 2: set()}
        fused_for_1 = 0
        deadline = time.monotonic() + FIRST_DELIVERY_S + 10.0
        for rec in h.records(FIRST_DELIVERY_S + 10.0):
            if rec['probe'].startswith('rsu'):
                diags[rec['probe']] = rec
                continue
            if not rec['probe'].startswith('vehicle'):
                continue
            v = int(rec['probe'][len('vehicle'):])
            senders[v].add(rec['station_id'])
            p = pedestrians(rec)
            assert len(p) <= 1, 'the pedestrian twice in one list of vehicle %d: %s' % (v, p)
            if v == 1 and p and sorted(p[0]['src']) == ['2:1', '3:1']:
                fused_for_1 += 1
            if fused_for_1 >= 20 and senders[2] and time.monotonic() > deadline - 20.0:
                break
        h.check_alive()
        assert fused_for_1 >= 20, 'vehicle 1 got the fused pedestrian %d times; senders %s; RSUs %s\n%s' % (
            fused_for_1, senders, {k: values(d) for k, d in diags.items()}, h.log_tails())
        # Each vehicle hears its home RSU only: one list per cycle, the pedestrian once.
        assert senders == {1: {rsu_a}, 2: {rsu_b}}, senders
        a, b = values(diags['rsu%d' % rsu_a]), values(diags['rsu%d' % rsu_b])
        assert a['stations'].split() == ['1', '2', '3'], a  # A fuses the lists of all three
        assert int(a['not_home_lists']) > 0 and int(b['not_home_lists']) > 0, (a, b)
    finally:
        h.close()
        broker.close()

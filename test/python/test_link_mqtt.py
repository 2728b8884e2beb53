"""The link over MQTT (issue 22), without ROS: the signed envelopes through a real mosquitto
broker on a free loopback port. Topic addressing and replies, segmentation, forged, replayed
and garbage messages injected straight into the broker, a broker restart (reconnected, counted,
only what was sent while it was down lost), and the RSU's link process on the broker.

Skipped with a message where mosquitto or python3-paho-mqtt is not installed.
"""

import os
import time

import pytest

from v2x_perception.link import mqtt, security
from v2x_perception.link.envelope import Envelope, MsgType, Reason, SecurityPolicy, decode, encode
from v2x_perception.link.transport import SecureLink, format_address
from v2x_perception.testing.broker import Mosquitto, mosquitto_path
from v2x_perception.testing.wait import wait_for

paho = pytest.importorskip('paho.mqtt.client', reason='python3-paho-mqtt is not installed')
pytestmark = pytest.mark.skipif(mosquitto_path() is None, reason='mosquitto is not installed')

RSU, CAR = 1000, 7
PREFIX, AREA = 'v2x', 'a0'


def wait(condition, timeout_s=10.0, what='condition'):
    assert wait_for(condition, timeout_s), '%s not met within %.0f s' % (what, timeout_s)


@pytest.fixture
def keys(tmp_path):
    d = str(tmp_path / 'keys')
    for sid in (RSU, CAR):
        security.generate_station_key(d, sid)
    return d


@pytest.fixture
def broker(tmp_path):
    b = Mosquitto(str(tmp_path / 'broker'))
    yield b
    b.close()


def station(keys, sid, broker, subscriptions, max_bytes=65000):
    store = security.TrustStore.load(keys)
    # (Started a second ago: what is stamped in its first max_future_s is not 'before_start'.)
    policy = SecurityPolicy(store, own_station_id=sid, require_signature=True,
                            started_ns=time.time_ns() - 10**9)
    endpoint = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=broker.port), subscriptions, max_bytes)
    signer = security.Signer.from_file(security.private_key_path(keys, sid))
    wait(lambda: endpoint.ready, what='connected to the broker and subscribed')
    return SecureLink(endpoint, sid, signer, policy, max_bytes), policy


def receive(link, n=1, timeout_s=10.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < deadline:
        got += link.poll(0.1)
    return got


def test_topics_and_reply_addresses():
    assert mqtt.up_topic('v2x', 'x3y5', 7) == 'v2x/x3y5/up/7'
    assert mqtt.reply_address('v2x/x3y5/up/7') == ('mqtt', 'v2x/x3y5/down/7')
    assert mqtt.reply_address('city/v2x/a/down/12') == ('mqtt', 'city/v2x/a/up/12')
    assert mqtt.reply_address('v2x/a/sideways/7') is None
    assert format_address(('mqtt', 'v2x/a/up/7')) == 'mqtt:v2x/a/up/7'
    assert format_address(('127.0.0.1', 47000)) == '127.0.0.1:47000'
    with pytest.raises(ValueError):
        mqtt.BrokerConfig(port=0)
    with pytest.raises(ValueError):
        mqtt.BrokerConfig(tls_cert_file='/etc/hostname')  # a certificate without its key


def test_a_signed_list_up_and_the_reply_down(keys, broker):
    rsu, rsu_policy = station(keys, RSU, broker, [mqtt.up_topic(PREFIX, AREA, '+')])
    car, car_policy = station(keys, CAR, broker, [mqtt.down_topic(PREFIX, AREA, CAR)])
    try:
        up = mqtt.address(mqtt.up_topic(PREFIX, AREA, CAR))
        # Three segments of one list: reassembled at the RSU as on UDP.
        assert car.send(MsgType.OBJECT_LIST_UP, [b'a' * 100, b'b' * 100, b'c' * 100], up, RSU)
        (segments, addr), = receive(rsu)
        assert [s.payload for s in segments] == [b'a' * 100, b'b' * 100, b'c' * 100]
        assert segments[0].station_id == CAR
        assert addr == ('mqtt', 'v2x/a0/down/%d' % CAR)  # the reply address
        assert rsu.send(MsgType.OBJECT_LIST_DOWN, [b'fused'], addr, CAR)
        (segments, _), = receive(car)
        assert segments[0].payload == b'fused' and segments[0].station_id == RSU
        assert rsu_policy.snapshot()[Reason.ACCEPTED.value] == 3
        assert car_policy.snapshot()[Reason.ACCEPTED.value] == 1
        assert rsu.endpoint.snapshot()['broker_connected'] == 1
    finally:
        rsu.endpoint.close()
        car.endpoint.close()


def test_forged_replayed_and_garbage_messages_in_the_broker_are_rejected(keys, broker, tmp_path):
    rsu, policy = station(keys, RSU, broker, [mqtt.up_topic(PREFIX, AREA, '+')])
    car, _ = station(keys, CAR, broker, [])
    rogue_dir = str(tmp_path / 'rogue')
    security.generate_station_key(rogue_dir, CAR)  # claims to be the car, key not trusted
    rogue = security.Signer.from_file(security.private_key_path(rogue_dir, CAR))
    # Someone with access to the broker: publishes straight to the car's up topic.
    intruder = paho.Client()
    intruder.connect('127.0.0.1', broker.port)
    intruder.loop_start()
    try:
        up = mqtt.up_topic(PREFIX, AREA, CAR)
        assert car.send(MsgType.OBJECT_LIST_UP, [b'genuine'], mqtt.address(up), RSU)
        (segments, _), = receive(rsu)
        genuine = segments[0]
        # Its exact bytes again (a replay), re-signed with an untrusted key, unsigned, garbage.
        signed = encode(Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=CAR, sequence=genuine.sequence,
                                 timestamp_ns=genuine.timestamp_ns, payload=b'genuine', destination_id=RSU),
                        security.Signer.from_file(security.private_key_path(keys, CAR)))
        fresh = Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=CAR, sequence=genuine.sequence + 10,
                         timestamp_ns=time.time_ns(), payload=b'forged', destination_id=RSU)
        for data in (signed, encode(fresh, rogue), encode(fresh), os.urandom(80)):
            intruder.publish(up, data, qos=0)
        rejects = []
        deadline = time.monotonic() + 10.0
        while len(rejects) < 4 and time.monotonic() < deadline:
            assert rsu.poll(0.1, lambda r, d, a: rejects.append(r)) == []  # nothing accepted
        assert len(rejects) == 4, rejects
        counts = policy.snapshot()
        assert counts[Reason.REPLAYED.value] == 1
        assert counts[Reason.FORGED.value] == 1
        assert counts[Reason.UNSIGNED.value] == 1
        assert counts[Reason.GARBAGE.value] == 1
        assert counts[Reason.ACCEPTED.value] == 1
    finally:
        intruder.loop_stop()
        intruder.disconnect()
        rsu.endpoint.close()
        car.endpoint.close()


def test_a_broker_restart_is_reconnected_and_loses_only_what_was_sent_meanwhile(keys, broker):
    rsu, policy = station(keys, RSU, broker, [mqtt.up_topic(PREFIX, AREA, '+')])
    car, _ = station(keys, CAR, broker, [])
    up = mqtt.address(mqtt.up_topic(PREFIX, AREA, CAR))
    try:
        assert car.send(MsgType.OBJECT_LIST_UP, [b'before'], up, RSU)
        assert [s[0].payload for s, _ in receive(rsu)] == [b'before']
        broker.stop()
        wait(lambda: not car.endpoint.connected and not rsu.endpoint.connected, what='disconnect seen')
        assert not car.send(MsgType.OBJECT_LIST_UP, [b'while down'], up, RSU)  # lost, counted
        assert car.endpoint.snapshot()['broker_unsent'] >= 1
        broker.start()
        wait(lambda: car.endpoint.ready and rsu.endpoint.ready, timeout_s=40.0,
             what='both reconnected')
        # Subscribed again on reconnect: the next list arrives (retried until the RSU's
        # subscription is in place at the broker).
        got = []
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline:
            car.send(MsgType.OBJECT_LIST_UP, [b'after'], up, RSU)
            got = receive(rsu, timeout_s=0.5)
        assert got and got[0][0][0].payload == b'after'
        for ep in (car.endpoint, rsu.endpoint):
            c = ep.snapshot()
            assert c['broker_connects'] == 2 and c['broker_disconnects'] == 1, c
        assert policy.snapshot()[Reason.REPLAYED.value] == 0
    finally:
        rsu.endpoint.close()
        car.endpoint.close()


def test_a_broker_that_is_not_up_yet_is_connected_to_once_it_is(tmp_path):
    from v2x_perception.testing.multimaster import free_port

    port = free_port()
    endpoint = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=port), [mqtt.up_topic(PREFIX, AREA, '+')], 1000)
    b = None
    try:
        time.sleep(0.3)
        assert not endpoint.connected and endpoint.recv(0.1) is None
        assert not endpoint.send(b'x', mqtt.address(mqtt.up_topic(PREFIX, AREA, CAR)))
        b = Mosquitto(str(tmp_path / 'broker'), port=port)
        wait(lambda: endpoint.ready, timeout_s=40.0, what='connected once the broker is up')
        assert endpoint.snapshot()['broker_connects'] == 1
    finally:
        endpoint.close()
        if b is not None:
            b.close()


def test_a_broker_with_passwords_takes_the_right_credentials_only(tmp_path):
    import subprocess

    passwords = str(tmp_path / 'passwd')
    subprocess.run(['mosquitto_passwd', '-c', '-b', passwords, 'rsu', 's3cret'], check=True)
    b = Mosquitto(str(tmp_path / 'broker'), password_file=passwords)
    good, bad = tmp_path / 'good', tmp_path / 'bad'
    good.write_text('s3cret\n')
    bad.write_text('guess\n')
    endpoints = []
    try:
        right = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port, username='rsu', password_file=str(good)), [], 1000)
        wrong = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port, username='rsu', password_file=str(bad)), [], 1000)
        anonymous = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port), [], 1000)
        endpoints = [right, wrong, anonymous]
        wait(lambda: right.ready, what='the right password accepted')
        wait(lambda: 'refused' in wrong.last_error and 'refused' in anonymous.last_error,
             what='the wrong password and no password refused')
        assert not wrong.connected and not anonymous.connected
        assert not anonymous.send(b'x', mqtt.address('v2x/a/up/1'))  # nothing goes out unconnected
    finally:
        for e in endpoints:
            e.close()
        b.close()


def test_tls_to_the_broker_with_its_ca(keys, tmp_path):
    from v2x_perception.testing.broker import self_signed_tls

    ca, cert, key = self_signed_tls(str(tmp_path / 'tls'))
    b = Mosquitto(str(tmp_path / 'broker'), tls=(ca, cert, key))
    endpoints = []
    try:
        rsu = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port, tls_ca_file=ca), [mqtt.up_topic(PREFIX, AREA, '+')],
                                1000)
        plain = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port), [], 1000)  # no TLS: no connection
        car = mqtt.MqttEndpoint(mqtt.BrokerConfig(port=b.port, tls_ca_file=ca), [], 1000)
        endpoints = [rsu, plain, car]
        wait(lambda: rsu.ready and car.ready, what='TLS connections')
        assert car.send(b'over tls', mqtt.address(mqtt.up_topic(PREFIX, AREA, CAR)))
        got = rsu.recv(10.0)
        assert got is not None and got[0] == b'over tls'
        assert not plain.connected
    finally:
        for e in endpoints:
            e.close()
        b.close()


def test_the_rsu_link_process_on_the_broker(keys, broker):
    from v2x_perception.link.link_process import LinkProcess

    store_policy = dict(own_station_id=RSU, require_signature=True)
    process = LinkProcess(None, keys, store_policy, 65000, {}, RSU,
                          security.private_key_path(keys, RSU),
                          mqtt={'broker': {'host': '127.0.0.1', 'port': broker.port},
                                'subscriptions': [mqtt.up_topic(PREFIX, AREA, '+')]})
    car, _ = station(keys, CAR, broker, [mqtt.down_topic(PREFIX, AREA, CAR)])
    try:
        up = mqtt.address(mqtt.up_topic(PREFIX, AREA, CAR))
        items = []

        def received():
            car.send(MsgType.ADVISORY, [b'hello'], up, RSU)
            for answer in process.collect():
                items.extend(answer[0])
                counters = answer[2]
            return items and counters.get('broker_connected') == 1

        wait(received, timeout_s=20.0, what='the child received a message')
        envelopes, addr, parsed = items[0]
        assert envelopes[0].station_id == CAR and addr == ('mqtt', 'v2x/a0/down/%d' % CAR)
        # The child signs and sends to the reply address.
        assert process.send(MsgType.ADVISORY, [b'advice'], addr, CAR)
        (segments, _), = receive(car)
        assert segments[0].payload == b'advice' and segments[0].station_id == RSU
    finally:
        process.close()
        car.endpoint.close()


def test_tiles_home_and_share_radius():
    from v2x_perception.link.tiles import TileGrid

    g = TileGrid(100.0, 0.0, -50.0)
    assert g.tile_of(-30.0, -2.0) == 'x-1y0' and g.tile_of(0.0, -5.0) == 'x0y0'
    assert g.tile_of(-1e-9, 49.999) == 'x-1y0' and g.tile_of(0.0, 50.0) == 'x0y1'
    assert g.tiles_within(25.0, 2.0, 10.0) == ['x0y0']
    assert g.tiles_within(25.0, 2.0, 25.5) == ['x0y0', 'x-1y0']  # the home tile first
    near = g.tiles_within(95.0, 45.0, 10.0)
    assert near[0] == 'x0y0' and sorted(near[1:]) == ['x0y1', 'x1y0', 'x1y1']
    # The corner tile only where the circle reaches it (not the square around the circle).
    assert 'x1y1' not in g.tiles_within(93.0, 43.0, 9.0)
    with pytest.raises(ValueError):
        g.tile_of(float('nan'), 0.0)
    with pytest.raises(ValueError):
        TileGrid(0.0)


def test_the_link_parameters_of_the_broker_and_tiles_are_checked():
    from v2x_perception.link.ros_link import LinkConfig

    for bad in ({'transport': 'tcp'}, {'transport': 'mqtt', 'areas': ['a/b']}, {'transport': 'mqtt', 'areas': []},
                {'transport': 'mqtt', 'topic_prefix': 'v2x/#'}, {'tile_size_m': 100.0},  # tiles need mqtt
                {'transport': 'mqtt', 'tile_size_m': 100.0, 'share_radius_m': 1e6},
                {'transport': 'mqtt', 'tile_size_m': 100.0, 'tile_origin_m': [0.0]},
                {'transport': 'mqtt', 'broker_port': 0}, {'transport': 'mqtt', 'broker_password_file': '/no/such'}):
        with pytest.raises(ValueError):
            LinkConfig(station_id=1, **bad)
    cfg = LinkConfig(station_id=7, transport='mqtt', topic_prefix='city/v2x', areas=['x0y0'], tile_size_m=100.0)
    assert cfg.tiles().tile_of(50.0, 50.0) == 'x0y0'
    assert cfg.subscriptions('rsu') == ['city/v2x/x0y0/up/+']
    assert cfg.subscriptions('obu', ['x1y0']) == ['city/v2x/x1y0/down/7']

"""The RSU's receiver child process on real UDP sockets (127.0.0.1): what it hands over equals
what the senders sent, in order per station, with every rejection counted; a dead child is
restarted and the link goes on."""

import time

import numpy as np
import pytest

from v2x_perception.rsu import compact_codec, security
from v2x_perception.rsu.batch import ObjectBatch
from v2x_perception.rsu.envelope import Envelope, MsgType, SecurityPolicy, encode
from v2x_perception.rsu.receiver_process import ReceiverProcess
from v2x_perception.rsu.transport import SecureLink, UdpEndpoint
from v2x_perception.v2x.objects import EgoState

RSU = 1000
LIST_HASH = int(compact_codec.MD5SUM[:8], 16)


@pytest.fixture()
def keys(tmp_path):
    trusted, rogue = str(tmp_path / 'trusted'), str(tmp_path / 'rogue')
    for sid in (1, 2, RSU):
        security.generate_station_key(trusted, sid)
    security.generate_station_key(rogue, 2)  # a different key claiming to be station 2
    return trusted, rogue


def obu(directory, sid):
    return SecureLink(UdpEndpoint('127.0.0.1', 0), sid, security.Signer.from_file(
        security.private_key_path(directory, sid)), SecurityPolicy(security.TrustStore()))


def batch(n, sid, seed):
    rng = np.random.default_rng(seed)
    return ObjectBatch(
        station=np.full(n, sid), object_id=np.arange(n), stamp=np.full(n, 1.7e9),
        cls=rng.integers(0, 4, n), cls_conf=rng.uniform(0, 1, n), pos=rng.normal(0, 50, (n, 2)),
        pos_cov=np.eye(2)[None].repeat(n, 0) * 0.3, vel=rng.normal(0, 2, (n, 2)),
        vel_cov=np.eye(2)[None].repeat(n, 0) * 0.1, yaw=rng.uniform(-3, 3, n),
        z=np.zeros(n), dims=np.ones((n, 3)), sensors=np.full(n, 1), existence=np.full(n, 0.9))


def send_list(link, to, objects, secs, limit=None):
    head = compact_codec.encode_head(secs, 0, 'map', link.station_id, 5,
                                     EgoState(position=(float(secs), 0.0)))
    payloads = compact_codec.encode_segments(head, compact_codec.object_records(objects), None,
                                             limit or link.max_payload_bytes)
    link.send(MsgType.OBJECT_LIST_UP, payloads, to, RSU, LIST_HASH)


def collect_until(receiver, done, timeout_s=30.0):
    """Collect (as the RSU does every cycle) until ``done(items, counters)``."""
    items, columns, counters = [], [], {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for got, cols, counters, _ in receiver.collect():
            items += got
            columns.append(cols)
        if done(items, counters):
            break
        time.sleep(0.02)
    return items, {k: np.concatenate([c[k] for c in columns]) for k in columns[0]}, counters


def test_lists_handed_over_in_order_and_rejections_counted(keys):
    endpoint = UdpEndpoint('127.0.0.1', 0)
    to = endpoint.address
    receiver = ReceiverProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                               {MsgType.OBJECT_LIST_UP: LIST_HASH})
    a, b, forger = obu(keys[0], 1), obu(keys[0], 2), obu(keys[1], 2)
    try:
        sent = {1: [], 2: []}
        for k in range(3):
            objects = batch(150 + k, 1, k)
            send_list(a, to, objects, 100 + k, limit=9000)  # segmented
            sent[1].append(objects)
            objects = batch(5, 2, 10 + k)
            send_list(b, to, objects, 200 + k)
            sent[2].append(objects)
        send_list(forger, to, batch(3, 2, 99), 999)
        b.send(MsgType.OBJECT_LIST_UP, [b'not a list'], to, RSU,
               LIST_HASH)
        b.send(MsgType.ADVISORY, [b'advice'], to, RSU, 0)
        def newest_seen(items, c):
            stamps = {p.head[0] for _, _, p in items if p is not None}
            return {102, 202} <= stamps and c.get('forged') and c.get('bad_payload') and \
                any(p is None for _, _, p in items)

        items, columns, counters = collect_until(receiver, newest_seen)
        lists = [(e, p) for e, _, p in items if p is not None]
        assert counters['forged'] == 1 and counters['bad_payload'] == 1
        assert counters['accepted'] >= 3 * 3 + 3 + 2
        # Every list handed over or superseded by a newer one of its station, none twice.
        assert len(lists) + counters['superseded_lists'] == 6
        other = [e for e, _, p in items if p is None]
        assert len(other) == 1 and other[0][0].msg_type == MsgType.ADVISORY
        assert other[0][0].payload == b'advice'
        decoded = compact_codec.decode_columns([p for _, p in lists], columns,
                                               [e[0].station_id for e, _ in lists])
        for sid, base in ((1, 100), (2, 200)):
            got = [d for (e, _), d in zip(lists, decoded) if e[0].station_id == sid]
            k = [int(d.ego.position[0]) - base for d in got]
            assert k == sorted(set(k)) and k[-1] == 2, k  # in order, ending with the newest
            for d, i in zip(got, k):
                want = sent[sid][i]
                np.testing.assert_array_equal(d.objects.pos, want.pos)
                np.testing.assert_array_equal(d.objects.object_id, want.object_id)
                assert d.objects.station.tolist() == [sid] * len(want)
        # Nothing twice: the next answer is empty.
        assert [a[0] for a in receiver.collect()] == [[]]
        # Asked ahead (as the RSU does at the end of a cycle): collect() then returns two
        # answers, and across answers every list comes exactly once.
        send_list(b, to, batch(2, 2, 51), 400)
        receiver.request()
        send_list(a, to, batch(4, 1, 52), 301)
        answers = receiver.collect()
        assert len(answers) == 2
        counts = [p.count for answer in answers for _, _, p in answer[0]]
        deadline = time.monotonic() + 30.0
        while len(counts) < 2 and time.monotonic() < deadline:
            counts += [p.count for answer in receiver.collect() for _, _, p in answer[0]]
        assert sorted(counts) == [2, 4]
    finally:
        receiver.close()
        for link in (a, b, forger):
            link.endpoint.close()
        endpoint.close()


def test_dead_child_is_restarted(keys):
    endpoint = UdpEndpoint('127.0.0.1', 0)
    to = endpoint.address
    receiver = ReceiverProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                               {MsgType.OBJECT_LIST_UP: LIST_HASH})
    a = obu(keys[0], 1)
    try:
        receiver.proc.kill()
        receiver.proc.wait()
        with pytest.raises(RuntimeError, match='restarting'):
            receiver.collect()
        with pytest.raises(RuntimeError, match='down'):  # not respawned at once
            receiver.collect()
        assert receiver.restarts == 0
        deadline = time.monotonic() + 30.0
        while receiver.restarts == 0 and time.monotonic() < deadline:
            try:
                receiver.collect()
            except RuntimeError:
                time.sleep(0.05)
        assert receiver.restarts == 1
        send_list(a, to, batch(4, 1, 0), 7)
        items, _, counters = collect_until(receiver, lambda items, c: len(items) >= 1)
        assert len(items) == 1 and items[0][2].count == 4
        # Garbage on the socket is counted by the new child, it keeps running.
        UdpEndpoint('127.0.0.1', 0).send(b'\x00' * 40, endpoint.address)
        encoded = encode(Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=1, sequence=1,
                                  timestamp_ns=time.time_ns(), payload=b''))
        UdpEndpoint('127.0.0.1', 0).send(encoded, endpoint.address)
        _, _, counters = collect_until(receiver, lambda items, c: c.get('garbage') and
                                       c.get('unsigned'))
        assert counters['garbage'] == 1 and counters['unsigned'] == 1
        assert receiver.proc.poll() is None
        # Closed (node shutdown): no restart any more.
        receiver.close()
        receiver.request()
        with pytest.raises(RuntimeError, match='closed'):
            receiver.collect()
        assert receiver.restarts == 1 and receiver.proc.poll() is not None
    finally:
        receiver.close()
        a.endpoint.close()
        endpoint.close()


def test_asked_ahead_and_again_gives_two_answers_each_time(keys):
    """The RSU's pattern: request() at the end of a cycle, collect() at the start of the next;
    both answers can be in the pipe at once."""
    endpoint = UdpEndpoint('127.0.0.1', 0)
    receiver = ReceiverProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                               {MsgType.OBJECT_LIST_UP: LIST_HASH})
    try:
        for _ in range(20):
            receiver.request()
            assert len(receiver.collect(timeout_s=10.0)) == 2
        assert receiver.restarts == 0
    finally:
        receiver.close()
        endpoint.close()

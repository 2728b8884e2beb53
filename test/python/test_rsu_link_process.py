"""The RSU's link child process on real UDP sockets (127.0.0.1): what it hands over equals
what the senders sent, in order per station, with every rejection counted; what it is handed it
signs and sends in order, under one sequence counter; a dead or hung child is restarted and the
link goes on."""

import signal
import threading
import time

import numpy as np
import pytest

from v2x_perception.link import compact_codec, link_process, security
from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.link.envelope import Envelope, MsgType, SecurityPolicy, decode, encode
from v2x_perception.link.link_process import LinkProcess
from v2x_perception.link.transport import SecureLink, UdpEndpoint
from v2x_perception.testing.wait import collect_until_restarted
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


def wait_open(process, timeout_s=30.0):
    """Wait until the child accepts what is stamped now: it rejects the first max_future_s
    after its spawn as before_start (replays of what its predecessor accepted)."""
    deadline = time.monotonic() + timeout_s
    while time.time_ns() <= process.accepts_from_ns and time.monotonic() < deadline:
        time.sleep(0.01)
    assert time.time_ns() > process.accepts_from_ns
    return process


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


def wait_for_restart(process, timeout_s=30.0):
    """Collect (as the RSU does every cycle) until the child has been restarted once."""
    assert collect_until_restarted(process, timeout_s)
    wait_open(process)


def test_lists_handed_over_in_order_and_rejections_counted(keys):
    endpoint = UdpEndpoint('127.0.0.1', 0)
    to = endpoint.address
    receiver = wait_open(LinkProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                                     {MsgType.OBJECT_LIST_UP: LIST_HASH}))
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
    receiver = wait_open(LinkProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                                     {MsgType.OBJECT_LIST_UP: LIST_HASH}))
    a = obu(keys[0], 1)
    try:
        receiver.proc.kill()
        receiver.proc.wait()
        with pytest.raises(RuntimeError, match='restarting'):
            receiver.collect()
        with pytest.raises(RuntimeError, match='down'):  # not respawned at once
            receiver.collect()
        assert receiver.restarts == 0
        wait_for_restart(receiver)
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
    receiver = wait_open(LinkProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                                     {MsgType.OBJECT_LIST_UP: LIST_HASH}))
    try:
        for _ in range(20):
            receiver.request()
            assert len(receiver.collect(timeout_s=10.0)) == 2
        assert receiver.restarts == 0
    finally:
        receiver.close()
        endpoint.close()


def test_arrival_request_is_answered_by_the_first_list_or_by_the_next_request(keys):
    """The RSU's cycle on arrival: request_arrival() is answered as soon as a list arrives
    (not before: nothing is ready while the socket is silent), with the list; a collect()
    that comes first answers it (empty) and itself."""
    endpoint = UdpEndpoint('127.0.0.1', 0)
    receiver = wait_open(LinkProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                                     {MsgType.OBJECT_LIST_UP: LIST_HASH}))
    sender = obu(keys[0], 1)
    try:
        receiver.request_arrival()
        assert not receiver.answer_ready(0.3)  # silence: no answer
        answers = receiver.collect(timeout_s=10.0)
        assert [len(a[0]) for a in answers] == [0, 0]
        receiver.request_arrival()
        send_list(sender, endpoint.address, batch(3, 1, 0), 1)
        assert receiver.answer_ready(10.0)
        answers = receiver.collect(timeout_s=10.0)
        assert len(answers) == 2 and len(answers[0][0]) == 1 and not answers[1][0]
        assert answers[0][0][0][0][0].station_id == 1
        # Sent before the request (held by then, or arriving after): answered with it.
        send_list(sender, endpoint.address, batch(2, 1, 1), 2)
        receiver.request_arrival()
        assert receiver.answer_ready(10.0)
        got = [item for a in receiver.collect(timeout_s=10.0) for item in a[0]]
        assert len(got) == 1 and receiver.restarts == 0
    finally:
        receiver.close()
        endpoint.close()
        sender.endpoint.close()


def receive_all(link, count, timeout_s=30.0):
    """Envelopes received by ``link`` until ``count`` messages are complete."""
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        got += [envelopes for envelopes, _ in link.poll(0.1)]
    return got


def rsu_link(keys):
    """The RSU's bound socket and a link process that signs with the RSU's key."""
    endpoint = UdpEndpoint('127.0.0.1', 0)
    return endpoint, wait_open(LinkProcess(endpoint, keys[0], {'own_station_id': RSU}, 65000,
                                           {MsgType.OBJECT_LIST_UP: LIST_HASH}, station_id=RSU,
                                           private_key=security.private_key_path(keys[0], RSU)))


def vehicle(keys, sid):
    """A vehicle's side of the link, trusting the RSU."""
    # Started a minute ago: what the RSU sends from now on is not before_start.
    return SecureLink(UdpEndpoint('127.0.0.1', 0), sid, None,
                      SecurityPolicy(security.TrustStore.load(keys[0]), own_station_id=sid,
                                     started_ns=time.time_ns() - 60 * 10**9))


def test_sends_are_signed_by_the_child_in_order(keys):
    endpoint, process = rsu_link(keys)
    vehicles = [vehicle(keys, sid) for sid in (1, 2)]
    try:
        to = [v.endpoint.address for v in vehicles]
        for k in range(5):  # two segments each, then an advisory
            assert process.send(MsgType.OBJECT_LIST_DOWN, [b'list %d a' % k, b'list %d b' % k],
                                to[0], 1, LIST_HASH)
            assert process.send(MsgType.ADVISORY, [b'advice %d' % k], to[0], 1, 7)
        assert process.broadcast(MsgType.SIGNAL_STATE, b'signal', to, 9)
        first = receive_all(vehicles[0], 11)
        second = receive_all(vehicles[1], 1)
        # Accepted by the vehicles' policies: signed with the RSU's trusted key.
        assert [[e.payload for e in m] for m in first] == [
            p for k in range(5) for p in ([b'list %d a' % k, b'list %d b' % k],
                                          [b'advice %d' % k])] + [[b'signal']]
        assert all(e.station_id == RSU for m in first for e in m)
        sequences = [e.sequence for m in first for e in m]
        assert sequences == sorted(set(sequences))  # one counter, in the order handed over
        assert [m[0].payload for m in second] == [b'signal']
        assert second[0][0].sequence == first[-1][0].sequence  # one datagram for both
        assert first[0][0].destination_id == 1 and first[-1][0].destination_id == 0
        # A bad job (no segments) is counted and reported; the child goes on sending.
        assert process.send(MsgType.ADVISORY, [], to[0], 1, 7)
        assert process.send(MsgType.ADVISORY, [b'after'], to[0], 1, 7)
        assert [m[0].payload for m in receive_all(vehicles[0], 1)] == [b'after']
        (_, _, counters, rejects), = process.collect()
        assert counters['sent_datagrams'] == 5 * 3 + 2 + 1 and counters['sent_bytes'] > 0
        assert counters['send_failures'] == 1 and counters['send_errors'] == 0
        assert [r[0] for r in rejects] == ['send_failure'] and 'segments' in rejects[0][1]
        # Down (killed, found by the next collect): sends fail at once instead of blocking.
        process.proc.kill()
        process.proc.wait()
        with pytest.raises(RuntimeError, match='restarting'):
            process.collect()
        assert not process.send(MsgType.ADVISORY, [b'lost'], to[0], 1, 7)
        assert not process.broadcast(MsgType.SIGNAL_STATE, b'lost', to, 9)
    finally:
        process.close()
        for v in vehicles:
            v.endpoint.close()
        endpoint.close()
    assert not process.send(MsgType.ADVISORY, [b'closed'], to[0], 1, 7)


def test_sends_survive_a_restart(keys):
    """A restarted child counts its sequence from the clock again: above every number the old
    child used, so the vehicles do not take its datagrams for replays."""
    endpoint, process = rsu_link(keys)
    obu_side = vehicle(keys, 1)
    try:
        to = obu_side.endpoint.address
        for k in range(3):
            process.send(MsgType.ADVISORY, [b'before %d' % k], to, 1, 7)
        assert len(receive_all(obu_side, 3)) == 3
        process.proc.kill()
        process.proc.wait()
        wait_for_restart(process)
        process.send(MsgType.ADVISORY, [b'after'], to, 1, 7)
        assert [m[0].payload for m in receive_all(obu_side, 1)] == [b'after']
        assert obu_side.policy.snapshot().get('replayed', 0) == 0
    finally:
        process.close()
        obu_side.endpoint.close()
        endpoint.close()


def test_a_hung_child_does_not_block_the_sender(keys):
    """A child that stops reading (SIGSTOP) fills its input pipe; the next write gives up after
    WRITE_TIMEOUT_S instead of blocking the RSU's cycle, the child is killed and restarted."""
    endpoint, process = rsu_link(keys)
    sink = UdpEndpoint('127.0.0.1', 0)
    try:
        process.proc.send_signal(signal.SIGSTOP)
        payload = b'x' * 60000
        handed = 0
        start = time.monotonic()
        while process.send(MsgType.ADVISORY, [payload], sink.address, 1, 7):
            handed += 1
            assert time.monotonic() - start < 60.0
        assert handed * len(payload) >= 64 * 1024  # at least a default pipe buffer went in
        assert time.monotonic() - start >= link_process.WRITE_TIMEOUT_S
        assert process.proc.wait(timeout=10.0) != 0  # killed
        with pytest.raises(RuntimeError, match='restarting'):
            process.collect()
        wait_for_restart(process)
        assert process.send(MsgType.ADVISORY, [b'again'], sink.address, 1, 7)
        deadline = time.monotonic() + 30.0
        got = None
        while got is None and time.monotonic() < deadline:
            got = sink.recv(0.1)
        assert got is not None and decode(got[0]).payload == b'again'
    finally:
        process.close()
        sink.close()
        endpoint.close()


def test_lists_of_many_receivers_in_one_job(keys):
    """send_lists: the child cuts one records array into each receiver's list, segments what
    does not fit one datagram, and a list that cannot be sent does not stop the others."""
    endpoint, process = rsu_link(keys)
    vehicles = [vehicle(keys, sid) for sid in (1, 2)]
    try:
        objects = batch(600, 7, 3)
        records = compact_codec.object_records(objects)
        head = compact_codec.encode_head(5, 0, 'base_link', RSU, 15)
        limit = 120 * compact_codec.RECORD_BYTES  # 400 objects take 4 datagrams
        receivers = [(vehicles[0].endpoint.address, 1, (0, 400)),
                     (('no such host', 1), 9, (400, 500)),
                     (vehicles[1].endpoint.address, 2, (500, 600))]
        assert process.send_lists(MsgType.OBJECT_LIST_DOWN, head, records, None, limit, receivers,
                                  LIST_HASH)
        for obu_side, rows in zip(vehicles, (slice(0, 400), slice(500, 600))):
            (envelopes,) = receive_all(obu_side, 1)
            assert envelopes[0].destination_id == obu_side.station_id
            got = compact_codec.decode_lists([e.payload for e in envelopes], RSU)
            np.testing.assert_array_equal(got.objects.pos, objects.pos[rows])
        assert len(envelopes) == 1
        (_, _, counters, rejects), = process.collect()
        # The unresolvable address is a send error of that list only.
        assert counters['segmented_lists'] == 1 and counters['send_errors'] == 1
        assert counters['sent_datagrams'] == 4 + 1 and rejects == []
    finally:
        process.close()
        for v in vehicles:
            v.endpoint.close()
        endpoint.close()


def test_received_lists_are_not_starved_by_sends(keys):
    """The child serves the parent's commands before its socket, but a parent that never stops
    sending does not keep it from receiving for longer than MAX_COMMANDS_FIRST_S."""
    endpoint, process = rsu_link(keys)
    sink = UdpEndpoint('127.0.0.1', 0)
    a = obu(keys[0], 1)
    stop, handed = threading.Event(), [0]

    def flood():  # faster than the child can sign and send: its input pipe stays full
        while not stop.is_set() and process.send(MsgType.ADVISORY, [b'x' * 60000],
                                                 sink.address, 1, 7):
            handed[0] += 1

    flooder = threading.Thread(target=flood, daemon=True)
    flooder.start()
    try:
        deadline = time.monotonic() + 30.0
        while handed[0] < 100 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert handed[0] >= 100
        send_list(a, endpoint.address, batch(4, 1, 0), 7)
        items, _, _ = collect_until(process, lambda items, c: len(items) >= 1)
        assert len(items) == 1 and items[0][2].count == 4
        assert flooder.is_alive()  # received while the sends went on
    finally:
        stop.set()
        flooder.join(timeout=10.0)
        process.close()
        a.endpoint.close()
        sink.close()
        endpoint.close()

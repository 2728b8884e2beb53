"""Issue 18, the link's robustness against trusted but hostile or restarted peers: segment
headers that disagree, replays after a receiver restart, unsigned station ids without bound,
pending segments without a budget, and signature verifications spent on replays."""

import os
import random
import shutil
import signal
import socket
import time

import numpy as np
import pytest

from v2x_perception.link import compact_codec, envelope, security
from v2x_perception.link.envelope import Envelope, MsgType, Reason, SecurityPolicy, encode
from v2x_perception.link.link_process import LinkProcess
from v2x_perception.testing.multimaster import DEVEL_SETUP, Harness, free_port
from v2x_perception.link.transport import (SEGMENT_COST_BYTES, SecureLink, SegmentAssembler,
                                          UdpEndpoint)
from v2x_perception.testing.wait import collect_until_restarted

NOW = 1_700_000_000 * 10**9
STARTED = NOW - 60 * 10**9
RSU = 1000
LIST_HASH = int(compact_codec.MD5SUM[:8], 16)


@pytest.fixture(scope='module')
def keys(tmp_path_factory):
    trusted = str(tmp_path_factory.mktemp('trusted'))
    for sid in (1, 2, RSU):
        security.generate_station_key(trusted, sid)
    return trusted


def signer(keys, sid):
    return security.Signer.from_file(security.private_key_path(keys, sid))


def env(sid=1, seq=10, ts=NOW, payload=b'hello', **kw):
    return Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=sid, sequence=seq, timestamp_ns=ts,
                    payload=payload, **kw)


def count_verifications(monkeypatch):
    """A one-element list counting the ECDSA verifications from now on."""
    calls = [0]
    verify = envelope.verify_signature

    def counting(*args):
        calls[0] += 1
        return verify(*args)

    monkeypatch.setattr(envelope, 'verify_signature', counting)
    return calls


def wait_until(condition, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert condition()


# Item 3: segments that claim different counts ---------------------------------------------

def test_segments_claiming_different_counts_are_different_lists():
    """2/3 then 0/2 with the same first sequence used to 'complete' (2 parts, count 2) and
    raise KeyError for index 1."""
    a = SegmentAssembler()
    assert a.add(env(seq=102, segment=2, segment_count=3)) is None
    assert a.add(env(seq=100, segment=0, segment_count=2)) is None
    done = a.add(env(seq=101, segment=1, segment_count=2))
    assert [(e.segment, e.segment_count) for e in done] == [(0, 2), (1, 2)]
    assert a.pending_lists == 1  # the 3-segment list, still waiting for 0 and 1


def random_headers(keys, n, seed):
    """Signed datagrams of a trusted station with random segment headers."""
    rng = random.Random(seed)
    s = signer(keys, 1)
    base = time.time_ns() // 1000
    out = [Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=1, sequence=base + 102,
                    timestamp_ns=time.time_ns(), payload=b'x', destination_id=RSU, segment=2,
                    segment_count=3),
           Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=1, sequence=base + 100,
                    timestamp_ns=time.time_ns(), payload=b'y', destination_id=RSU, segment=0,
                    segment_count=2)]
    for _ in range(n):
        count = rng.randint(1, 255)
        out.append(Envelope(msg_type=rng.choice(list(MsgType)), station_id=1,
                            sequence=base + rng.randint(0, 300), timestamp_ns=time.time_ns(),
                            payload=bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40))),
                            destination_id=RSU, segment=rng.randrange(count),
                            segment_count=count))
    return [encode(e, s) for e in out]


def test_random_segment_headers_do_not_stop_a_secure_link(keys):
    rx = SecureLink(UdpEndpoint('127.0.0.1', 0), RSU, None,
                    SecurityPolicy(security.TrustStore.load(keys), own_station_id=RSU))
    raw = UdpEndpoint('127.0.0.1', 0)
    try:
        wait_until(lambda: time.time_ns() > rx.policy.accepts_from_ns)
        datagrams = random_headers(keys, 300, 1)
        for data in datagrams:
            raw.send(data, rx.endpoint.address)
        seen = []
        deadline = time.monotonic() + 30.0
        while rx.policy.snapshot()['accepted'] + rx.policy.snapshot()['replayed'] < \
                len(datagrams) and time.monotonic() < deadline:
            seen += rx.poll(0.05)  # raised KeyError before the fix
        assert rx.policy.snapshot()['accepted'] > 100
        assert rx.receive_errors == 0
    finally:
        raw.close()
        rx.endpoint.close()


def test_random_segment_headers_do_not_kill_the_link_child(keys):
    endpoint = UdpEndpoint('127.0.0.1', 0)
    process = LinkProcess(endpoint, keys, {'own_station_id': RSU}, 65000,
                          {MsgType.OBJECT_LIST_UP: LIST_HASH})
    raw = UdpEndpoint('127.0.0.1', 0)
    try:
        wait_until(lambda: time.time_ns() > process.accepts_from_ns)
        datagrams = random_headers(keys, 300, 2)
        for data in datagrams:
            raw.send(data, endpoint.address)
        counters = {}

        def handled():
            nonlocal counters
            for _, _, counters, _ in process.collect():
                pass
            return counters.get('accepted', 0) + counters.get('replayed', 0) >= len(datagrams)

        wait_until(handled)
        assert process.proc.poll() is None and process.restarts == 0
        # Still receiving: a valid list after the storm is handed over.
        a = SecureLink(UdpEndpoint('127.0.0.1', 0), 2, signer(keys, 2),
                       SecurityPolicy(security.TrustStore()))
        a.send(MsgType.ADVISORY, [b'after'], endpoint.address, RSU)
        items = []
        wait_until(lambda: items.extend(i for answer in process.collect() for i in answer[0])
                   or any(e[0].station_id == 2 for e, _, _ in items))
        assert [e[0].payload for e, _, _ in items if e[0].station_id == 2] == [b'after']
        assert process.restarts == 0
        a.endpoint.close()
    finally:
        process.close()
        raw.close()
        endpoint.close()


# Item 2: replays after a receiver restart -------------------------------------------------

def test_restarted_policy_rejects_what_its_predecessor_accepted(keys):
    store = security.TrustStore.load(keys)
    s = signer(keys, 1)
    first = SecurityPolicy(store, started_ns=STARTED)
    captured = encode(env(seq=50, ts=NOW), s)
    assert first.receive(captured, NOW)[0] == Reason.ACCEPTED
    assert first.receive(captured, NOW)[0] == Reason.REPLAYED
    # Restarted 0.2 s later (a new policy, empty windows); the replay is within max_age_s.
    restart = NOW + 200_000_000
    second = SecurityPolicy(store, started_ns=restart)
    assert second.receive(captured, restart + 10**8)[0] == Reason.BEFORE_START
    # The predecessor accepted timestamps up to max_future_s ahead of its clock: those are
    # rejected too (no skew allowance the other way).
    ahead = encode(env(seq=51, ts=restart + 400_000_000), s)
    assert second.receive(ahead, restart + 10**8)[0] == Reason.BEFORE_START
    # The documented price: stamped in the first max_future_s after the start, lost.
    assert second.receive(encode(env(seq=52, ts=restart + 10**8), s),
                          restart + 10**8)[0] == Reason.BEFORE_START
    fresh = encode(env(seq=53, ts=restart + 600_000_000), s)
    assert second.receive(fresh, restart + 600_000_000)[0] == Reason.ACCEPTED
    assert second.snapshot()['before_start'] == 3
    # Default start: now.
    assert abs(SecurityPolicy(store).started_ns - time.time_ns()) < 60 * 10**9


def test_restarted_link_child_rejects_a_replay(keys):
    endpoint = UdpEndpoint('127.0.0.1', 0)
    process = LinkProcess(endpoint, keys, {'own_station_id': RSU}, 65000,
                          {MsgType.OBJECT_LIST_UP: LIST_HASH})
    raw = UdpEndpoint('127.0.0.1', 0)
    s = signer(keys, 1)

    def advisory(text):
        return encode(Envelope(msg_type=MsgType.ADVISORY, station_id=1,
                               sequence=time.time_ns() // 1000, timestamp_ns=time.time_ns(),
                               payload=text, destination_id=RSU), s)

    def delivered(text, counters=None):
        got = []

        def seen():
            for items, _, c, _ in process.collect():
                got.extend(e[0].payload for e, _, _ in items)
                if counters is not None:
                    counters.update(c)
            return text in got
        return seen

    try:
        wait_until(lambda: time.time_ns() > process.accepts_from_ns)
        captured = advisory(b'captured')
        raw.send(captured, endpoint.address)
        wait_until(delivered(b'captured'))
        process.proc.kill()
        process.proc.wait()
        assert collect_until_restarted(process)
        assert time.time_ns() - 2 * 10**9 < envelope.decode(captured).timestamp_ns  # not stale
        raw.send(captured, endpoint.address)
        wait_until(lambda: time.time_ns() > process.accepts_from_ns)
        raw.send(advisory(b'fresh'), endpoint.address)
        counters = {}
        wait_until(delivered(b'fresh', counters))
        assert counters['before_start'] == 1 and counters['accepted'] == 1
    finally:
        process.close()
        raw.close()
        endpoint.close()


# Item 6: unsigned station ids ------------------------------------------------------------

def test_unsigned_station_windows_are_bounded(keys):
    p = SecurityPolicy(security.TrustStore.load(keys), require_signature=False,
                       started_ns=STARTED, max_unsigned_windows=100)
    for sid in range(10_000):
        assert p.receive(encode(env(sid=10_000 + sid, seq=1)), NOW)[0] == Reason.ACCEPTED
    assert len(p._unsigned_windows) == 100
    assert p.snapshot()['evicted_windows'] == 9_900
    # The most recent ones still reject replays; a signed station is never evicted.
    assert p.receive(encode(env(sid=19_999, seq=1)), NOW)[0] == Reason.REPLAYED
    signed = encode(env(sid=1, seq=1), signer(keys, 1))
    assert p.receive(signed, NOW)[0] == Reason.ACCEPTED
    for sid in range(300):
        p.receive(encode(env(sid=20_000 + sid, seq=1)), NOW)
    assert p.receive(signed, NOW)[0] == Reason.REPLAYED


# Item 5: pending segments' budget and age ------------------------------------------------

def test_pending_segments_have_a_byte_budget():
    """4 lists of 254 segments of 65 KB each (66 MB) from one station: the pending bytes stay
    within the station's budget, the dropped lists are counted, and no segment keeps a
    second copy of its bytes."""
    a = SegmentAssembler(max_station_bytes=4 << 20)
    payload = b'p' * 65_000
    peak = 0
    for k in range(4):
        base = 1000 * k
        for i in range(254):
            e = env(seq=base + i, segment=i, segment_count=255, payload=payload,
                    signed_bytes=b's' * 65_041, signature=b'g' * 64)
            assert a.add(e) is None
            assert not e.signed_bytes and not e.signature
            peak = max(peak, a.pending_bytes)
    assert peak <= 4 << 20
    assert a.over_budget > 0 and a.pending_bytes <= 4 << 20
    # Another station is not held up by the first one's lists.
    done = [a.add(env(sid=2, seq=7 + i, segment=i, segment_count=2, payload=payload))
            for i in range(2)]
    assert done[0] is None and len(done[1]) == 2


def test_pending_segments_have_a_total_budget():
    a = SegmentAssembler(max_station_bytes=1 << 20, max_total_bytes=3 << 20)
    payload = b'p' * 65_000
    for sid in range(20):
        for i in range(10):
            a.add(env(sid=sid, seq=i, segment=i, segment_count=11, payload=payload))
        assert a.pending_bytes <= 3 << 20
    assert a.over_budget > 0
    # Empty segments of many stations (unsigned ids) are charged too: their number is bounded.
    a = SegmentAssembler(max_total_bytes=1 << 20)
    for sid in range(20_000):
        a.add(env(sid=sid, seq=1, segment=0, segment_count=2, payload=b''))
    assert a.pending_lists <= (1 << 20) // SEGMENT_COST_BYTES
    assert a.over_budget == 20_000 - a.pending_lists


def test_pending_segments_expire():
    now = [0.0]
    a = SegmentAssembler(max_age_s=1.0, clock=lambda: now[0])
    assert a.add(env(seq=100, segment=0, segment_count=2)) is None
    now[0] = 1.5
    a.expire()
    assert a.expired == 1 and a.pending_lists == 0 and a.pending_bytes == 0
    # The late second segment starts a list of its own, which never completes.
    assert a.add(env(seq=101, segment=1, segment_count=2)) is None
    now[0] = 3.0
    assert a.add(env(seq=200, segment=0, segment_count=1)) is not None
    a.expire()
    assert a.expired == 2


# Item 4: the cheap checks before the signature -------------------------------------------

def test_replayed_and_stale_datagrams_cost_no_verification(keys, monkeypatch):
    calls = count_verifications(monkeypatch)
    p = SecurityPolicy(security.TrustStore.load(keys), own_station_id=RSU,
                       started_ns=NOW - 10**9)
    s = signer(keys, 1)
    good = encode(env(seq=5), s)
    assert p.receive(good, NOW)[0] == Reason.ACCEPTED and calls[0] == 1
    n = 100
    for _ in range(n):
        assert p.receive(good, NOW)[0] == Reason.REPLAYED
    stale = encode(env(seq=6, ts=NOW - 5 * 10**9), s)
    before = encode(env(seq=7, ts=NOW - 8 * 10**8), s)  # < start + max_future
    elsewhere = encode(env(seq=8, destination_id=RSU + 1), s)
    for data, reason in ((stale, Reason.STALE), (before, Reason.BEFORE_START),
                         (elsewhere, Reason.WRONG_DESTINATION)):
        for _ in range(n):
            assert p.receive(data, NOW)[0] == reason
    assert calls[0] - 1 < 0.35 * 4 * n  # in fact none at all
    assert calls[0] == 1
    # A forged datagram is verified (and rejected) but does not take its sequence number.
    forged = bytearray(encode(env(seq=9), s))
    forged[-1] ^= 1
    assert p.receive(bytes(forged), NOW)[0] == Reason.FORGED
    assert p.receive(encode(env(seq=9), s), NOW)[0] == Reason.ACCEPTED
    assert np.isclose(calls[0], 3)


def test_a_forging_source_spends_its_verification_budget_then_is_dropped_unverified(keys,
                                                                                   monkeypatch):
    """Forged datagrams (fresh, addressed to us, trusted id, wrong signature) from one source
    cost a verification each up to its burst, then none (verify_budget) until its budget refills;
    another source's valid lists are verified and accepted all along."""
    from v2x_perception.link.transport import FailureBudget
    calls = count_verifications(monkeypatch)
    clock = [0.0]
    rx = SecureLink(UdpEndpoint('127.0.0.1', 0), RSU, None,
                    SecurityPolicy(security.TrustStore.load(keys), own_station_id=RSU,
                                   started_ns=time.time_ns() - 60 * 10**9))
    rx.failure_budget = FailureBudget(rate_per_s=10.0, burst=20.0, clock_s=lambda: clock[0])
    forger, vehicle = UdpEndpoint('127.0.0.1', 0), UdpEndpoint('127.0.0.1', 0)
    s1, s2 = signer(keys, 1), signer(keys, 2)
    seq = [1000]

    def forged():
        seq[0] += 1
        data = bytearray(encode(env(sid=1, seq=seq[0], ts=time.time_ns(), destination_id=RSU), s1))
        data[-1] ^= 1
        return bytes(data)

    def drain(expect_valid):
        got = []
        wait_until(lambda: got.extend(rx.poll(0.05)) or
                   sum(len(e) for e, _ in got) >= expect_valid and
                   sum(rx.policy.snapshot()[r] for r in ('forged', 'verify_budget', 'accepted'))
                   >= sent[0])
        return got

    sent = [0]
    for k in range(200):
        forger.send(forged(), rx.endpoint.address)
        sent[0] += 1
        if k % 50 == 0:
            vehicle.send(encode(env(sid=2, seq=k + 1, ts=time.time_ns(), destination_id=RSU), s2),
                         rx.endpoint.address)
            sent[0] += 1
    got = drain(4)
    counts = rx.policy.snapshot()
    assert counts['forged'] == 20 and counts['verify_budget'] == 180, counts
    assert counts['accepted'] == 4 and len(got) == 4
    assert calls[0] == 20 + 4      # the burst of forgeries and the vehicle's four lists
    # One second later the forger has 10 more verifications.
    clock[0] = 1.0
    for _ in range(30):
        forger.send(forged(), rx.endpoint.address)
        sent[0] += 1
    drain(0)
    counts = rx.policy.snapshot()
    assert counts['forged'] == 30 and counts['verify_budget'] == 200, counts


def test_a_datagram_whose_handling_raises_is_counted(keys):
    """The guard around each datagram: an exception in its handling is counted
    (receive_errors), the next datagram is received as usual."""
    rx = SecureLink(UdpEndpoint('127.0.0.1', 0), RSU, None,
                    SecurityPolicy(security.TrustStore.load(keys),
                                   started_ns=time.time_ns() - 60 * 10**9))
    tx = SecureLink(UdpEndpoint('127.0.0.1', 0), 1, signer(keys, 1),
                    SecurityPolicy(security.TrustStore()))
    add = rx.assembler.add
    calls = [0]

    def flaky(e):
        calls[0] += 1
        if calls[0] == 1:
            raise RuntimeError('a bug')
        return add(e)

    rx.assembler.add = flaky
    try:
        tx.send(MsgType.ADVISORY, [b'first'], rx.endpoint.address)
        tx.send(MsgType.ADVISORY, [b'second'], rx.endpoint.address)
        got = []
        deadline = time.monotonic() + 30.0
        while not got and time.monotonic() < deadline:
            got += rx.poll(0.1)
        assert [m[0].payload for m, _ in got] == [b'second'] and rx.receive_errors == 1
    finally:
        rx.endpoint.close()
        tx.endpoint.close()


@pytest.mark.skipif(not os.path.exists(DEVEL_SETUP) or
                    not shutil.which('rosmaster', path='/usr/bin'),
                    reason='needs the built workspace (make build) and rosmaster')
def test_restarted_obu_link_node_rejects_a_replay(keys, tmp_path):
    """The rospy node: obu_link_node accepts an advisory, is killed and started again on the
    same port; the captured advisory (well within max_age_s) is rejected as before_start, a
    fresh one is accepted."""
    from v2x_perception.msg import Advisory
    from v2x_perception.link.ros_link import serialize, type_hash

    h = Harness(str(tmp_path))
    raw = UdpEndpoint('127.0.0.1', 0)
    s = signer(keys, RSU)
    port = free_port(socket.SOCK_DGRAM)

    def advisory():
        return encode(Envelope(msg_type=MsgType.ADVISORY, station_id=RSU,
                               sequence=time.time_ns() // 1000, timestamp_ns=time.time_ns(),
                               payload=serialize(Advisory(station_id=1)), destination_id=1,
                               type_hash=type_hash(Advisory)), s)

    def start(uri, rsu_port):
        return h.node('obu_link_node', 'obu_link', uri, {
            'station_id': 1, 'rsu_address': '127.0.0.1', 'rsu_port': rsu_port,
            'rsu_station_id': RSU, 'bind_address': '127.0.0.1', 'port': port,
            'trust_store': keys, 'max_age_s': 60.0, 'max_future_s': 0.1,
            # The first diagnostics come a period after the policy started: past max_future_s.
            'diagnostics_period_s': 0.5})

    def wait_diag(rsu_port, done, timeout_s=60.0):
        """The node's diagnostics values once ``done(values)`` (the node started with
        ``rsu_port``: its status names it)."""
        values = None
        for rec in h.records(timeout_s):
            if rec['probe'] != 'probe':
                continue
            for status in rec['status']:
                v = status['values']
                if v.get('rsu') == '127.0.0.1:%d' % rsu_port:
                    values = v
            if values is not None and done(values):
                return values
        h.check_alive()
        raise AssertionError('node diagnostics %s\n%s' % (values, h.log_tails()))

    try:
        uri = h.master()
        h.probe('probe', uri, [('/diagnostics', 'DiagnosticArray')])
        first = start(uri, 1)
        wait_diag(1, lambda v: True)  # up (and past its start's max_future_s)
        captured = advisory()
        raw.send(captured, ('127.0.0.1', port))
        wait_diag(1, lambda v: int(v['messages_received']) == 1)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(timeout=10.0)
        start(uri, 2)
        wait_diag(2, lambda v: True)
        raw.send(captured, ('127.0.0.1', port))
        values = wait_diag(2, lambda v: int(v['before_start']) == 1)
        assert int(values['accepted']) == 0
        raw.send(advisory(), ('127.0.0.1', port))
        values = wait_diag(2, lambda v: int(v['messages_received']) == 1)
        assert int(values['accepted']) == 1 and int(values['before_start']) == 1
        assert int(values.get('replayed', 0)) == 0
    finally:
        h.close()
        raw.close()


def test_link_diagnostics_error_while_nothing_is_accepted(tmp_path, keys):
    """obu_link_node's status: ERROR after diagnostics_no_input_error_s without an accepted
    datagram (the RSU silent), OK again once one arrives."""
    from v2x_perception.msg import Advisory
    from v2x_perception.link.ros_link import serialize, type_hash

    h = Harness(str(tmp_path))
    raw = UdpEndpoint('127.0.0.1', 0)
    port = free_port(socket.SOCK_DGRAM)
    try:
        uri = h.master()
        h.probe('probe', uri, [('/diagnostics', 'DiagnosticArray')])
        h.node('obu_link_node', 'obu_link', uri, {
            'station_id': 1, 'rsu_address': '127.0.0.1', 'rsu_port': 1, 'rsu_station_id': RSU,
            'bind_address': '127.0.0.1', 'port': port, 'trust_store': keys, 'max_age_s': 60.0,
            'diagnostics_period_s': 0.5, 'diagnostics_no_input_error_s': 1.5})

        def wait_level(level, accepted, timeout_s=60.0):
            for rec in h.records(timeout_s):
                for status in rec.get('status', []):
                    if (status['name'] == 'obu_link: v2x link' and status['level'] == level and
                            int(status['values'].get('accepted', 0)) == accepted):
                        return status
            h.check_alive()
            raise AssertionError('no status of level %d\n%s' % (level, h.log_tails()))
        assert 'no datagram accepted' in wait_level(2, 0)['message']
        raw.send(encode(Envelope(msg_type=MsgType.ADVISORY, station_id=RSU, sequence=time.time_ns() // 1000,
                                 timestamp_ns=time.time_ns(), payload=serialize(Advisory(station_id=1)),
                                 destination_id=1, type_hash=type_hash(Advisory)), signer(keys, RSU)),
                 ('127.0.0.1', port))
        assert wait_level(0, 1)['message'] == 'ok'  # OK again with the first accepted datagram
    finally:
        h.close()
        raw.close()

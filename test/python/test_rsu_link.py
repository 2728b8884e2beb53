"""Wire format, signing, every rejection reason, and the UDP transport on 127.0.0.1."""

import os
import random
import time

import pytest

from v2x_perception.link import security
from v2x_perception.link.envelope import (HEADER_BYTES, VERSION, Envelope, EnvelopeError, MsgType,
                                         Reason, ReplayWindow, SecurityPolicy, decode, encode)
from v2x_perception.link.transport import SecureLink, SegmentAssembler, UdpEndpoint
from v2x_perception.testing.lossy_relay import LossyRelay

NOW = 1_700_000_000 * 10**9


@pytest.fixture(scope='module')
def keys(tmp_path_factory):
    """Station keys generated at runtime (never committed): 1 and 2 trusted, 66 not."""
    trusted = str(tmp_path_factory.mktemp('trusted'))
    rogue = str(tmp_path_factory.mktemp('rogue'))
    for sid in (1, 2):
        security.generate_station_key(trusted, sid)
    security.generate_station_key(rogue, 66)
    security.generate_station_key(rogue, 2)  # a different key claiming to be station 2
    return trusted, rogue


def signer(directory, sid):
    return security.Signer.from_file(security.private_key_path(directory, sid))


def policy(keys, **kw):
    # Started before NOW (and before every real time): no before_start rejects here.
    kw.setdefault('started_ns', NOW - 60 * 10**9)
    return SecurityPolicy(security.TrustStore.load(keys[0]), **kw)


def env(sid=1, seq=10, ts=NOW, payload=b'hello', **kw):
    return Envelope(msg_type=MsgType.OBJECT_LIST_UP, station_id=sid, sequence=seq, timestamp_ns=ts,
                    payload=payload, **kw)


def test_keygen_permissions_and_refuses_overwrite(tmp_path):
    priv, pub = security.generate_station_key(str(tmp_path), 7)
    assert os.stat(priv).st_mode & 0o777 == 0o600
    with pytest.raises(FileExistsError):
        security.generate_station_key(str(tmp_path), 7)
    security.load_public_key(pub)


def test_keygen_force_makes_an_overwritten_key_private(tmp_path):
    priv, _ = security.generate_station_key(str(tmp_path), 7)
    os.chmod(priv, 0o644)          # e.g. copied around with default permissions
    security.generate_station_key(str(tmp_path), 7, overwrite=True)
    assert os.stat(priv).st_mode & 0o777 == 0o600


def test_trust_store_directory_and_yaml(keys, tmp_path):
    store = security.TrustStore.load(keys[0])
    assert store.station_ids() == [1, 2]
    yaml_path = tmp_path / 'trust.yaml'
    yaml_path.write_text('1: %s\n42: %s\n' % (security.public_key_path(keys[0], 1),
                                              os.path.relpath(security.public_key_path(keys[0], 2),
                                                              str(tmp_path))))
    store = security.TrustStore.load(str(yaml_path))
    assert store.station_ids() == [1, 42]


def test_encode_decode_round_trip(keys):
    e = env(destination_id=9, segment=1, segment_count=3, type_hash=0xdeadbeef, payload=b'x' * 100)
    data = encode(e, signer(keys[0], 1))
    d = decode(data)
    assert len(data) == HEADER_BYTES + 100 + 1 + 64
    for field in ('msg_type', 'station_id', 'sequence', 'timestamp_ns', 'payload',
                  'destination_id', 'segment', 'segment_count', 'type_hash', 'version'):
        assert getattr(d, field) == getattr(e, field)
    assert d.sig_alg == 1 and len(d.signature) == 64


def test_accepts_valid_signed(keys):
    p = policy(keys)
    reason, e, _ = p.receive(encode(env(), signer(keys[0], 1)), NOW)
    assert reason == Reason.ACCEPTED and e.payload == b'hello'
    assert p.snapshot()['accepted'] == 1


@pytest.mark.parametrize('case', ['unsigned', 'forged_key', 'tampered', 'unknown', 'stale',
                                  'future', 'replayed', 'truncated', 'oversized', 'version',
                                  'garbage', 'empty', 'destination', 'stripped', 'trailing'])
def test_every_rejection_reason(keys, case):
    p = policy(keys, own_station_id=100, max_age_s=1.0)
    good = encode(env(), signer(keys[0], 1))
    expected = {
        'unsigned': (encode(env()), Reason.UNSIGNED),
        'forged_key': (encode(env(sid=2), signer(keys[1], 2)), Reason.FORGED),
        'tampered': (good[:HEADER_BYTES] + b'jello' + good[HEADER_BYTES + 5:], Reason.FORGED),
        'unknown': (encode(env(sid=66), signer(keys[1], 66)), Reason.UNKNOWN_STATION),
        'stale': (encode(env(ts=NOW - 2 * 10**9), signer(keys[0], 1)), Reason.STALE),
        'future': (encode(env(ts=NOW + 2 * 10**9), signer(keys[0], 1)), Reason.STALE),
        'truncated': (good[:-10], Reason.TRUNCATED),
        'oversized': (encode(env(payload=b'z' * 70000), signer(keys[0], 1), max_bytes=10**6),
                      Reason.OVERSIZED),
        'version': (good[:4] + bytes((VERSION + 1,)) + good[5:], Reason.WRONG_VERSION),
        'garbage': (bytes(random.Random(1).getrandbits(8) for _ in range(300)), Reason.GARBAGE),
        'empty': (b'', Reason.GARBAGE),
        'destination': (encode(env(destination_id=101), signer(keys[0], 1)),
                        Reason.WRONG_DESTINATION),
        # Removing the signature and flipping the algorithm byte to "unsigned" is caught.
        'stripped': (good[:HEADER_BYTES + 5] + b'\x00', Reason.UNSIGNED),
        'trailing': (good + b'\x00', Reason.MALFORMED),
    }
    if case == 'replayed':
        assert p.receive(good, NOW)[0] == Reason.ACCEPTED
        data, want = good, Reason.REPLAYED
    else:
        data, want = expected[case]
    reason, e, _ = p.receive(data, NOW)
    assert reason == want and e is None
    assert p.snapshot()[want.value] == 1


def test_forged_does_not_poison_replay_window(keys):
    p = policy(keys)
    forged = encode(env(sid=2, seq=10**6), signer(keys[1], 2))
    assert p.receive(forged, NOW)[0] == Reason.FORGED
    assert p.receive(encode(env(sid=2, seq=5), signer(keys[0], 2)), NOW)[0] == Reason.ACCEPTED


def test_garbage_fuzz_never_raises(keys):
    """Random mutations of a valid datagram: decode raises only EnvelopeError, never accepted."""
    p = policy(keys)
    good = encode(env(), signer(keys[0], 1))
    rng = random.Random(7)
    for _ in range(2000):
        data = bytearray(good)
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.getrandbits(8)
        if rng.random() < 0.3:
            data = data[:rng.randrange(len(data))]
        if bytes(data) == good:
            continue
        reason, e, _ = p.receive(bytes(data), NOW)
        assert reason != Reason.ACCEPTED
    with pytest.raises(EnvelopeError):
        decode(b'V2XL\x01')


def test_replay_window_reordering():
    w = ReplayWindow(8)
    for s in (10, 12, 11, 9, 15):
        assert w.check(s)
        w.record(s)
    for s in (10, 12, 11, 9, 15):
        assert not w.check(s)
    assert w.check(14) and w.check(8)
    assert not w.check(7)  # 15 - 7 = 8: outside the window
    w.record(100)
    assert not w.check(15) and w.check(99)


def test_segment_assembler_out_of_order_and_incomplete():
    a = SegmentAssembler(max_pending=2)
    parts = [env(seq=100 + i, segment=i, segment_count=3) for i in range(3)]
    assert a.add(parts[2]) is None and a.add(parts[0]) is None
    assert [p.segment for p in a.add(parts[1])] == [0, 1, 2]
    for base in (200, 300, 400):
        assert a.add(env(seq=base, segment=0, segment_count=2)) is None
    assert a.incomplete == 1
    assert a.add(env(seq=5, segment=0, segment_count=1))[0].sequence == 5


def make_link(keys, sid, own=0):
    return SecureLink(UdpEndpoint('127.0.0.1', 0), sid, signer(keys[0], sid),
                      policy(keys, own_station_id=own))


def poll_until(link, n, timeout_s=5.0, **kw):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < deadline:
        got += link.poll(0.1, **kw)
    return got


def test_udp_link_segments_and_rejects(keys):
    a, b = make_link(keys, 1), make_link(keys, 2, own=2)
    try:
        a.send(MsgType.OBJECT_LIST_UP, [b'one', b'two', b'three'], b.endpoint.address,
               destination_id=2)
        got = poll_until(b, 1)
        assert [e.payload for e in got[0][0]] == [b'one', b'two', b'three']
        assert got[0][1] == a.endpoint.address
        # Garbage, oversized and unsigned datagrams on the same socket: counted, no crash.
        rejected = []
        raw = UdpEndpoint('127.0.0.1', 0)
        raw.send(b'\xff' * 50, b.endpoint.address)
        raw.send(b'V2XL' + bytes((VERSION,)) + b'\x01' * 60000, b.endpoint.address)
        raw.send(encode(env(sid=1, ts=time.time_ns())), b.endpoint.address)
        a.send(MsgType.ADVISORY, [b'ok'], b.endpoint.address)
        got = poll_until(b, 1, on_reject=lambda r, d, addr: rejected.append(r))
        assert got[0][0][0].payload == b'ok'
        deadline = time.monotonic() + 2.0
        while len(rejected) < 3 and time.monotonic() < deadline:
            b.poll(0.05, on_reject=lambda r, d, addr: rejected.append(r))
        assert sorted(r.value for r in rejected) == ['garbage', 'truncated', 'unsigned']
        raw.close()
    finally:
        a.endpoint.close()
        b.endpoint.close()


def test_udp_oversized_datagram(keys):
    b = SecureLink(UdpEndpoint('127.0.0.1', 0, max_bytes=1000), 2, None,
                   policy(keys), max_bytes=1000)
    raw = UdpEndpoint('127.0.0.1', 0)
    try:
        raw.send(encode(env(payload=b'p' * 2000, ts=time.time_ns()), signer(keys[0], 1)),
                 b.endpoint.address)
        rejected = []
        deadline = time.monotonic() + 2.0
        while not rejected and time.monotonic() < deadline:
            b.poll(0.05, on_reject=lambda r, d, addr: rejected.append(r))
        assert rejected == [Reason.OVERSIZED]
    finally:
        raw.close()
        b.endpoint.close()


def test_udp_port_in_use_is_an_error_not_a_shared_port():
    """A second endpoint on a bound port fails with EADDRINUSE: with SO_REUSEADDR Linux would
    bind it and hand it every datagram meant for the first."""
    first = UdpEndpoint('127.0.0.1', 0)
    try:
        with pytest.raises(OSError, match='cannot bind udp 127.0.0.1:%d' % first.address[1]):
            UdpEndpoint('127.0.0.1', first.address[1])
    finally:
        first.close()


def test_lossy_relay_loss_duplication_reordering(keys):
    rsu = make_link(keys, 2)
    obu = make_link(keys, 1)
    relay = LossyRelay(rsu.endpoint.address, loss=0.2, duplicate=0.2, reorder=0.3, seed=3)
    try:
        n = 200
        for i in range(n):
            obu.send(MsgType.OBJECT_LIST_UP, [b'%d' % i], relay.address)
        got = []
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            batch = rsu.poll(0.2)
            if not batch and len(got) > 0 and relay.stats['forwarded'] >= len(got):
                break
            got += [int(segs[0].payload) for segs, _ in batch]
        counters = rsu.policy.snapshot()
        # Duplicates are rejected as replays; the rest arrive once, some out of order.
        assert len(got) == len(set(got))
        assert 0.6 * n < len(got) < 0.95 * n
        assert counters['replayed'] > 0
        assert got != sorted(got)
        # Replies from the RSU go back through the relay to the OBU.
        for _ in range(10):
            rsu.send(MsgType.ADVISORY, [b'back'], relay.back.address)
        replies = poll_until(obu, 1, timeout_s=2.0)
        assert replies and replies[0][0][0].payload == b'back'
    finally:
        relay.close()
        rsu.endpoint.close()
        obu.endpoint.close()

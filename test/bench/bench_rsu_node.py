#!/usr/bin/python3
"""Load benchmark of the real rsu_node process (not a test): N OBUs x M objects at R Hz over the
real signed UDP link on 127.0.0.1.

Processes: a rosmaster and ``scripts/rsu_node`` (real parameters, ECDSA keys for every station,
signatures required); one sender process playing the N OBUs, each sending its list at its own
phase within the period from its own socket. The lists are built and signed before the run
(about 1 GB of datagrams at the default length), stamped with the time they are due, so that the
senders take almost no CPU from the RSU during the run; with ``--live-senders`` each is built
and signed when due, which takes about a third of a core on this machine. This process receives
what the RSU sends each vehicle (every OBU has a receive socket, given to the RSU as
``obu_addresses``). Every OBU list carries, besides its M - 1 detections (the ``bench_rsu.py``
world: the nearest true objects, with noise), one marker object whose id encodes the list's
number; the marker comes back to the vehicle inside its RSU list (as a source id: station,
marker id).

Figures (over ``--duration`` s after ``--warmup`` s):
- cycle time: RSU cycle stamp -> the last vehicle's list of that cycle received (fusion,
  filtering, serialising, signing and sending 100 lists, plus the loopback delivery);
- end-to-end latency: an OBU list's stamp -> its marker received back at that OBU (uplink,
  verification, the wait for the next RSU cycle, the cycle, the downlink);
- keeps up: RSU cycles missed (gaps between consecutive cycle stamps longer than 1.5 periods)
  and OBU lists whose marker never came back.
All processes share this machine's cores: the receiver (and with ``--live-senders`` the senders)
take CPU the RSU would have to itself in the field, so the figures are conservative.

Run:  cd /work/main && source build/ws/devel/setup.bash &&
      /usr/bin/python3 test/bench/bench_rsu_node.py
      (options: --loads 100x200,30x100 (OBUSxOBJECTS, each measured in turn) --rate 10
       --duration 20 --warmup 8 --seed 1 --live-senders --profile DIR)
"""

import argparse
import json
import math
import os
import select
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
try:  # the workspace's package (with the generated messages) if it is on the path
    import v2x_perception.rsu  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(HERE, '..', '..', 'src'))

from v2x_perception.link import compact_codec, envelope, security  # noqa: E402
from v2x_perception.testing import v2x_list_parser  # noqa: E402
from v2x_perception.v2x import list_writer  # noqa: E402
from v2x_perception.v2x.batch import ObjectBatch  # noqa: E402
from v2x_perception.v2x.conversions import time_from_sec  # noqa: E402
from v2x_perception.link.envelope import HEADER, HEADER_BYTES, MsgType  # noqa: E402

RSU_ID = 1000
MARKER_BASE = 2 ** 31  # marker object ids: MARKER_BASE + list number
PCT = (50, 95, 99, 100)


def marker_records(sid, near, truth_cls, truth_vel, var):
    """The compact records of a vehicle's list: its detections of the true objects ``near`` (the
    positions are set per list) and, last, the marker object (id MARKER_BASE; the caller sets
    its position and number)."""
    m = len(near)
    return compact_codec.object_records(ObjectBatch(
        station=np.full(m + 1, sid, dtype=np.int64),
        object_id=np.r_[near, MARKER_BASE].astype(np.int64), stamp=np.zeros(m + 1),
        cls=np.r_[truth_cls[near], 0].astype(np.int64), cls_conf=np.full(m + 1, 0.9),
        pos=np.zeros((m + 1, 2)), pos_cov=np.eye(2)[None] * np.r_[var, 0.1][:, None, None],
        vel=np.r_[truth_vel[near], [[0.0, 0.0]]], vel_cov=np.eye(2)[None].repeat(m + 1, 0) * 0.04,
        yaw=np.zeros(m + 1), z=np.zeros(m + 1), dims=np.ones((m + 1, 3)),
        sensors=np.full(m + 1, 4, dtype=np.int64), existence=np.full(m + 1, 0.9)))


def sender(args):
    """The N OBUs: one signed list per OBU and period, at evenly spread phases. Unless
    ``--live-senders``, every list is built and signed before the first is sent (stamped with
    the time it is due), so that during the run each costs one sendto; the start time, chosen
    once they are ready, goes to stdout."""
    from bench_rsu import make_world
    from v2x_perception.link.envelope import Envelope
    from v2x_perception.link.transport import UdpEndpoint
    from v2x_perception.v2x.objects import EgoState, StationType

    rng = np.random.default_rng(args.seed)
    truth_pos, truth_vel, truth_cls, obus, yaws, _ = make_world(rng, args.obus, args.objects)
    rsu = ('127.0.0.1', args.rsu_port)
    type_hash = int(compact_codec.MD5SUM[:8], 16)
    period = 1.0 / args.rate
    m = args.objects - 1
    max_payload = envelope.UDP_MAX_BYTES - envelope.OVERHEAD_BYTES
    obu = []
    for s in range(args.obus):
        sid = s + 1
        near = np.argsort(np.hypot(*(truth_pos - obus[s]).T))[:m]
        var = rng.uniform(0.05, 0.3, m)
        records = marker_records(sid, near, truth_cls, truth_vel, var)
        signer = security.Signer.from_file(security.private_key_path(args.keys, sid))
        ego = EgoState(position=obus[s], yaw=float(yaws[s]))
        # The head after the stamp never changes: packed once.
        head_tail = compact_codec.encode_head(0, 0, 'map', sid, int(StationType.PASSENGER_CAR),
                                              ego)[12:]
        records['x'][-1], records['y'][-1] = ego.position + (1.0, 0.0)  # the marker
        obu.append((sid, truth_pos[near], truth_vel[near], np.sqrt(var)[:, None], records,
                    records['x'][:-1], records['y'][:-1], signer, head_tail,
                    UdpEndpoint('127.0.0.1', 0)))
    rounds = int(math.ceil(args.seconds * args.rate))
    noise = {}

    def datagrams(n, s, start):
        """OBU ``s``'s signed list number ``n`` (due at ``start + t``) and its due time."""
        sid, p0, v0, std, records, xs, ys, signer, head_tail, _ = obu[s]
        if n not in noise:  # the detection noise of a whole round in one draw
            noise.clear()
            noise[n] = rng.normal(0, 1, (args.obus, m, 2))
        t = (n + s / float(args.obus)) * period
        pos = p0 + v0 * t + noise[n][s] * std
        xs[:], ys[:] = pos[:, 0], pos[:, 1]
        records['object_id'][-1] = MARKER_BASE + n
        stamp_ns = int(round((start + t) * 1e9))
        secs, nsecs = divmod(stamp_ns, 10 ** 9)
        records['secs'], records['nsecs'] = secs, nsecs
        payloads = compact_codec.encode_segments(struct.pack('<3I', 0, secs, nsecs) + head_tail,
                                                 records, None, max_payload)
        return start + t, [envelope.encode(Envelope(
            msg_type=MsgType.OBJECT_LIST_UP, station_id=sid, sequence=n * 256 + i + 1,
            timestamp_ns=stamp_ns, payload=payload, destination_id=RSU_ID, segment=i,
            segment_count=len(payloads), type_hash=type_hash), signer)
            for i, payload in enumerate(payloads)]

    schedule = [(n, s) for n in range(rounds) for s in range(args.obus)]
    if args.live_senders:
        start = time.time() + 2.0
    else:
        t0 = time.perf_counter()  # the cost of one round, to know when all can be ready
        for s in range(args.obus):
            datagrams(0, s, 0.0)
        cost = time.perf_counter() - t0
        start = time.time() + 2.0 + 1.5 * cost * rounds
        ready = [datagrams(n, s, start) for n, s in schedule]
    print('start %r' % start, flush=True)
    sent = {sid: [] for sid in range(1, args.obus + 1)}
    late = []
    for k, (n, s) in enumerate(schedule):
        due, data = datagrams(n, s, start) if args.live_senders else ready[k]
        wait = due - time.time()
        if wait > 0:
            time.sleep(wait)
        now = time.time()
        late.append(now - due)
        for d in data:
            obu[s][-1].send(d, rsu)
        sent[s + 1].append(now)
        if not args.live_senders:
            ready[k] = None  # sent: free its memory
    with open(args.out, 'w') as f:
        json.dump({'sent': sent, 'late_ms': (np.percentile(late, PCT) * 1e3).tolist()}, f)


PROFILED_NODE = '''import atexit, cProfile, os
from v2x_perception.rsu import rsu_node
out = %r
os.makedirs(out, exist_ok=True)
profiles = {}
def wrap(cls, name, key):
    orig = getattr(cls, name)
    prof = profiles[key] = cProfile.Profile()
    def run(*a, **kw):
        prof.enable()
        try:
            return orig(*a, **kw)
        finally:
            prof.disable()
    setattr(cls, name, run)
wrap(rsu_node.RsuNode, '_run_cycle', 'cycle')
atexit.register(lambda: [p.dump_stats(os.path.join(out, 'rsu_%%s.prof' %% k))
                         for k, p in profiles.items()])
rsu_node.main()
'''


def cpu_seconds(pid):
    with open('/proc/%d/stat' % pid) as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def children_cpu_seconds(pid):
    """CPU of ``pid``'s running child processes (rsu_node's link process)."""
    total = 0.0
    for tid in os.listdir('/proc/%d/task' % pid):
        try:
            with open('/proc/%d/task/%s/children' % (pid, tid)) as f:
                total += sum(cpu_seconds(int(c)) for c in f.read().split())
        except OSError:
            pass
    return total


def process_cpu(rsu_pid, sender_pid):
    """[rsu_node, its link process, OBU senders, this receiver] CPU seconds + wall."""
    return [cpu_seconds(rsu_pid), children_cpu_seconds(rsu_pid), cpu_seconds(sender_pid),
            cpu_seconds(os.getpid()), time.time()]


def v1_segments(head, records, tails, rows, limit):
    """Version 1 of the link: a list as V2XObjectList segments (equal runs of objects, as few
    as fit ``limit``), from list_writer records and source-id tails."""
    n = len(rows)
    size = np.full(n, list_writer.RECORD_BYTES, dtype=np.int64)
    if tails is not None:
        size += tails.stop[rows.start:rows.stop] - tails.start[rows.start:rows.stop]
    cum = np.r_[0, np.cumsum(size)]
    fixed = len(head) + 4
    count = max(1, int(np.ceil((fixed + cum[-1]) / limit)))
    while True:
        step = max(1, int(np.ceil(n / count)))
        cuts = list(range(0, n, step)) + [n]
        if all(fixed + cum[b] - cum[a] <= limit for a, b in zip(cuts[:-1], cuts[1:])):
            return [list_writer.write(head, records, tails, range(rows.start + a, rows.start + b))
                    for a, b in zip(cuts[:-1], cuts[1:])]
        count += 1


class CompactWire:
    """The link's object lists: V2XCompactObjectList (compact_codec), as rsu_node sends them."""

    md5sum = compact_codec.MD5SUM

    def up(self, batch, secs, nsecs, sid, ego, limit):
        head = compact_codec.encode_head(secs, nsecs, 'map', sid, 5, ego)
        return compact_codec.encode_segments(head, compact_codec.object_records(batch), None,
                                             limit)

    def decode(self, payloads, sid):
        return compact_codec.decode_lists(payloads, sid)

    def down(self, fused, idx, offsets, local, secs, limit):
        sources = compact_codec.Sources.from_groups(fused.station, fused.object_id, fused.order,
                                                    fused.starts).take(idx)
        records = compact_codec.object_records(local, sources.count)
        head = compact_codec.encode_head(secs, 0, 'base_link', RSU_ID, 15)
        return [compact_codec.encode_segments(head, records, sources, limit,
                                              range(offsets[k], offsets[k + 1]))
                for k in range(len(offsets) - 1)]


class V1Wire:
    """The reference: version 1 of the link, V2XObjectList payloads (list_writer, read back with
    testing/v2x_list_parser)."""

    md5sum = list_writer.MD5SUM

    def __init__(self):
        self.ids = list_writer.SourceIdTails()

    def up(self, batch, secs, nsecs, sid, ego, limit):
        head = list_writer.write_head(secs, nsecs, 'map', sid, 5, ego)
        return v1_segments(head, list_writer.fixed_records(batch), None, range(len(batch)),
                           limit)

    def decode(self, payloads, sid):
        parts = [v2x_list_parser.decode_list(p, sid) for p in payloads]
        parts[0].objects = ObjectBatch.concat([d.objects for d in parts])
        return parts[0]

    def down(self, fused, idx, offsets, local, secs, limit):
        tails = self.ids.tails(fused.station, fused.object_id, fused.order,
                               fused.starts).take(idx)
        records = list_writer.fixed_records(local, tails.count)
        head = list_writer.write_head(secs, 0, 'base_link', RSU_ID, 15)
        return [v1_segments(head, records, tails, range(offsets[k], offsets[k + 1]), limit)
                for k in range(len(offsets) - 1)]


def cpu_per_cycle(n_obus, n_objects, seed, cycles=5, wire=None):
    """CPU time [ms] of one cycle's work of rsu_node, stage by stage, in this process and one
    thread (the node's own code, no ROS): what the RSU needs per cycle on an idle machine,
    less sensitive to other load than wall time. ``wire``: :class:`CompactWire` (default) or
    :class:`V1Wire`, the object-list payloads."""
    from bench_rsu import make_world, obu_list
    from v2x_perception.link.envelope import SecurityPolicy
    from v2x_perception.rsu.fusion import Fuser, StationStore
    from v2x_perception.rsu.polar_filter import RangeModel, localise_flat, select_flat
    from v2x_perception.link.transport import SecureLink, UdpEndpoint
    from v2x_perception.v2x.objects import EgoState

    tmp = tempfile.mkdtemp(prefix='bench_rsu_cpu_')
    try:
        for sid in [RSU_ID] + list(range(1, n_obus + 1)):
            security.generate_station_key(tmp, sid)
        trust = security.TrustStore.load(tmp)
        signers = {sid: security.Signer.from_file(security.private_key_path(tmp, sid))
                   for sid in [RSU_ID] + list(range(1, n_obus + 1))}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rng = np.random.default_rng(seed)
    truth_pos, truth_vel, truth_cls, obus, yaws, radius = make_world(rng, n_obus, n_objects)
    sink = UdpEndpoint('127.0.0.1', 0)  # never read: the kernel drops what overflows
    rsu = SecureLink(UdpEndpoint('127.0.0.1', 0), RSU_ID, signers[RSU_ID],
                     SecurityPolicy(trust, own_station_id=RSU_ID, started_ns=0))  # no restart rule here
    wire = wire or CompactWire()
    type_hash = int(wire.md5sum[:8], 16)
    store, fuser = StationStore(1.0), Fuser()
    model = RangeModel(radius)
    t = time.time()
    stages = {k: [] for k in ('verify', 'parse', 'fuse + filter', 'serialise', 'sign',
                              'send')}
    for cycle in range(cycles + 1):
        t += 0.1
        datagrams = []  # what the OBUs send (not timed)
        for s in range(n_obus):
            b = obu_list(rng, s + 1, 1000.0, obus[s], (truth_pos, truth_vel, truth_cls),
                         n_objects)
            b.stamp[:] = t
            secs, nsecs = time_from_sec([t])
            obu = SecureLink(sink, s + 1, signers[s + 1], SecurityPolicy(trust))
            payloads = wire.up(b, int(secs[0]), int(nsecs[0]), s + 1,
                               EgoState(position=obus[s], yaw=float(yaws[s])),
                               obu.max_payload_bytes)
            first = obu.next_sequences(len(payloads))
            for k, p in enumerate(payloads):
                datagrams.append(envelope.encode(envelope.Envelope(
                    msg_type=MsgType.OBJECT_LIST_UP, station_id=s + 1, sequence=first + k,
                    timestamp_ns=int(t * 1e9), payload=p, destination_id=RSU_ID, segment=k,
                    segment_count=len(payloads), type_hash=type_hash), signers[s + 1]))
        c0 = time.process_time()
        accepted = [rsu.policy.receive(d, int(t * 1e9))[1] for d in datagrams]
        c1 = time.process_time()
        by_station = {}
        for e in accepted:
            if e is not None:
                by_station.setdefault(e.station_id, []).append(e.payload)
        assert len(by_station) == n_obus
        for sid, payloads in by_station.items():
            d = wire.decode(payloads, sid)
            store.update(sid, d.stamp_s, d.ego, d.objects, t)
        c2 = time.process_time()
        fused = fuser.fuse(store.all_objects(), t)
        entries = [store.entries[k] for k in sorted(store.entries)]
        vehicles = [(e.ego.position, e.ego.yaw, model) for e in entries]
        idx, offsets = select_flat(fused.batch.pos, vehicles)
        local = localise_flat(fused.batch, idx, offsets, vehicles)
        c3 = time.process_time()
        lists = wire.down(fused, idx, offsets, local, int(t), rsu.max_payload_bytes)
        c4 = time.process_time()
        signed = [envelope.encode(envelope.Envelope(
            msg_type=MsgType.OBJECT_LIST_DOWN, station_id=RSU_ID, sequence=1, timestamp_ns=0,
            payload=p, destination_id=1), signers[RSU_ID]) for payloads in lists for p in payloads]
        c5 = time.process_time()
        for d in signed:
            sink.send(d, sink.address)
        c6 = time.process_time()
        if cycle:  # the first cycle warms up
            for k, (a, b) in zip(stages, [(c0, c1), (c1, c2), (c2, c3), (c3, c4), (c4, c5),
                                          (c5, c6)]):
                stages[k].append((b - a) * 1e3)
    sink.close()
    rsu.endpoint.close()
    return {k: float(np.median(v)) for k, v in stages.items()}, len(signed), len(datagrams)


def markers(datagram, sid):
    """The list numbers of the markers of station ``sid`` among the source ids of a signed
    V2XCompactObjectList datagram (no verification: the RSU is the only sender here)."""
    p = HEADER_BYTES + 12
    (flen,) = struct.unpack_from('<I', datagram, p)
    p += 4 + flen + struct.calcsize('<IB8d')
    (n,) = struct.unpack_from('<I', datagram, p)
    p += 4 + n * compact_codec.RECORD_BYTES
    (m,) = struct.unpack_from('<I', datagram, p)
    station = np.frombuffer(datagram, '<u4', m, p + 4)
    objects = np.frombuffer(datagram, '<u4', m, p + 8 + 4 * m)
    return (objects[(station == sid) & (objects >= MARKER_BASE)] - MARKER_BASE).tolist()


def measure(args, n_obus, n_objects):
    """One run of the real node at ``n_obus`` x ``n_objects``; returns the figures."""
    from v2x_perception.testing.multimaster import Harness, free_port

    tmp = tempfile.mkdtemp(prefix='bench_rsu_node_')
    keys = os.path.join(tmp, 'keys')
    for sid in [RSU_ID] + list(range(1, n_obus + 1)):
        security.generate_station_key(keys, sid)
    socks = {}
    for sid in range(1, n_obus + 1):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        s.bind(('127.0.0.1', 0))
        s.setblocking(False)
        socks[s] = sid
    h = Harness(tmp)
    period = 1.0 / args.rate
    load0 = os.getloadavg()[0]
    snd = None
    try:
        rsu_port = free_port(socket.SOCK_DGRAM)
        uri = h.master()
        script = 'rsu_node'
        if args.profile:
            script = os.path.join(tmp, 'rsu_node_profiled')
            with open(script, 'w') as f:
                f.write(PROFILED_NODE % os.path.abspath(args.profile))
        rsu = h.node(script, 'rsu', uri, {
            'station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': rsu_port,
            'private_key': security.private_key_path(keys, RSU_ID), 'trust_store': keys,
            # The fixed-rate cycle: its capacity, as the README's figures describe it.
            'cycle_hz': args.rate, 'cycle_on_arrival': False, 'expiry_s': 1.0, 'range': {'default': {'radius_m': 60.0}},
            'obu_addresses': {str(sid): '127.0.0.1:%d' % s.getsockname()[1]
                              for s, sid in socks.items()}})
        h.probe('rsu_probe', uri, [('/diagnostics', 'DiagnosticArray')])
        # The RSU is up once it reports diagnostics.
        if not any(r['probe'] == 'rsu_probe' for r in h.records(60.0)):
            h.check_alive()
            raise RuntimeError('rsu_node never published diagnostics')
        out = os.path.join(tmp, 'sent.json')
        snd = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--sender', '--keys',
                                keys, '--rsu-port', str(rsu_port),
                                '--seconds', repr(args.warmup + args.duration), '--out', out,
                                '--obus', str(n_obus), '--objects', str(n_objects),
                                '--rate', str(args.rate), '--seed', str(args.seed)] +
                               (['--live-senders'] if args.live_senders else []),
                               env=dict(os.environ, OPENBLAS_NUM_THREADS='1'),
                               stdout=subprocess.PIPE, text=True)
        line = snd.stdout.readline()  # the senders' start, once their lists are ready
        if not line.startswith('start '):
            raise RuntimeError('the OBU senders did not start (%r)' % line)
        start = float(line.split()[1])
        t_measure, t_end = start + args.warmup, start + args.warmup + args.duration
        cycle_done = {}  # cycle stamp -> [last list datagram arrival, vehicles reached]
        back = {}  # (station, list number) -> first arrival of its marker
        cpu0 = None
        while time.time() < t_end + 1.0:
            if cpu0 is None and time.time() >= t_measure:
                cpu0 = process_cpu(rsu.pid, snd.pid)
            ready, _, _ = select.select(list(socks), [], [], 0.2)
            for s in ready:
                while True:
                    try:
                        data = s.recv(70000)
                    except BlockingIOError:
                        break
                    t = time.time()
                    if HEADER.unpack_from(data)[2] != MsgType.OBJECT_LIST_DOWN:
                        continue
                    sid = socks[s]
                    _, secs, nsecs = struct.unpack_from('<3I', data, HEADER_BYTES)
                    c = cycle_done.setdefault(secs + nsecs * 1e-9, [t, set()])
                    c[0] = max(c[0], t)
                    c[1].add(sid)
                    for n in markers(data, sid):
                        back.setdefault((sid, n), t)
        cpu1 = process_cpu(rsu.pid, snd.pid)
        snd.wait(timeout=60)
        with open(out) as f:
            sender_report = json.load(f)
        diag, node_ms = None, []  # the node's own last_cycle_ms, once per diagnostics period
        for rec in h.records(1.5):
            if rec['probe'] == 'rsu_probe':
                diag = rec
                if t_measure <= rec['t'] < t_end:
                    node_ms.append(float(rec['status'][0]['values']['last_cycle_ms']))
        h.check_alive()
    finally:
        if snd is not None and snd.poll() is None:  # only on errors: our own sender, by pid
            snd.kill()
            snd.wait()
        h.close()
        for s in socks:
            s.close()
        shutil.rmtree(tmp, ignore_errors=True)
    stamps = np.array(sorted(c for c in cycle_done if t_measure <= c < t_end))
    gaps = np.diff(stamps) / period
    latency, lists = [], 0
    for sid, times in sender_report['sent'].items():
        for n, t in enumerate(times):
            if t_measure <= t < t_end - 1.0:
                lists += 1
                if (int(sid), n) in back:
                    latency.append((back[(int(sid), n)] - t) * 1e3)
    wall = cpu1[-1] - cpu0[-1]
    return {
        'obus': n_obus, 'objects': n_objects, 'cycles': len(stamps),
        'cycle_ms': np.array([(cycle_done[c][0] - c) * 1e3 for c in stamps]),
        'reached': np.array([len(cycle_done[c][1]) for c in stamps]),
        'missed': int(sum(max(int(round(g)) - 1, 0) for g in gaps if g > 1.5)),
        'latency_ms': np.array(latency), 'lists': lists, 'not_back': lists - len(latency),
        'cpu': [100.0 * (b - a) / wall for a, b in zip(cpu0[:-1], cpu1[:-1])],
        'late_p99_ms': sender_report['late_ms'][2], 'load': (load0, os.getloadavg()[0]),
        'node_ms': np.array(node_ms),
        'values': diag['status'][0]['values'] if diag else {}}


def report(args, r):
    def fmt(a):
        return 'p50 %7.1f  p95 %7.1f  p99 %7.1f  max %7.1f' % tuple(np.percentile(a, PCT)) \
            if len(a) else '(no samples)'

    budget = 1e3 / args.rate
    print('--- %d OBUs x %d objects at %.0f Hz (%.0f s measured after %.0f s warm-up)' % (
        r['obus'], r['objects'], args.rate, args.duration, args.warmup))
    print('RSU cycles: %d of %d expected; vehicles reached per cycle: min %d, median %d' % (
        r['cycles'], int(round(args.duration * args.rate)),
        r['reached'].min() if len(r['reached']) else 0,
        np.median(r['reached']) if len(r['reached']) else 0))
    print('cycle time      [ms] ' + fmt(r['cycle_ms']) +
          '  (cycle stamp -> last vehicle list received)')
    print('end-to-end lat. [ms] ' + fmt(r['latency_ms']) +
          '  (OBU list stamp -> its marker back at the OBU)')
    print('node compute    [ms] ' + fmt(r['node_ms']) + '  (rsu_node last_cycle_ms: taking over '
          'the lists, fusion, ... to the lists handed to the link process; sampled at 1 Hz)')
    v = r['values']
    print('CPU [%% of a core]: rsu_node %.0f + its link process %.0f, OBU senders %.0f, this '
          'receiver %.0f; load average %.1f -> %.1f; sender lateness p99 %.1f ms' % (
              *r['cpu'], *r['load'], r['late_p99_ms']))
    print('rsu_node counters: ' + ', '.join('%s %s' % (k, v.get(k, 0)) for k in (
        'accepted', 'stale', 'replayed', 'incomplete_lists', 'bad_payload', 'superseded_lists',
        'missed_cycles')))
    p99 = np.percentile(r['cycle_ms'], 99) if len(r['cycle_ms']) else float('inf')
    keeps = r['missed'] == 0 and p99 < budget and r['cycles'] > 0
    print('keeps up: %s (%d cycles missed, p99 cycle %.1f ms vs budget %.1f ms; %d of %d OBU '
          'lists superseded or lost before a cycle used them)' % (
              'yes' if keeps else 'NO', r['missed'], p99, budget, r['not_back'], r['lists']))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument('--loads', default='100x200,30x100',
                    help='comma-separated OBUSxOBJECTS loads, each measured in turn')
    ap.add_argument('--obus', type=int, default=100, help=argparse.SUPPRESS)
    ap.add_argument('--objects', type=int, default=200, help=argparse.SUPPRESS)
    ap.add_argument('--rate', type=float, default=10.0, help='OBU list rate and RSU cycle [Hz]')
    ap.add_argument('--duration', type=float, default=20.0, help='measured seconds')
    ap.add_argument('--warmup', type=float, default=8.0, help='seconds before measuring')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--profile', metavar='DIR',
                    help='cProfile the RSU cycle (with the decoding of the received lists) '
                    'into DIR/rsu_cycle.prof')
    ap.add_argument('--live-senders', action='store_true',
                    help='build and sign each OBU list when it is due (the senders then take '
                         'about a third of a core from the RSU) instead of before the run')
    ap.add_argument('--sender', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--keys', help=argparse.SUPPRESS)
    ap.add_argument('--rsu-port', type=int, help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=float, help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sender:
        return sender(args)
    from v2x_perception.testing.multimaster import DEVEL_SETUP

    if not os.path.exists(DEVEL_SETUP) or not shutil.which('rosmaster', path='/usr/bin'):
        print('skipped: needs the built workspace (make build) and rosmaster')
        return
    print('command: source build/ws/devel/setup.bash && /usr/bin/python3 '
          'test/bench/bench_rsu_node.py ' + ' '.join(sys.argv[1:]))
    print('the real rsu_node over signed UDP on 127.0.0.1; %d cores shared by the RSU, the OBU '
          'senders and the receiver' % os.cpu_count())
    loads = [tuple(int(v) for v in load.split('x')) for load in args.loads.split(',')]
    for n_obus, n_objects in loads:
        cpu, n_down, n_up = cpu_per_cycle(n_obus, n_objects, args.seed)
        ref, ref_down, ref_up = cpu_per_cycle(n_obus, n_objects, args.seed, wire=V1Wire())
        print('--- %d OBUs x %d objects: CPU per cycle of the node\'s work, in-process, one '
              'thread, median of 5 cycles [ms], compact lists (V2XCompactObjectList) vs the '
              'version-1 V2XObjectList payloads in the same run:' % (n_obus, n_objects))
        print('    ' + ', '.join('%s %.1f vs %.1f' % (k, v, ref[k]) for k, v in cpu.items()))
        total, ref_total = sum(cpu.values()), sum(ref.values())
        print('    total %.0f vs %.0f ms (%.1fx less) = %.2f vs %.2f cores at %.0f Hz; datagrams '
              'in %d vs %d, out %d vs %d' % (total, ref_total, ref_total / total,
                                             total * args.rate / 1e3,
                                             ref_total * args.rate / 1e3, args.rate, n_up,
                                             ref_up, n_down, ref_down))
        report(args, measure(args, n_obus, n_objects))


if __name__ == '__main__':
    main()

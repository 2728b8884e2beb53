#!/usr/bin/python3
"""Load benchmark of the link over an MQTT broker (issue 22; not a test): V vehicles x M objects
at their CAM rate through K rsu_node processes sharded by tiles on one mosquitto, on this machine.

World: vehicles in a square of 2h (``--half-side`` h, 480 m), each seeing its M nearest true objects
(a density of 50 within 60 m), cut into four tiles of h x h owned by K real rsu_node processes
(K = 1, 2 or 4; each its own ROS master,
signatures required, a fixed 10 Hz cycle). Each vehicle's speed is drawn from 0-15 m/s and it
sends at the steady CAM rate of the OBU's rate policy for that speed (``--rate`` R: all at R Hz
instead), its list signed once and published to every tile within ``share_radius_m`` (as
obu_link_node does). The lists are built and signed before the run (stamped with the time they
are due) by one sender process that publishes them through one broker connection. This process
receives every RSU downlink (``v2x/+/down/+``, one broker connection) and finds in each list the
marker object of the vehicle's own list (a source id), as ``bench_rsu_node.py`` does.

Figures (over ``--duration`` s after ``--warmup`` s): end-to-end latency (a vehicle list's stamp ->
its marker back at the vehicle: up through the broker, verification, the wait for the next cycle,
the cycle, the downlink through the broker) p50 / p99; RSU cycle time (cycle stamp -> the last
downlink of that cycle received) per RSU and cycles missed; CPU of every process; the lists whose
marker never came back.

Run:  cd /work/main && source build/ws/devel/setup.bash &&
      /usr/bin/python3 test/bench/bench_mqtt_load.py --vehicles 1000 --objects 50 --rsus 4
      (--rate R: every vehicle at R Hz; --duration 10 --warmup 5 --seed 1)
Compare with the direct UDP link and one RSU: test/bench/bench_rsu_node.py --loads VxM --rate R.
"""

import argparse
import json
import math
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_rsu_node import MARKER_BASE, PCT, children_cpu_seconds, cpu_seconds, marker_records, markers  # noqa: E402
from v2x_perception.link import compact_codec, envelope, mqtt, security  # noqa: E402
from v2x_perception.link.envelope import HEADER_BYTES, MsgType  # noqa: E402
from v2x_perception.link.tiles import TileGrid  # noqa: E402

RSU_BASE = 100000  # RSU station ids: RSU_BASE + k
RANGE_M = 60.0
#: True objects per m^2: a vehicle has about M of them within RANGE_M when M = 50.
DENSITY = 50.0 / (math.pi * RANGE_M ** 2)


def make_world(rng, n_vehicles, half_side_m):
    """Vehicles uniformly in [-h, h]^2, true objects over [-h - R, h + R]^2 (pedestrians, cyclists,
    cars)."""
    h = half_side_m + RANGE_M
    n_true = int(DENSITY * (2 * h) ** 2)
    truth_pos = rng.uniform(-h, h, (n_true, 2))
    truth_vel = rng.normal(0, 1.0, (n_true, 2))
    truth_cls = rng.choice([1, 2, 3], n_true, p=[0.5, 0.2, 0.3])
    vehicles = rng.uniform(-half_side_m, half_side_m, (n_vehicles, 2))
    yaws = rng.uniform(-math.pi, math.pi, n_vehicles)
    return truth_pos, truth_vel, truth_cls, vehicles, yaws


def tiling(k, half_side_m):
    """Four tiles over the vehicles' square, owned by K RSUs: (grid, owned tile names per RSU)."""
    grid = TileGrid(half_side_m, -half_side_m, -half_side_m)
    tiles = ['x0y0', 'x1y0', 'x0y1', 'x1y1']
    if k not in (1, 2, 4):
        raise ValueError('--rsus must be 1, 2 or 4')
    return grid, [tiles[i::k] for i in range(k)]


def cam_rates(speeds):
    from v2x_perception.obu.rate_policy import steady_rate_hz

    grid = np.arange(0.0, 15.5, 0.5)
    rates = np.array([max(steady_rate_hz(v), 1.0) for v in grid])
    return np.interp(speeds, grid, rates)


def sender(args):
    """The vehicles: every list built and signed first, then published when due."""
    import paho.mqtt.client as paho
    from v2x_perception.v2x.objects import EgoState, StationType

    rng = np.random.default_rng(args.seed)
    truth_pos, truth_vel, truth_cls, obus, yaws = make_world(rng, args.vehicles, args.half_side)
    speeds = rng.uniform(0.0, 15.0, args.vehicles)
    rates = np.full(args.vehicles, args.rate) if args.rate > 0 else cam_rates(speeds)
    grid, _ = tiling(args.rsus, args.half_side)
    type_hash = int(compact_codec.MD5SUM[:8], 16)
    m = args.objects - 1
    vehicles = []
    for s in range(args.vehicles):
        sid = s + 1
        near = np.argsort(np.hypot(*(truth_pos - obus[s]).T))[:m]
        var = rng.uniform(0.05, 0.3, m)
        records = marker_records(sid, near, truth_cls, truth_vel, var)
        records['x'][-1], records['y'][-1] = obus[s] + (1.0, 0.0)  # the marker, next to the vehicle
        ego = EgoState(position=obus[s], yaw=float(yaws[s]))
        head_tail = compact_codec.encode_head(0, 0, 'map', sid, int(StationType.PASSENGER_CAR), ego)[12:]
        topics = [mqtt.up_topic('v2x', t, sid) for t in grid.tiles_within(*obus[s], args.share_radius)]
        signer = security.Signer.from_file(security.private_key_path(args.keys, sid))
        vehicles.append((sid, truth_pos[near], truth_vel[near], np.sqrt(var)[:, None], records, signer,
                         head_tail, topics, rng.uniform(0.0, 1.0)))
    schedule = []  # (due offset, vehicle, list number)
    for s, rate in enumerate(rates):
        phase = vehicles[s][-1]
        n = 0
        while (n + phase) / rate < args.seconds:
            schedule.append(((n + phase) / rate, s, n))
            n += 1
    schedule.sort()

    def message(t, s, n, start):
        sid, p0, v0, std, records, signer, head_tail, topics, _ = vehicles[s]
        records['x'][:-1], records['y'][:-1] = (p0 + v0 * t + rng.normal(0, 1, p0.shape) * std).T
        records['object_id'][-1] = MARKER_BASE + n
        secs, nsecs = divmod(int(round((start + t) * 1e9)), 10 ** 9)
        records['secs'], records['nsecs'] = secs, nsecs
        payload, = compact_codec.encode_segments(struct.pack('<3I', 0, secs, nsecs) + head_tail, records,
                                                 None, 64000)
        return envelope.encode(envelope.Envelope(
            msg_type=MsgType.OBJECT_LIST_UP, station_id=sid, sequence=n + 1, timestamp_ns=secs * 10 ** 9 + nsecs,
            payload=payload, destination_id=0, type_hash=type_hash), signer)

    t0 = time.perf_counter()
    for t, s, n in schedule[:200]:
        message(t, s, n, 0.0)
    cost = (time.perf_counter() - t0) / min(200, len(schedule))
    start = time.time() + 2.0 + 1.3 * cost * len(schedule)
    ready = [message(t, s, n, start) for t, s, n in schedule]
    if args.transport == 'udp':  # one socket for all: the RSU answers the obu_addresses
        from v2x_perception.link.transport import UdpEndpoint

        udp, rsu = UdpEndpoint('127.0.0.1', 0), ('127.0.0.1', args.broker_port)

        def publish(_topic, data):
            udp.send(data, rsu)
    else:
        client = paho.Client()
        client.connect('127.0.0.1', args.broker_port)
        client.loop_start()

        def publish(topic, data):
            client.publish(topic, data, qos=0)
    print('start %r lists %d rate_mean %.2f topics_mean %.2f' % (
        start, len(schedule), float(np.mean(rates)), float(np.mean([len(v[7]) for v in vehicles]))), flush=True)
    sent = {}
    late = []
    for k, (t, s, n) in enumerate(schedule):
        wait = start + t - time.time()
        if wait > 0:
            time.sleep(wait)
        now = time.time()
        late.append(now - start - t)
        for topic in vehicles[s][7] if args.transport == 'mqtt' else vehicles[s][7][:1]:
            publish(topic, ready[k])
        sent.setdefault(vehicles[s][0], []).append((n, now))
        ready[k] = None
    time.sleep(0.5)
    if args.transport == 'mqtt':
        client.loop_stop()
    with open(args.out, 'w') as f:
        json.dump({'sent': sent, 'late_ms': (np.percentile(late, PCT) * 1e3).tolist()}, f)


def measure(args):
    import paho.mqtt.client as paho
    from v2x_perception.testing.broker import Mosquitto
    from v2x_perception.testing.multimaster import Harness

    tmp = tempfile.mkdtemp(prefix='bench_mqtt_')
    keys = os.path.join(tmp, 'keys')
    grid, owned = tiling(args.rsus, args.half_side)
    rsu_ids = [RSU_BASE + k for k in range(args.rsus)]
    for sid in rsu_ids + list(range(1, args.vehicles + 1)):
        security.generate_station_key(keys, sid)
    broker = Mosquitto(os.path.join(tmp, 'broker'))
    h = Harness(tmp)
    snd = None
    lock = threading.Lock()
    back, cycles, received = {}, {}, [0]

    def on_datagram(data):
        t = time.time()
        if len(data) < HEADER_BYTES + 12:
            return
        head = envelope.HEADER.unpack_from(data)
        if head[2] != MsgType.OBJECT_LIST_DOWN:
            return
        rsu, sid = head[5], head[6]  # sender, destination
        _, secs, nsecs = struct.unpack_from('<3I', data, HEADER_BYTES)
        with lock:
            received[0] += 1
            c = cycles.setdefault((rsu, secs + nsecs * 1e-9), [t, 0])
            c[0] = max(c[0], t)
            c[1] += 1
            for n in markers(data, sid):
                back.setdefault((sid, n), t)

    udp = args.transport == 'udp'
    if udp:
        from v2x_perception.link.transport import UdpEndpoint
        from v2x_perception.testing.multimaster import free_port

        rsu_port = free_port(socket.SOCK_DGRAM)
        inbox = UdpEndpoint('127.0.0.1', 0)
        stop = threading.Event()

        def receive():
            while not stop.is_set():
                got = inbox.recv(0.2)
                if got is not None:
                    on_datagram(got[0])

        receiver = threading.Thread(target=receive, daemon=True)
        receiver.start()
    else:
        receiver = paho.Client()
        receiver.on_message = lambda _c, _u, msg: on_datagram(msg.payload)
        receiver.connect('127.0.0.1', broker.port)
        receiver.subscribe('v2x/+/down/+', qos=0)
        receiver.loop_start()
    try:
        pids = []
        for k, sid in enumerate(rsu_ids):
            uri = h.master()
            params = {'station_id': sid, 'private_key': security.private_key_path(keys, sid), 'trust_store': keys,
                      'cycle_hz': 10.0, 'cycle_on_arrival': False, 'expiry_s': 1.0,
                      'range': {'default': {'radius_m': RANGE_M}}, 'send_signal_state': False}
            if udp:
                params.update(bind_address='127.0.0.1', port=rsu_port, obu_addresses={
                    str(v): '127.0.0.1:%d' % inbox.address[1] for v in range(1, args.vehicles + 1)})
            else:
                params.update(transport='mqtt', broker_port=broker.port, areas=owned[k], tile_size_m=grid.size_m,
                              tile_origin_m=list(grid.origin), share_radius_m=args.share_radius)
            proc = h.node('rsu_node', 'rsu', uri, params)
            pids.append(proc.pid)
            h.probe('rsu%d' % k, uri, [('/diagnostics', 'DiagnosticArray')])
        up = set()
        for rec in h.records(90.0):
            if rec['probe'].startswith('rsu') and (udp or rec['status'][0]['values'].get('broker_connected') == '1'):
                up.add(rec['probe'])
            if len(up) == args.rsus:
                break
        h.check_alive()
        if len(up) < args.rsus:
            raise RuntimeError('RSUs connected to the broker: %s of %d' % (sorted(up), args.rsus))
        out = os.path.join(tmp, 'sent.json')
        snd = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--sender', '--keys', keys,
                                '--broker-port', str(rsu_port if udp else broker.port), '--seconds', repr(args.warmup + args.duration),
                                '--out', out, '--vehicles', str(args.vehicles), '--objects', str(args.objects),
                                '--rsus', str(args.rsus), '--rate', str(args.rate), '--seed', str(args.seed),
                                '--share-radius', str(args.share_radius), '--half-side', str(args.half_side),
                                '--transport', args.transport],
                               stdout=subprocess.PIPE, text=True)
        line = snd.stdout.readline()
        if not line.startswith('start '):
            raise RuntimeError('the sender did not start (%r)' % line)
        fields = line.split()
        start = float(fields[1])
        info = dict(zip(fields[2::2], fields[3::2]))
        t_measure, t_end = start + args.warmup, start + args.warmup + args.duration

        def cpu():
            names = ['rsu_node x%d' % args.rsus, 'their link processes', 'mosquitto', 'sender', 'receiver']
            values = [sum(cpu_seconds(p) for p in pids), sum(children_cpu_seconds(p) for p in pids),
                      cpu_seconds(broker.proc.pid), cpu_seconds(snd.pid), cpu_seconds(os.getpid())]
            return names, values, time.time()

        while time.time() < t_measure:
            time.sleep(0.05)
        _, c0, w0 = cpu()
        while time.time() < t_end:
            time.sleep(0.05)
        names, c1, w1 = cpu()
        time.sleep(1.0)
        snd.wait(timeout=120)
        with open(out) as f:
            report = json.load(f)
        diags = {}
        for rec in h.records(1.5):
            if rec['probe'].startswith('rsu'):
                diags[rec['probe']] = rec['status'][0]['values']
        h.check_alive()
    finally:
        if udp:
            stop.set()
            receiver.join()
            inbox.close()
        else:
            receiver.loop_stop()
        if snd is not None and snd.poll() is None:
            snd.kill()
            snd.wait()
        h.close()
        broker.close()
        shutil.rmtree(tmp, ignore_errors=True)
    with lock:
        latency, lists = [], 0
        for sid, items in report['sent'].items():
            for n, t in items:
                if t_measure <= t < t_end - 1.0:
                    lists += 1
                    if (int(sid), n) in back:
                        latency.append((back[(int(sid), n)] - t) * 1e3)
        per_rsu = {}
        for (rsu, stamp), (t, count) in cycles.items():
            if t_measure <= stamp < t_end:
                per_rsu.setdefault(rsu, []).append((stamp, (t - stamp) * 1e3))
    missed = 0
    for rsu, items in per_rsu.items():
        stamps = np.sort([s for s, _ in items])
        gaps = np.diff(stamps) / 0.1
        missed += int(sum(max(int(round(g)) - 1, 0) for g in gaps if g > 1.5))
    cycle_ms = np.array([ms for items in per_rsu.values() for _, ms in items])
    wall = w1 - w0
    return {'latency_ms': np.array(latency), 'lists': lists, 'cycle_ms': cycle_ms, 'missed': missed,
            'cycles': {r - RSU_BASE: len(v) for r, v in sorted(per_rsu.items())},
            'cpu': {n: 100.0 * (b - a) / wall for n, a, b in zip(names, c0, c1)}, 'info': info,
            'late_ms': report['late_ms'], 'diags': diags, 'received': received[0]}


def owned_tiles(args):
    return tiling(args.rsus, args.half_side)[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument('--vehicles', type=int, default=1000)
    ap.add_argument('--objects', type=int, default=50)
    ap.add_argument('--rsus', type=int, default=4, help='1, 2 or 4 RSU processes (tiles)')
    ap.add_argument('--transport', choices=('mqtt', 'udp'), default='mqtt',
                    help='udp: the same load over direct UDP to one RSU (the reference)')
    ap.add_argument('--rate', type=float, default=0.0, help='every vehicle at this rate [Hz]; 0 = CAM rate')
    ap.add_argument('--share-radius', type=float, default=110.0,
                    help='vehicles publish to every tile within this distance [m]')
    ap.add_argument('--half-side', type=float, default=480.0,
                    help='vehicles in [-h, h]^2 [m], four tiles of h x h')
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--warmup', type=float, default=5.0)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--sender', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--keys', help=argparse.SUPPRESS)
    ap.add_argument('--broker-port', type=int, help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=float, help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.transport == 'udp':
        args.rsus = 1
    if args.sender:
        return sender(args)
    from v2x_perception.testing.broker import mosquitto_path
    from v2x_perception.testing.multimaster import DEVEL_SETUP

    if not os.path.exists(DEVEL_SETUP) or mosquitto_path() is None:
        print('skipped: needs the built workspace (make build) and mosquitto')
        return
    print('command: /usr/bin/python3 test/bench/bench_mqtt_load.py ' + ' '.join(sys.argv[1:]))
    r = measure(args)

    def fmt(a):
        return 'p50 %7.1f  p95 %7.1f  p99 %7.1f  max %7.1f' % tuple(np.percentile(a, PCT)) if len(a) else '-'

    print('--- %d vehicles x %d objects, %s, %s, %d cores' % (
        args.vehicles, args.objects, 'CAM rates (mean %s Hz)' % r['info'].get('rate_mean') if args.rate <= 0
        else '%.0f Hz' % args.rate, 'direct UDP to one RSU' if args.transport == 'udp' else
        '%d RSU process(es) on one mosquitto' % args.rsus, os.cpu_count()))
    print('lists published: %s in all, each to %s tiles on average; downlink lists received %d' % (
        r['info'].get('lists'), r['info'].get('topics_mean'), r['received']))
    print('end-to-end lat. [ms] %s  (vehicle list stamp -> its marker back at the vehicle)' % fmt(r['latency_ms']))
    print('RSU cycle time  [ms] %s  (cycle stamp -> its last downlink received), cycles per RSU %s, missed %d' % (
        fmt(r['cycle_ms']), r['cycles'], r['missed']))
    print('CPU [% of a core]: ' + ', '.join('%s %.0f' % kv for kv in r['cpu'].items()) +
          '; sender lateness p99 %.1f ms' % r['late_ms'][2])
    lost = r['lists'] - len(r['latency_ms'])
    print('lists whose marker never came back: %d of %d (superseded before a cycle, or dropped)' % (lost, r['lists']))
    for k, v in sorted(r['diags'].items()):
        print('%s (tiles %s): accepted %s, missed_cycles %s (since its start), superseded %s, not_home_lists %s' % (
            k, ' '.join(owned_tiles(args)[int(k[3:])]), v.get('accepted'), v.get('missed_cycles'),
            v.get('superseded_lists'), v.get('not_home_lists')))
    p99 = np.percentile(r['latency_ms'], 99) if len(r['latency_ms']) else float('inf')
    print('goal (p99 end to end <= 300 ms, no cycle missed): %s' % (
        'met' if p99 <= 300.0 and r['missed'] == 0 else 'NOT met'))


if __name__ == '__main__':
    main()

#!/usr/bin/python3
"""Benchmark (not a test): a flood of forged datagrams against a receiving link (issue 18).

A receiver (SecureLink, as the RSU's link process polls it) gets a vehicle's signed lists at 10 Hz
over loopback UDP, first alone, then while another process sends forged datagrams (a trusted
station id, fresh timestamps, new sequences, addressed to the receiver, a wrong signature: every
cheap check passes, only the signature fails) at ``--rate`` per second. Printed: the delay of the
valid lists (send -> accepted) without and with the flood, with the per-source budget of failed
verifications (FailureBudget, the default) and, as the reference in the same run, without it.
Goal: with the budget the flood delays valid lists by less than one RSU cycle (100 ms).

Run:  cd /work/main && PYTHONPATH=src /usr/bin/python3 test/bench/bench_forged_flood.py
      (options: --rate 20000 --seconds 5)
"""

import argparse
import multiprocessing
import os
import struct
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'src'))

from v2x_perception.link import security  # noqa: E402
from v2x_perception.link.envelope import (HEADER, MAGIC, SIG_ALG_ECDSA_P256_SHA256,  # noqa: E402
                                         VERSION, MsgType, SecurityPolicy)
from v2x_perception.link.transport import FailureBudget, SecureLink, UdpEndpoint  # noqa: E402

RSU, VEHICLE, CLAIMED = 1000, 1, 2
CYCLE_S = 0.1


def flood(address, rate, seconds, ready, sent, bad_sig):
    """Forged datagrams at ``rate`` per second for ``seconds`` (own process). ``bad_sig`` is a real
    signature of the claimed station over other bytes: it costs a full verification to refute
    (an all-zero one would be refused at once, r = s = 0 being out of range)."""
    ep = UdpEndpoint('127.0.0.1', 0)
    payload = b'x' * 200
    ready.set()
    t0 = time.monotonic()
    n, seq = 0, 10**12
    while True:
        elapsed = time.monotonic() - t0
        if elapsed >= seconds:
            break
        due = int(elapsed * rate)
        now = time.time_ns()
        while n < due:
            seq += 1
            head = HEADER.pack(MAGIC, VERSION, int(MsgType.OBJECT_LIST_UP), 0, 1, CLAIMED, RSU,
                               seq, now, 0, len(payload))
            try:
                ep.send(head + payload + bytes((SIG_ALG_ECDSA_P256_SHA256,)) + bad_sig, address)
            except OSError:
                pass
            n += 1
        time.sleep(0.001)
    sent.value = n


def run(keys, rate, seconds, budget):
    """(delays [s] of the valid lists in the flood phase, in the quiet phase, counters, forged sent)."""
    rx = SecureLink(UdpEndpoint('127.0.0.1', 0), RSU, None,
                    SecurityPolicy(security.TrustStore.load(keys), own_station_id=RSU,
                                   started_ns=time.time_ns() - 60 * 10**9))
    rx.failure_budget = FailureBudget() if budget else FailureBudget(rate_per_s=1e12, burst=1e12)
    tx = SecureLink(UdpEndpoint('127.0.0.1', 0), VEHICLE,
                    security.Signer.from_file(security.private_key_path(keys, VEHICLE)),
                    SecurityPolicy(security.TrustStore()))
    delays = {'quiet': [], 'flood': []}
    phase = ['quiet']
    stop = threading.Event()

    def vehicle():
        while not stop.is_set():
            tx.send(MsgType.OBJECT_LIST_UP, [struct.pack('>q', time.time_ns()) + b'v' * 300],
                    rx.endpoint.address, RSU)
            stop.wait(CYCLE_S)

    threading.Thread(target=vehicle, daemon=True).start()
    sent = multiprocessing.Value('q', 0)
    ready = multiprocessing.Event()
    proc = None
    t_end = time.monotonic() + 2.0 + seconds + 1.0
    while time.monotonic() < t_end:
        if proc is None and time.monotonic() > t_end - seconds - 1.0:
            claimed = security.Signer.from_file(security.private_key_path(keys, CLAIMED))
            proc = multiprocessing.Process(target=flood, args=(rx.endpoint.address, rate, seconds,
                                                               ready, sent, claimed.sign(b'other')))
            proc.start()
            ready.wait(5.0)
            phase[0] = 'flood'
        for envs, _ in rx.poll(0.02):
            t_sent = struct.unpack_from('>q', envs[0].payload)[0]
            delays[phase[0]].append((time.time_ns() - t_sent) * 1e-9)
    stop.set()
    proc.join(10.0)
    return delays['quiet'], delays['flood'], rx.policy.snapshot(), sent.value


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * (len(v) - 1) + 0.5))] if v else float('nan')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rate', type=float, default=20000.0, help='forged datagrams per second')
    ap.add_argument('--seconds', type=float, default=5.0, help='flood duration [s]')
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='v2x_flood_') as keys:
        for sid in (RSU, VEHICLE, CLAIMED):
            security.generate_station_key(keys, sid)
        print('| receiver | forged sent | verified (forged) | dropped unverified | valid lists quiet '
              '/ flood | delay quiet p50 / max [ms] | delay flood p50 / max [ms] |')
        print('|---|---|---|---|---|---|---|')
        results = {}
        for name, budget in (('with the per-source budget', True), ('without it (reference)', False)):
            quiet, flooded, c, n = run(keys, args.rate, args.seconds, budget)
            results[name] = (quiet, flooded)
            print('| %s | %d | %d | %d | %d / %d | %.1f / %.1f | %.1f / %.1f |' % (
                name, n, c['forged'], c['verify_budget'], len(quiet), len(flooded),
                1e3 * pct(quiet, 0.5), 1e3 * max(quiet, default=float('nan')),
                1e3 * pct(flooded, 0.5), 1e3 * max(flooded, default=float('nan'))))
        quiet, flooded = results['with the per-source budget']
        _, reference = results['without it (reference)']
        worst = max(flooded, default=float('inf'))
        print('with the budget the worst delay of a valid list during the flood is %.1f ms (goal: '
              'under one cycle, %.0f ms; %.0fx less than without the budget), every list arrived: %s'
              % (1e3 * worst, 1e3 * CYCLE_S, max(reference, default=float('nan')) / worst,
                 len(flooded) >= args.seconds / CYCLE_S))
        return 0


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/python3
"""Load benchmark of the RSU core (not a test): N OBUs x M objects each at R Hz.

Each cycle: every OBU's list (stamped at a random time within the last period, as lists arrive
asynchronously) is stored, then one RSU cycle runs fusion (prediction to a common stamp,
KD-tree + chi-square gating, association, Covariance Intersection, stable ids) and the polar
range filter plus the local-frame conversion for every vehicle. Prints per-cycle time
percentiles and the end-to-end latency (list stamp -> filtered lists ready) percentiles.

Run:  cd /work/main && PYTHONPATH=src /usr/bin/python3 test/bench/bench_rsu.py
      (options: --obus 100 --objects 200 --rate 10 --cycles 50 --seed 1 --runs 1;
       --runs 5 reports the median of five runs' percentiles)
"""

import argparse
import math
import os
import sys
import time

# One BLAS thread: the RSU's arrays are tiny 2x2 stacks, and idle BLAS threads spinning on the
# second core cost more than they bring (process CPU time was 50 % above wall time without it).
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'src'))

from v2x_perception.v2x.batch import ObjectBatch  # noqa: E402
from v2x_perception.rsu.fusion import Fuser, FusionConfig, StationStore  # noqa: E402
from v2x_perception.rsu.polar_filter import (RangeModel, localise_flat,  # noqa: E402
                                             select_flat)
from v2x_perception.v2x.objects import EgoState  # noqa: E402


def make_world(rng, n_obus, n_objects):
    """Vehicles and true objects in a square sized so each vehicle sees about n_objects."""
    density = 1.0 / 60.0  # objects per m^2
    radius = 60.0
    n_true = int(density * (2 * 300) ** 2)
    truth_pos = rng.uniform(-300, 300, (n_true, 2))
    truth_vel = rng.normal(0, 1.0, (n_true, 2))
    truth_cls = rng.choice([1, 2, 3], n_true, p=[0.5, 0.2, 0.3])
    obus = rng.uniform(-240, 240, (n_obus, 2))
    yaws = rng.uniform(-math.pi, math.pi, n_obus)
    return truth_pos, truth_vel, truth_cls, obus, yaws, radius


def obu_list(rng, station, t, obu_pos, truth, n_objects):
    truth_pos, truth_vel, truth_cls = truth
    d = np.hypot(*(truth_pos - obu_pos).T)
    near = np.argsort(d)[:n_objects]  # the n nearest true objects are "detected"
    n = len(near)
    var = rng.uniform(0.05, 0.3, n)
    cov = np.eye(2)[None] * var[:, None, None]
    return ObjectBatch(
        station=np.full(n, station, dtype=np.int64), object_id=near.astype(np.int64),
        stamp=np.full(n, t), cls=truth_cls[near].astype(np.int64), cls_conf=np.full(n, 0.9),
        pos=truth_pos[near] + truth_vel[near] * (t - T0) + rng.normal(0, 1, (n, 2)) *
        np.sqrt(var)[:, None],
        pos_cov=cov, vel=truth_vel[near] + rng.normal(0, 0.2, (n, 2)),
        vel_cov=np.eye(2)[None].repeat(n, 0) * 0.04, yaw=np.zeros(n), z=np.zeros(n),
        dims=np.ones((n, 3)), sensors=np.full(n, 4, dtype=np.int64), existence=np.full(n, 0.9))


T0 = 1000.0


def run(args, seed):
    """One measurement: ``args.cycles`` cycles (the first 3 are warm-up). Returns per-cycle
    lists (wall and CPU times in ms, latencies in ms, counts)."""
    rng = np.random.default_rng(seed)
    truth_pos, truth_vel, truth_cls, obus, yaws, radius = make_world(rng, args.obus, args.objects)
    period = 1.0 / args.rate
    fuser = Fuser(FusionConfig(ci_criterion=args.criterion))
    store = StationStore(expiry_s=1.0)
    model = RangeModel(radius, 2 * math.pi)
    out = {k: [] for k in ('fuse', 'filter', 'cycle', 'cpu', 'latency', 'fused', 'sent', 'in')}
    t = T0
    for cycle in range(args.cycles):
        t += period
        # Lists generated at random times within the last period (asynchronous OBUs).
        for s in range(args.obus):
            stamp = t - rng.uniform(0, period)
            store.update(s + 1, stamp, EgoState(position=obus[s], yaw=yaws[s]),
                         obu_list(rng, s + 1, stamp, obus[s], (truth_pos, truth_vel, truth_cls),
                                  args.objects), received_s=stamp)
        stamps = np.array([e.stamp_s for e in store.entries.values()])
        cpu0 = time.process_time()
        wall0 = time.perf_counter()
        store.expire(t)
        objects = store.all_objects()
        fused = fuser.fuse(objects, t)
        wall1 = time.perf_counter()
        vehicles = [(e.ego.position, e.ego.yaw, model) for e in store.entries.values()]
        idx, offsets = select_flat(fused.batch.pos, vehicles)
        local = localise_flat(fused.batch, idx, offsets, vehicles)
        sent = len(local)
        wall2 = time.perf_counter()
        cpu2 = time.process_time()
        if cycle < 3:
            continue  # warm-up (imports, caches)
        out['fuse'].append((wall1 - wall0) * 1e3)
        out['filter'].append((wall2 - wall1) * 1e3)
        out['cycle'].append((wall2 - wall0) * 1e3)
        out['cpu'].append((cpu2 - cpu0) * 1e3)
        # End-to-end: from a list's stamp to the end of the cycle that used it.
        out['latency'].extend(((t - stamps) + (wall2 - wall0)) * 1e3)
        out['fused'].append(len(fused.batch))
        out['sent'].append(sent)
        out['in'].append(len(objects))
    return out


PCT = (50, 95, 99, 100)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument('--obus', type=int, default=100)
    ap.add_argument('--objects', type=int, default=200)
    ap.add_argument('--rate', type=float, default=10.0, help='OBU list rate and RSU cycle [Hz]')
    ap.add_argument('--cycles', type=int, default=50)
    ap.add_argument('--criterion', default='trace', choices=['trace', 'det'])
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--runs', type=int, default=1,
                    help='independent runs (seeds seed, seed+1, ...); figures are the median of\n'
                    'the runs\' percentiles (this VM\'s timings vary by up to 2x)')
    args = ap.parse_args()
    runs = []
    for r in range(args.runs):
        runs.append(run(args, args.seed + r))
        if args.runs > 1:
            res = runs[-1]
            print('run %d: cycle p50 %.1f p99 %.1f ms, CPU p99 %.1f ms' % (
                r + 1, *np.percentile(res['cycle'], [50, 99]), np.percentile(res['cpu'], 99)))

    def pct(key):
        per_run = np.array([np.percentile(res[key], PCT) for res in runs])
        return np.median(per_run, axis=0)

    def fmt(key):
        return 'p50 %7.1f  p95 %7.1f  p99 %7.1f  max %7.1f' % tuple(pct(key))

    res = runs[0]
    print('command: PYTHONPATH=src /usr/bin/python3 test/bench/bench_rsu.py ' +
          ' '.join(sys.argv[1:]))
    print('load: %d OBUs x %d objects at %.0f Hz, %d cycles measured x %d run(s), CI criterion '
          '%s, %d cores' % (args.obus, args.objects, args.rate, len(res['cycle']), args.runs,
                            args.criterion, os.cpu_count()))
    print('input objects per cycle: %d (incl. %d ego states); fused objects: %d; objects sent to '
          'vehicles per cycle: %d' % (np.mean(res['in']), args.obus, np.mean(res['fused']),
                                      np.mean(res['sent'])))
    if args.runs > 1:
        print('figures: median over the runs of each run\'s percentile')
    print('fusion          [ms] ' + fmt('fuse'))
    print('filter + local  [ms] ' + fmt('filter'))
    print('cycle total     [ms] ' + fmt('cycle'))
    print('cycle CPU time  [ms] ' + fmt('cpu') + '  (process CPU; less sensitive to other load)')
    print('end-to-end lat. [ms] ' + fmt('latency') +
          '  (list stamp -> filtered lists ready; includes waiting for the next cycle)')
    budget = 1e3 / args.rate
    p99 = pct('cycle')[2]
    print('keeps up: %s (p99 cycle %.1f ms vs budget %.1f ms: %.0f %% of the budget)' % (
        'yes' if p99 < budget else 'NO', p99, budget, 100.0 * p99 / budget))


if __name__ == '__main__':
    main()

"""``v2x_cooperative_demo``: the paper's system on one machine, each station on its own master.

The scene is ``scenarios/v2x_crossing.yaml``: vehicle A waits before the crossing, a parked van
hides the crossing's south half from it; vehicle B waits in the other lane beyond the crossing.
A pedestrian steps out of a house door and crosses. Each vehicle runs
``launch/v2x_vehicle_sim.launch`` (the real DynamicGridNodelet and OccupancyPredictionNodelet on
its own simulated 2D lidar of the same scene, the OBU node and the signed UDP link), the RSU runs
``rsu_node``; a ``v2x_scene_recorder`` on each vehicle's master records what it perceives.

Two runs of the same scene: ``v2x`` (A, B and the RSU, link on) and ``lidar`` (A alone, link
off). Both vehicles' ``scenario_node`` share one clock: ``~wall_epoch_s`` puts the scene's t = 0
at the same wall instant and ROS time equal to wall time, as GNSS time does on real vehicles.
Then :mod:`.report` computes the metrics and draws the picture.

    v2x_cooperative_demo [--output-dir output] [--keep-logs DIR]
"""

import argparse
import json
import os
import shutil
import socket
import tempfile
import time
import xmlrpc.client

from v2x_perception.link import security
from v2x_perception.testing.multimaster import Harness, free_port

SCENARIO = "v2x_crossing"
RSU_ID, A_ID, B_ID = 1000, 1, 2
A_POSE = [-2.0, -1.2, 0.0]     # x [m], y [m], yaw [deg] in map (the scenario's own ego)
B_POSE = [12.0, 1.5, 180.0]
#: The crossing of the scene (RSU signal optimizer), map [m].
CROSSING = [[7.0, -3.5], [10.0, -3.5], [10.0, 3.5], [7.0, 3.5]]
#: Scenario time of the picture: the pedestrian is on the crossing, hidden from A.
SNAPSHOT_T_S = 5.0


def _subscribed(uri, topics):
    """True when every topic in ``topics`` has a subscriber on master ``uri``."""
    try:
        code, _, state = xmlrpc.client.ServerProxy(uri).getSystemState('/v2x_demo')
    except OSError:
        return False
    subs = {topic: nodes for topic, nodes in state[1]} if code == 1 else {}
    return all(subs.get(t) for t in topics)


def _wait(predicate, timeout_s, what, harness):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        harness.check_alive()
        if predicate():
            return
        time.sleep(0.1)
    raise RuntimeError('%s not ready after %.0f s:\n%s' % (what, timeout_s, harness.log_tails(8)))


def run(mode, out_dir, work, duration_s):
    """One run: ``mode`` "v2x" (A + B + RSU) or "lidar" (A alone). Returns the recording paths."""
    from v2x_perception.sim.scenario import load_scenario
    keys = os.path.join(work, 'keys')
    os.makedirs(keys, exist_ok=True)
    for sid in (RSU_ID, A_ID, B_ID):
        if not os.path.exists(security.private_key_path(keys, sid)):
            security.generate_station_key(keys, sid)
    logs = os.path.join(work, mode)
    os.makedirs(logs, exist_ok=True)
    h = Harness(logs)
    scene = load_scenario(SCENARIO)
    duration_s = duration_s or scene.duration_s
    vehicles = [('A', A_ID, A_POSE)] + ([('B', B_ID, B_POSE)] if mode == 'v2x' else [])
    try:
        port = free_port(socket.SOCK_DGRAM)
        if mode == 'v2x':
            rsu = h.master()
            h.node('rsu_node', 'rsu', rsu, {
                'station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': port,
                'private_key': security.private_key_path(keys, RSU_ID), 'trust_store': keys,
                'crossing_polygon': CROSSING})
        uris = {}
        for name, sid, _ in vehicles:
            uri = h.master()
            uris[name] = uri
            args = ['station_id:=%d' % sid, 'v2x:=%s' % ('true' if mode == 'v2x' else 'false'),
                    'rsu_port:=%d' % port, 'rsu_station_id:=%d' % RSU_ID,
                    'private_key:=%s' % security.private_key_path(keys, sid),
                    'trust_store:=%s' % keys]
            h.roslaunch('vehicle_%s' % name, uri, 'v2x_vehicle_sim.launch', args)
        for name, _, _ in vehicles:
            topics = ['/scan', '/dynamic_grid'] + (['/tracked_objects', '/obu/object_list']
                                                  if mode == 'v2x' else [])
            _wait(lambda: _subscribed(uris[name], topics), 60.0, 'vehicle %s' % name, h)
        # Recorders first (they must hear the first scan), then the scene on every vehicle at
        # one wall epoch a moment from now.
        epoch = time.time() + 3.0
        outputs = {}
        for name, sid, pose in vehicles:
            prefix = os.path.join(out_dir, '%s_%s_%s' % (SCENARIO, mode, name))
            outputs[name] = prefix
            for ext in ('.json', '.npz'):
                if os.path.exists(prefix + ext):
                    os.remove(prefix + ext)
            # B's recorder keeps only what B sends (the report needs no more of it): B's
            # prediction, unsubscribed, then costs the machine nothing.
            h.node('v2x_scene_recorder', 'scene_recorder', uris[name], {
                'output_prefix': prefix, 'end_time_s': epoch + duration_s - 0.1,
                'epoch_s': epoch, 'snapshot_t_s': SNAPSHOT_T_S, 'record_perception': name == 'A'})
        for name, _, _ in vehicles:
            _wait(lambda: _subscribed(uris[name], ['/ground_truth', '/predicted_occupancy']
                                      if name == 'A' else ['/ground_truth', '/obu/object_list']),
                  30.0, 'recorder of %s' % name, h)
        if time.time() > epoch - 0.5:
            raise RuntimeError('start-up took longer than the scene\'s lead time')
        for name, sid, pose in vehicles:
            h.node('scenario_node', 'scenario_node', uris[name], {
                'scenario': SCENARIO, 'ego_pose': pose, 'wall_epoch_s': epoch,
                'duration_s': duration_s, 'publish_global_odom': True, 'progress_period_s': 100.0})
        print('v2x_cooperative_demo: run "%s": %s, scene starts at wall %.1f, %.0f s'
              % (mode, ', '.join('vehicle %s (station %d)' % (n, s) for n, s, _ in vehicles)
                 + (' and the RSU (station %d), one ROS master each' % RSU_ID
                    if mode == 'v2x' else ', link off'), epoch, duration_s), flush=True)
        deadline = epoch + duration_s + 30.0
        while not all(os.path.exists(p + '.json') for p in outputs.values()):
            if time.time() > deadline:
                raise RuntimeError('recorders did not finish:\n%s' % h.log_tails(8))
            h.check_alive()
            time.sleep(0.2)
        return outputs
    finally:
        h.close()


def main(argv=None):
    ap = argparse.ArgumentParser(prog='v2x_cooperative_demo', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--output-dir', default='output', help='where the JSON and PNG go')
    ap.add_argument('--duration', type=float, default=0.0,
                    help='scene duration [s] (default: the scenario\'s)')
    ap.add_argument('--keep-logs', default='', help='keep the node logs in this directory')
    ap.add_argument('--check', action='store_true', help='exit status 1 if a goal is missed')
    args = ap.parse_args(argv)
    from v2x_perception.coop import report
    os.makedirs(args.output_dir, exist_ok=True)
    work = args.keep_logs or tempfile.mkdtemp(prefix='v2x_coop_')
    try:
        runs = {mode: run(mode, args.output_dir, work, args.duration) for mode in ('lidar', 'v2x')}
        metrics = report.evaluate(runs)
        path = os.path.join(args.output_dir, '%s_v2x.json' % SCENARIO)
        with open(path, 'w') as f:
            json.dump(metrics, f, indent=2)
        report.render(runs, metrics, os.path.join(args.output_dir, '%s_v2x.png' % SCENARIO))
        print(report.summary(metrics))
        print('v2x_cooperative_demo: %s, %s_v2x.png' % (path, SCENARIO))
        return 1 if args.check and not metrics['goals_met'] else 0
    finally:
        if not args.keep_logs:
            shutil.rmtree(work, ignore_errors=True)

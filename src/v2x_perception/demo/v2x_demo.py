"""``v2x_demo``: the crossing demo headless, one ROS master per station (as in the field).

Generates demo keys into a temporary directory (deleted afterwards), starts the RSU and three
vehicles (OBU link + synthetic perception), each station on its own ``rosmaster``, and prints
what the occluded vehicle 1 learns: the pedestrian (with the fusing vehicles' source ids), its
advisories and the signal. Vehicle 1 approaches the crossing; the pedestrian waits behind the
parked truck, then crosses.

    v2x_demo [--duration 20] [--loss 0.1]
"""

import argparse
import tempfile
import time

from v2x_perception.link import security
from v2x_perception.testing.multimaster import Harness, free_port
from v2x_perception.testing.lossy_relay import LossyRelay

RSU_ID = 1000


def main(argv=None):
    ap = argparse.ArgumentParser(prog='v2x_demo', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=20.0, help='run time [s]')
    ap.add_argument('--loss', type=float, default=0.1, help='datagram loss per direction')
    ap.add_argument('--speed', type=float, default=6.0, help='vehicle 1 speed [m/s]')
    ap.add_argument('--pedestrian-delay', type=float, default=4.0,
                    help='time the pedestrian waits at the kerb [s]')
    args = ap.parse_args(argv)
    import socket

    with tempfile.TemporaryDirectory(prefix='v2x_demo_') as tmp:
        keys = tmp + '/keys'  # demo keys: generated now, deleted with the directory
        for sid in (RSU_ID, 1, 2, 3):
            security.generate_station_key(keys, sid)
        h = Harness(tmp)
        relays = []
        try:
            port = free_port(socket.SOCK_DGRAM)
            rsu = h.master()
            h.node('rsu_node', 'rsu', rsu, {
                'station_id': RSU_ID, 'bind_address': '127.0.0.1', 'port': port,
                'private_key': security.private_key_path(keys, RSU_ID), 'trust_store': keys})
            h.probe('rsu_probe', rsu, [('/rsu/signal_state', 'SignalState')])
            t0 = time.time()
            for k, sid in enumerate((1, 2, 3)):
                relay = LossyRelay(('127.0.0.1', port), loss=args.loss, duplicate=0.05,
                                   reorder=0.1, seed=k)
                relays.append(relay)
                uri = h.master()
                h.node('obu_link_node', 'obu_link', uri, {
                    'station_id': sid, 'rsu_port': relay.address[1], 'rsu_station_id': RSU_ID,
                    'bind_address': '127.0.0.1', 'trust_store': keys,
                    'private_key': security.private_key_path(keys, sid)})
                h.node('synthetic_obu', 'perception', uri, {
                    'vehicle_index': k, 'station_id': sid, 't0': t0,
                    'pedestrian_delay_s': args.pedestrian_delay, 'vehicle1_speed_mps': args.speed})
                if sid == 1:
                    h.probe('vehicle1', uri, [('/rsu/objects', 'V2XObjectList'),
                                              ('/rsu/advisory', 'Advisory')])
            print('v2x_demo: RSU + 3 vehicles, one ROS master each, UDP via lossy relays '
                  '(loss %.0f %%); logs in %s' % (args.loss * 100, tmp))
            last = {}
            for rec in h.records(args.duration):
                t = rec['t'] - t0
                if rec['probe'] == 'rsu_probe':
                    line = 'signal %s: %s' % (('VEHICLE_GREEN', 'VEHICLE_YELLOW',
                                                'PEDESTRIAN_WALK', 'PEDESTRIAN_CLEARANCE')
                                               [rec['phase']], rec['reason'])
                    key = 'signal'
                elif rec['type'] == 'V2XObjectList':
                    peds = [o for o in rec['objects'] if o['cls'] == 1]
                    line = 'vehicle 1 knows %d object(s); pedestrian %s' % (
                        len(rec['objects']), ('at (%.1f, %.1f) m ahead/left, from %s' % (
                            peds[0]['x'], peds[0]['y'], ', '.join(peds[0]['src']))
                            if peds else 'unknown'))
                    key = 'objects'
                    line_key = (len(rec['objects']), bool(peds),
                                tuple(peds[0]['src']) if peds else ())
                else:
                    line = 'vehicle 1 advisory %s: %s' % (('PROCEED', 'SLOW_DOWN', 'STOP')
                                                         [rec['action']], rec['reason'])
                    key = 'advisory'
                # Print changes only (the reason's numbers change every cycle: compare prefix).
                ident = line_key if key == 'objects' else line.split(' in ')[0][:60]
                if last.get(key) != ident:
                    last[key] = ident
                    print('%6.2f s  %s' % (t, line))
            h.check_alive()
        finally:
            h.close()
            for r in relays:
                r.close()
    return 0

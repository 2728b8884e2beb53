#!/usr/bin/python3
"""Speed of the scenario simulator (not a test): sim seconds per wall second.

Steps a scenario (default: ``mixed`` with the default SICK LMS1xx-like lidar, 541 beams at
25 Hz) the way ``scenario_node`` does and times three stages per scan:

* ``cast``  -- motion models + exact ray casting + noise/dropouts (:meth:`Simulator.frame`);
* ``msgs``  -- building the LaserScan, GroundTruth and /tf messages;
* ``ser``   -- serialising them (what ``publish()`` costs before the socket).

Prints the time per scan of each stage and the speed factor (sim seconds per wall second) for
``cast`` alone and for ``cast + msgs`` (the issue's figure) and ``cast + msgs + ser``.
Messages need the ROS Python packages (and, for GroundTruth, the built workspace); without them
only ``cast`` is measured, and the script says so.

Run:  cd /work/main && PYTHONPATH=src /usr/bin/python3 test/bench/bench_scenario.py
      (after ``source build/ws/devel/setup.bash`` to include the GroundTruth message;
      options: --scenario mixed --duration 20 --repeat 3)
"""

import argparse
import io
import os
import sys
import time

try:  # the built workspace (devel) also provides v2x_perception.msg; prefer it
    import v2x_perception  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "src"))

from v2x_perception.sim.scenario import load_scenario, with_overrides  # noqa: E402
from v2x_perception.sim.simulator import LaserMount, Simulator  # noqa: E402


def _message_builders():
    """Return (build(frame) -> [msgs], note) or (None, reason)."""
    try:
        from v2x_perception.sim.node import (ground_truth_message, scan_message,
                                             stamp_from_seconds, transform_message)
        from tf2_msgs.msg import TFMessage
    except ImportError as err:
        return None, "ROS Python messages unavailable (%s)" % err
    try:
        import v2x_perception.msg  # noqa: F401
        from v2x_perception.msg import GroundTruth  # noqa: F401
        with_gt = True
    except ImportError:
        with_gt = False

    def build(frame, scenario, odom_from_map):
        stamp = stamp_from_seconds(1.0 + frame.t_s)
        tf = TFMessage()
        tf.transforms = [transform_message("map", "odom", scenario.ego.map_to_odom, stamp),
                         transform_message("odom", "base_link",
                                           odom_from_map.compose(frame.ego_pose), stamp)]
        msgs = [tf, scan_message(frame, scenario.lidar, stamp, "laser")]
        if with_gt:
            msgs.append(ground_truth_message(frame.pedestrians, stamp, "map"))
        return msgs

    note = "" if with_gt else " (GroundTruth skipped: source build/ws/devel/setup.bash)"
    return build, note


def run(scenario, repeat):
    build, note = _message_builders()
    best = None
    for _ in range(repeat):
        sim = Simulator(scenario, LaserMount())
        odom_from_map = scenario.ego.map_to_odom.inverse()
        cast_s = msgs_s = ser_s = 0.0
        buffer = io.BytesIO()
        for i in range(sim.num_scans):
            t0 = time.perf_counter()
            frame = sim.frame(sim.scan_time(i))
            t1 = time.perf_counter()
            cast_s += t1 - t0
            if build is None:
                continue
            msgs = build(frame, scenario, odom_from_map)
            t2 = time.perf_counter()
            for msg in msgs:
                buffer.seek(0)
                msg.serialize(buffer)
            t3 = time.perf_counter()
            msgs_s += t2 - t1
            ser_s += t3 - t2
        result = (cast_s, msgs_s, ser_s, sim.num_scans)
        if best is None or sum(result[:3]) < sum(best[:3]):
            best = result
    return best, build is not None, note


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="mixed")
    parser.add_argument("--duration", type=float, default=None, help="sim seconds (default: "
                        "the scenario's duration_s)")
    parser.add_argument("--repeat", type=int, default=3, help="runs; the fastest is reported")
    args = parser.parse_args()
    scenario = with_overrides(load_scenario(args.scenario), duration_s=args.duration)
    lidar = scenario.lidar
    primitives = (len(scenario.world.segments) + len(scenario.world.poles)
                  + len(scenario.pedestrians))
    (cast_s, msgs_s, ser_s, scans), with_msgs, note = run(scenario, args.repeat)
    sim_s = scenario.duration_s
    print("scenario %s: %.1f s sim, %d scans x %d beams at %.0f Hz, %d primitives"
          % (scenario.name, sim_s, scans, lidar.num_beams, lidar.rate_hz, primitives))
    print("  per scan: cast %.3f ms, msgs %.3f ms, serialise %.3f ms"
          % (1e3 * cast_s / scans, 1e3 * msgs_s / scans, 1e3 * ser_s / scans))
    print("  speed factor (sim s per wall s): cast %.1fx" % (sim_s / cast_s))
    if with_msgs:
        print("  speed factor (sim s per wall s): cast + msgs %.1fx%s"
              % (sim_s / (cast_s + msgs_s), note))
        print("  speed factor (sim s per wall s): cast + msgs + serialise %.1fx"
              % (sim_s / (cast_s + msgs_s + ser_s)))
    else:
        print("  messages not measured: %s" % note)
    return 0


if __name__ == "__main__":
    sys.exit(main())

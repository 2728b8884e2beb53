#!/usr/bin/python3
"""What an rviz of the grids receives (not a test): bytes per second of the dynamic grid's four
layers and the predicted grid in the demo scene, full grids after every scan vs. full grids every
5 s with map_msgs/OccupancyGridUpdate in between (full_grid_period_s): one bounding box per scan
(update_band_rows 0, the default) and one per band of 16 rows with changes (update_band_rows 16,
pioneer3dx.launch without move_base). Runs demo.launch three times with topic_bandwidth listening
to every grid topic and its _updates; the reference is the first run.

Run:  source build/ws/devel/setup.bash && /usr/bin/python3 test/bench/bench_grid_bandwidth.py
      [--scenario mixed] [--period 5.0]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

LAYERS = ("prob_grid", "static_grid", "dynamic_grid", "binary_grid", "predicted_grid")


def run(scenario, period, out, band_rows=0):
    path = os.path.join(out, "bandwidth_%g_%d.json" % (period, band_rows))
    env = dict(os.environ, ROS_LOG_DIR=os.path.join(out, "log"), ROS_HOME=os.path.join(out, "home"))
    subprocess.run(["roslaunch", "v2x_perception", "demo.launch", "scenario:=" + scenario, "output_dir:=" + out,
                    "full_grid_period_s:=%g" % period, "update_band_rows:=%d" % band_rows,
                    "bandwidth_output:=" + path],
                   env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(path) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="mixed")
    ap.add_argument("--period", type=float, default=5.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="grid_bandwidth_") as out:
        full = run(args.scenario, 0.0, out)
        boxes = run(args.scenario, args.period, out)
        bands = run(args.scenario, args.period, out, 16)
    print("scene %s, %.1f s of sim time; MB/s of sim time, as received (serialised messages)"
          % (args.scenario, full["duration_s"]))
    print("| topic | full grid every scan | full every %g s + one box per scan | ratio | "
          "+ bands of 16 rows | ratio |" % args.period)
    print("|---|---|---|---|---|---|")
    totals = [0.0, 0.0, 0.0]

    def rate(r, layer):
        return sum(r["topics"][t]["bytes"] for t in (layer, layer + "_updates")) / r["duration_s"]
    for layer in LAYERS:
        a = full["topics"][layer]["bytes"] / full["duration_s"]
        b, c = rate(boxes, layer), rate(bands, layer)
        totals = [totals[0] + a, totals[1] + b, totals[2] + c]
        print("| %s | %.2f | %.3f | %.3f | %.3f | %.3f |" % (layer, a / 1e6, b / 1e6, b / a if a else float("nan"),
                                                           c / 1e6, c / a if a else float("nan")))
    print("| all five | %.2f | %.3f | %.3f | %.3f | %.3f |" % (
        totals[0] / 1e6, totals[1] / 1e6, totals[1] / totals[0], totals[2] / 1e6, totals[2] / totals[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""The DynamicGridNodelet end to end at 50 Hz (not a test; issue 21 item 2): ``tools/soak 1``
drives the real nodelet in a manager with the simulator's 50 Hz lidar on the mixed scene for
60 s, with prob_grid and dynamic_grid subscribed from another process (as an rviz would), and
reads the nodelet's own /diagnostics: processing time per scan from the callback to the outputs
published, p50 / p99 / max over the run (a histogram of 2 % bins), and the scans lost or dropped.
The reference is the scan period (20 ms): p99 as a fraction of it.

Run:  source build/ws/devel/setup.bash && /usr/bin/python3 test/bench/bench_nodelet_50hz.py
"""
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if __name__ == "__main__":
    sys.exit(subprocess.run([os.path.join(REPO, "tools", "soak"), "1"]).returncode)

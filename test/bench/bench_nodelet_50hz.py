#!/usr/bin/python3
"""The DynamicGridNodelet end to end at 50 Hz (not a test; issue 21 item 2): ``tools/soak 1``
drives the real nodelet in a manager with the simulator's 50 Hz lidar on the mixed scene for
60 s, with prob_grid and dynamic_grid (and their ``_updates``) subscribed from another process
(as an rviz would), and reads the nodelet's own /diagnostics: processing time per scan from the
callback to the outputs published, p50 / p99 / max over the run (a histogram of 2 % bins), and
the scans lost or dropped. Runs: the grid alone in the manager with full grids on every scan
(``full_grid_period_s`` 0, the nodelet's default: two 204 kB grids serialised per scan, the
reference) and with map_msgs updates and a full grid every 5 s (pioneer3dx.launch, for a remote
rviz); then the same two with the conversion and the prediction in the manager too (on two
cores they take the CPU the grid's callback would have), with the prediction's 31 layers
(``predicted_occupancy``, 6.3 MB per update) subscribed from another process; and the updates
run with only ``predicted_grid`` subscribed, as an rviz would. The references are the scan
period (20 ms) and the first run.

Run:  source build/ws/devel/setup.bash && /usr/bin/python3 test/bench/bench_nodelet_50hz.py
"""
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if __name__ == "__main__":
    soak = os.path.join(REPO, "tools", "soak")
    runs = [["1", "0", "grid_only"], ["1", "5", "grid_only"], ["1", "0"], ["1", "5"], ["1", "5", "rviz"]]
    sys.exit(max(subprocess.run([soak] + run).returncode for run in runs))

"""soak_monitor's sampling of /proc and its summary (tools/soak)."""
import os
import subprocess
import sys

from v2x_perception.soak_monitor import _stat, launch_processes, summarise


def test_children_are_found_with_their_rss_and_cpu():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)", "__name:=sleeper"])
    try:
        procs = launch_processes(os.getpid())
        assert procs.get("sleeper") == child.pid
        ppid, ticks, rss_kb = _stat(child.pid)
        assert ppid == os.getpid() and ticks >= 0 and rss_kb > 1000
    finally:
        child.kill()
        child.wait()
    assert _stat(child.pid) is None


def test_summary_counts_growth_after_warmup_and_lost_scans():
    rows = [{"wall_s": 10.0, "a.rss_kb": 900, "a.cpu_pct": None, "scans_sent": 500, "grid_received": 450,
               "grid_dropped_for_tf": 0, "grid_rejected": 0},
              {"wall_s": 20.0, "a.rss_kb": 1000, "a.cpu_pct": 10.0, "scans_sent": 1000, "grid_received": 950,
               "grid_dropped_for_tf": 0, "grid_rejected": 0},
              {"wall_s": 30.0, "a.rss_kb": 1010, "a.cpu_pct": 20.0, "scans_sent": 1500, "grid_received": 990,
               "grid_dropped_for_tf": 1, "grid_rejected": 0}]
    s = summarise(rows, 20.0)
    a = s["processes"]["a"]
    assert (a["rss_after_warmup_kb"], a["rss_end_kb"], a["rss_growth_pct"]) == (1000, 1010, 1.0)
    assert a["cpu_mean_pct"] == 15.0
    assert s["scans_lost_before_grid"] == 10  # 1000 sent by the sample before, 990 arrived by the last
    assert (s["grid_dropped_for_tf"], s["grid_dropped_for_tf_after_warmup"]) == (1, 1)
    # The CSV's text gives the same figures.
    text = [{k: str(v) for k, v in r.items()} for r in rows]
    assert summarise(text, 20.0) == s

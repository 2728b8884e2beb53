"""soak_monitor: what a long run of the pipeline costs, sampled every ``~sample_period_s`` wall
seconds (tools/soak, launch/soak.launch).

Per sample, a CSV row: wall and ROS time, each process of the launch (the siblings of this node
under roslaunch, named by their ``__name:=``): RSS [kB] and CPU [% of one core since the last
sample]; scans sent (``scan``, counted as received here), the dynamic grid's received, dropped for
tf and rejected scans (its /diagnostics totals), the prediction's received grids and published
updates. At shutdown, ``<output>.json``: per process the RSS at the first sample after
``~warmup_s`` and at the end, its growth, the mean CPU; the scans lost between the simulator
and the grid. It subscribes ``~prediction_topic`` (``predicted_occupancy``) so that the prediction works as
for a user."""
import csv
import dataclasses
import json
import os
import threading

import rospy
from diagnostic_msgs.msg import DiagnosticArray

from v2x_perception.node_runner import config_from_params, run_node

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024


def _stat(pid):
    """(ppid, utime + stime [ticks], rss [kB]) of a process, or None if it is gone."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return int(fields[1]), int(fields[11]) + int(fields[12]), int(fields[21]) * PAGE_KB


def _name(pid):
    try:
        with open("/proc/%d/cmdline" % pid, "rb") as f:
            args = f.read().decode(errors="replace").split("\0")
    except OSError:
        return None
    for a in args:
        if a.startswith("__name:="):
            return a[len("__name:="):]
    # rosmaster and other scripts without a node name: the script's name, not the interpreter's
    words = [a for a in args if a]
    if len(words) > 1 and os.path.basename(words[0]).startswith("python"):
        return os.path.basename(words[1])
    return os.path.basename(words[0]) if words else None


def summarise(rows, warmup_s):
    """The soak's figures from its samples (the CSV rows, numbers or their text): per process the
    RSS at the first sample after ``warmup_s`` and at the end, its growth, the mean CPU; the scans
    lost between the simulator and the grid, and those dropped for tf or rejected, in all and
    after the warm-up."""
    rows = [{k: (float(v) if isinstance(v, str) and v not in ("", "None") else (None if v in ("", "None") else v))
             for k, v in r.items()} for r in rows]
    if not rows:
        return {"samples": 0}
    names = sorted({k[:-len(".rss_kb")] for r in rows for k in r if k.endswith(".rss_kb")})
    after = [r for r in rows if r["wall_s"] >= warmup_s] or rows[-1:]
    out = {"samples": len(rows), "duration_s": rows[-1]["wall_s"], "warmup_s": warmup_s, "processes": {}}
    for n in names:
        rss = [r.get(n + ".rss_kb") for r in after if r.get(n + ".rss_kb")]
        cpu = [r.get(n + ".cpu_pct") for r in rows if r.get(n + ".cpu_pct") is not None]
        if not rss:
            continue
        out["processes"][n] = {
            "rss_after_warmup_kb": rss[0], "rss_end_kb": rss[-1], "rss_max_kb": max(rss),
            "rss_growth_pct": round(100.0 * (rss[-1] - rss[0]) / rss[0], 2),
            "cpu_mean_pct": round(sum(cpu) / len(cpu), 1) if cpu else None}
    last = rows[-1]
    out["scans_sent"] = int(last["scans_sent"])
    out["grid_received"] = int(last["grid_received"])
    # The grid's totals lag by up to one report (1 s): every scan sent by the previous sample
    # must have reached the grid by this one.
    prev = rows[-2] if len(rows) > 1 else {"scans_sent": 0}
    out["scans_lost_before_grid"] = int(max(0, prev["scans_sent"] - last["grid_received"]))
    for key in ("grid_dropped_for_tf", "grid_rejected"):
        out[key] = int(last[key])
        out[key + "_after_warmup"] = int(last[key] - after[0][key])
    for q in ("p50", "p99", "max"):
        if last.get("grid_processing_%s_ms" % q) is not None:
            out["grid_processing_%s_ms" % q] = last["grid_processing_%s_ms" % q]
    return out


def launch_processes(parent):
    """name -> pid of the processes whose parent is ``parent`` (roslaunch)."""
    out = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(int(entry))
            if st and st[0] == parent:
                name = _name(int(entry))
                if name:
                    out[name] = int(entry)
    return out


@dataclasses.dataclass
class SoakMonitorConfig:
    """The node's private parameters (field = parameter name), checked at start."""

    output: str = ""
    sample_period_s: float = 10.0
    warmup_s: float = 300.0
    #: What it subscribes of the prediction, so that it predicts: the 31 layers
    #: (predicted_occupancy, 6.3 MB per update on the soak's grid) or rviz's one (predicted_grid).
    prediction_topic: str = "predicted_occupancy"

    def __post_init__(self):
        if not self.output:
            raise ValueError("~output (a CSV file name) is required")
        if not self.sample_period_s > 0.0:
            raise ValueError("~sample_period_s must be > 0")


class SoakMonitor:
    def __init__(self):
        cfg = config_from_params(SoakMonitorConfig)
        self.output = cfg.output
        self.period_s = cfg.sample_period_s
        self.warmup_s = cfg.warmup_s
        self.lock = threading.Lock()
        self.scans = 0
        self.diag = {}
        self.parent = os.getppid()
        self.last = {}      # pid -> (wall s, cpu ticks)
        self.rows = []
        rospy.Subscriber("scan", rospy.AnyMsg, self._on_scan, queue_size=200)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self._on_diagnostics, queue_size=50)
        rospy.Subscriber(cfg.prediction_topic, rospy.AnyMsg, lambda _m: None, queue_size=1)
        # A remote subscriber on two of the grid's layers, as an rviz: the grid serialises them
        # (full grids, and their updates where the grid sends them: full_grid_period_s > 0).
        for topic in ("prob_grid", "dynamic_grid", "prob_grid_updates", "dynamic_grid_updates"):
            rospy.Subscriber(topic, rospy.AnyMsg, lambda _m: None, queue_size=1)
        self.file = open(self.output, "w", newline="")
        self.writer = None
        self.timer = threading.Thread(target=self._loop, daemon=True)
        self.stop = threading.Event()
        self.timer.start()
        rospy.on_shutdown(self._finish)

    def _on_scan(self, _msg):
        with self.lock:
            self.scans += 1

    def _on_diagnostics(self, msg):
        with self.lock:
            for s in msg.status:
                self.diag[s.name] = {kv.key: kv.value for kv in s.values}

    def _total(self, status_suffix, key, kind=int):
        for name, values in self.diag.items():
            if name.endswith(status_suffix) and key in values:
                return kind(float(values[key]))
        return kind(0)

    def _loop(self):
        import time
        start = time.monotonic()
        while not self.stop.wait(self.period_s):
            self.sample(time.monotonic() - start)

    def sample(self, wall_s):
        procs = launch_processes(self.parent)
        row = {"wall_s": round(wall_s, 1), "ros_s": round(rospy.get_time(), 2)}
        for name, pid in sorted(procs.items()):
            st = _stat(pid)
            if not st:
                continue
            prev = self.last.get(pid)
            self.last[pid] = (wall_s, st[1])
            cpu = (100.0 * (st[1] - prev[1]) / CLOCK_TICKS / (wall_s - prev[0])) if prev and wall_s > prev[0] else None
            row["%s.rss_kb" % name] = st[2]
            row["%s.cpu_pct" % name] = None if cpu is None else round(cpu, 1)
        with self.lock:
            row["scans_sent"] = self.scans
            row["grid_received"] = self._total("dynamic_grid: scan input", "total received")
            row["grid_dropped_for_tf"] = self._total("dynamic_grid: scan input", "total dropped for tf")
            row["grid_rejected"] = self._total("dynamic_grid: scan input", "total rejected")
            row["grid_published"] = self._total("dynamic_grid: scan input", "total published")
            row["prediction_received"] = self._total("occupancy_prediction: dynamic_grid input", "total received")
            row["prediction_updates"] = self._total("occupancy_prediction: dynamic_grid input", "total published")
            # The grid's processing time per scan (callback to outputs published), the whole run.
            for q in ("p50", "p99", "max"):
                row["grid_processing_%s_ms" % q] = self._total("dynamic_grid: scan input",
                                                               "total processing %s [ms]" % q, float)
        self.rows.append(row)
        if self.writer is None:
            self.writer = csv.DictWriter(self.file, fieldnames=list(row), extrasaction="ignore")
            self.writer.writeheader()
        self.writer.writerow(row)
        self.file.flush()

    def summary(self):
        return summarise(self.rows, self.warmup_s)

    def _finish(self):
        self.stop.set()
        with open(os.path.splitext(self.output)[0] + ".json", "w") as f:
            json.dump(self.summary(), f, indent=1, sort_keys=True)
        self.file.close()


def main():
    run_node("soak_monitor", SoakMonitor)

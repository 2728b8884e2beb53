"""Metrics and picture of the cooperative scene (issue 15), from the recorders' files.

Metrics (scenario time t = 0 when the pedestrian is still inside the door):

* ``hidden_s``: first scan in which B's lidar hits the pedestrian to the first in which A's does
  (the scene re-simulated: the nodes' ray casting is deterministic): how long A is blind to a
  pedestrian that can be perceived.
* ``t_lidar_s`` / ``t_v2x_s``: first update of A's prediction whose horizon-0 layer holds a band
  >= 70 within 0.5 m of the true pedestrian, link off / on; ``v2x_gain_s`` = their difference.
  Goal: gain >= hidden_s - 0.5 s.
* ``position_error_m``: A's V2X-fed track (source V2X, alone or fused) nearest the pedestrian
  against the truth at the update's stamp (the V2X state moved to it); goal p95 <= 0.5 m.
* ``latency_s``: B's scan stamp -> A's prediction holding the object, per measurement: for each
  scan of B whose track of the pedestrian reaches A while A cannot see it, the arrival of A's
  first ``predicted_occupancy`` that holds the pedestrian and is built on it (or a newer one).
  Which measurement an update of A is built on: the RSU list it used (its fusion stamp), the
  newest list of B built before that fusion (its stamp), the pedestrian's measurement time in it
  (B's scan stamp). ROS time is wall time on every station (``~wall_epoch_s``).
  Goal p95 <= 0.3 s.
* ``information_age_s``: for every update of A holding the pedestrian while hidden, its arrival
  minus the scan stamp of B's measurement it is built on (the latency plus the time since B's
  last measurement: B's tracks update every 0.2 s).
* ``duplicates``: updates of A's tracks, once A sees the pedestrian itself, with two or more
  tracks within 1 m of it; goal 0.
"""

import functools
import json
import math

import numpy as np

PEDESTRIAN = "1"
BAND_HOLD = 70
GOAL_GAIN_SLACK_S = 0.5
GOAL_POSITION_P95_M = 0.5
GOAL_LATENCY_P95_S = 0.3
DUPLICATE_RADIUS_M = 1.0
V2X_TRACK_GATE_M = 2.0


def load(prefix):
    with open(prefix + ".json") as f:
        rec = json.load(f)
    rec["arrays"] = dict(np.load(prefix + ".npz"))
    return rec


@functools.lru_cache(maxsize=1)
def scene():
    """The scenario of the cooperative scene (loaded once: truth_at runs per track update)."""
    from v2x_perception.coop.scene import SCENARIO
    from v2x_perception.sim.scenario import load_scenario
    return load_scenario(SCENARIO)


def first_hits(pose=None):
    """Scenario time of the first scan whose beams hit the pedestrian, seen from ``pose``."""
    from v2x_perception.sim.scenario import with_ego_pose
    from v2x_perception.sim.simulator import Simulator
    scene_ = scene()
    if pose is not None:
        scene_ = with_ego_pose(scene_, pose)
    sim = Simulator(scene_)
    for i in range(sim.num_scans):
        frame = sim.frame(sim.scan_time(i))
        k = frame.primitive_labels.index("pedestrian:" + PEDESTRIAN)
        if np.any(frame.hit_index == k):
            return frame.t_s
    return math.inf


def truth_at(t_s):
    states = scene().pedestrian_states(t_s)
    s = next(s for s in states if str(s.id) == PEDESTRIAN)
    return float(s.position[0]), float(s.position[1])


def first_held(rec):
    for p in rec["predictions"]:
        if p["band_near"].get(PEDESTRIAN, -2) >= BAND_HOLD:
            return p["t"]
    return math.inf


def _p95(values):
    return float(np.percentile(values, 95)) if values else math.inf


def _stats(values):
    if not values:
        return {"n": 0}
    v = np.asarray(values)
    return {"n": int(v.size), "median": float(np.median(v)), "p95": _p95(values),
            "max": float(v.max())}


def position_errors(rec_a):
    errors = []
    for upd in rec_a["tracks"]:
        x, y = truth_at(upd["t"])
        d = [math.hypot(o["x"] - x, o["y"] - y) for o in upd["objects"] if o["source"] & 2]
        if d and min(d) <= V2X_TRACK_GATE_M:
            errors.append(min(d))
    return errors


def _measurements_used(rec_a, rec_b, until_t):
    """``(prediction, B's measurement time)`` for every update of A's prediction that holds
    the pedestrian while A cannot see it (t < until_t): the RSU list it used (the newest fused
    no later than the prediction's stamp that had arrived before it: exact for an update on a
    V2X list, stamped at that list; for a grid update perhaps an older list than it had, so
    never too new), the newest list of B built before that fusion (by its stamp: ROS time is
    wall time on every station; B's recorder may hear it later than the RSU does), the
    pedestrian's measurement time in it (B's scan stamp). A list on its way (a few ms) while
    the RSU fuses counts as included: the next cycle, at most min_cycle_interval_s later, has it."""
    epoch = rec_a["epoch_s"]
    rsu = sorted(rec_a["rsu_objects"], key=lambda r: r["wall"])
    b_lists = sorted(rec_b["obu_lists"], key=lambda r: r["t"])
    out = []
    for p in rec_a["predictions"]:
        if p["t"] >= until_t or p["band_near"].get(PEDESTRIAN, -2) < BAND_HOLD or p.get("wall") is None:
            continue
        lists = [r for r in rsu if r["wall"] < p["wall"] and r["t"] <= p["t"] + 1e-5]
        if not lists:
            continue
        fusion_t = max(r["t"] for r in lists)
        b_before = [r for r in b_lists if r["t"] < fusion_t]
        if not b_before:
            continue
        x, y = truth_at(p["t"])
        peds = [o for o in b_before[-1]["objects"] if math.hypot(o["x"] - x, o["y"] - y) < 2.0]
        if peds:
            out.append((p, max(o["t_meas"] for o in peds)))
    return out


def _first_predictions(rec_a, rec_b, until_t):
    """``(B's measurement time, A's first prediction built on it or a newer one)``, per
    measurement (see :func:`_measurements_used`)."""
    used = _measurements_used(rec_a, rec_b, until_t)
    return [(t_meas, min((p for p, m in used if m >= t_meas), key=lambda p: p["wall"]))
            for t_meas in sorted({m for _, m in used})]


def latencies(rec_a, rec_b, until_t):
    """B's scan stamp -> A's prediction holding the object, per measurement: for each scan of B
    whose track of the pedestrian reached A while A cannot see it, the arrival of the first
    ``predicted_occupancy`` of A built on it (or on a newer one)."""
    epoch = rec_a["epoch_s"]
    return [p["wall"] - epoch - t_meas for t_meas, p in _first_predictions(rec_a, rec_b, until_t)]


def latency_stages(rec_a, rec_b, until_t):
    """Medians of the latency's stages per measurement [s]: B's scan -> B's list (its stamp:
    grid, tracker, OBU), -> the first RSU fusion after it, -> that list's arrival at A's
    recorder, -> A's prediction."""
    epoch = rec_a["epoch_s"]
    stages = {"b_scan_to_b_list": [], "b_list_to_rsu_fusion": [], "rsu_fusion_to_a": [],
              "a_list_to_a_prediction": []}
    for t_meas, p in _first_predictions(rec_a, rec_b, until_t):
        b = min((r["t"] for r in rec_b["obu_lists"]
                 if any(abs(o["t_meas"] - t_meas) < 1e-6 for o in r["objects"])), default=None)
        r = min((r for r in rec_a["rsu_objects"] if b is not None and r["t"] > b),
                key=lambda r: r["t"], default=None)
        if r is None:
            continue
        for key, value in (("b_scan_to_b_list", b - t_meas), ("b_list_to_rsu_fusion", r["t"] - b),
                           ("rsu_fusion_to_a", r["wall"] - epoch - r["t"]),
                           ("a_list_to_a_prediction", p["wall"] - r["wall"])):
            stages[key].append(value)
    return {k: float(np.median(v)) if v else math.nan for k, v in stages.items()}


def information_ages(rec_a, rec_b, until_t):
    """Age of B's measurement in each update of A's prediction that holds the pedestrian while
    A cannot see it: its arrival minus that measurement's scan stamp (latency plus the time
    since B's last measurement; B's tracks update every 0.2 s)."""
    epoch = rec_a["epoch_s"]
    return [p["wall"] - epoch - m for p, m in _measurements_used(rec_a, rec_b, until_t)]


def duplicate_frames(rec_a, from_t):
    n = 0
    frames = 0
    for upd in rec_a["tracks"]:
        if upd["t"] < from_t:
            continue
        frames += 1
        x, y = truth_at(upd["t"])
        near = [o for o in upd["objects"] if math.hypot(o["x"] - x, o["y"] - y) < DUPLICATE_RADIUS_M]
        n += len(near) >= 2
    return n, frames


def evaluate(runs):
    from v2x_perception.coop.scene import B_POSE
    lidar_a, v2x_a, v2x_b = load(runs["lidar"]["A"]), load(runs["v2x"]["A"]), load(runs["v2x"]["B"])
    seen_a, seen_b = first_hits(), first_hits(B_POSE)
    hidden = seen_a - seen_b
    t_lidar, t_v2x = first_held(lidar_a), first_held(v2x_a)
    gain = t_lidar - t_v2x
    pos = position_errors(v2x_a)
    lat = latencies(v2x_a, v2x_b, seen_a)
    ages = information_ages(v2x_a, v2x_b, seen_a)
    dup, dup_frames = duplicate_frames(v2x_a, seen_a)
    goals = {
        "v2x_gain": gain >= hidden - GOAL_GAIN_SLACK_S,
        "position_error_p95": _p95(pos) <= GOAL_POSITION_P95_M,
        "latency_p95": _p95(lat) <= GOAL_LATENCY_P95_S,
        "no_duplicates": dup == 0 and dup_frames > 0,
    }
    return {
        "scenario": "v2x_crossing",
        "first_lidar_hit_s": {"A": seen_a, "B": seen_b},
        "hidden_s": hidden,
        "t_lidar_s": t_lidar, "t_v2x_s": t_v2x, "v2x_gain_s": gain,
        "goal_v2x_gain_s": ">= %.2f" % (hidden - GOAL_GAIN_SLACK_S),
        "position_error_m": _stats(pos), "goal_position_error_p95_m": GOAL_POSITION_P95_M,
        "latency_s": _stats(lat), "goal_latency_p95_s": GOAL_LATENCY_P95_S,
        "information_age_s": _stats(ages),
        "latency_stage_medians_s": latency_stages(v2x_a, v2x_b, seen_a),
        "duplicate_frames": dup, "frames_after_a_sees_it": dup_frames,
        "updates": {"lidar_run_A": len(lidar_a["predictions"]), "v2x_run_A": len(v2x_a["predictions"]),
                    "rsu_lists_at_A": len(v2x_a["rsu_objects"]), "obu_lists_of_B": len(v2x_b["obu_lists"])},
        "goals": goals, "goals_met": all(goals.values()),
    }


def summary(m):
    def fmt(s):
        return ("n %d, median %.3f, p95 %.3f, max %.3f" % (s["n"], s["median"], s["p95"], s["max"])
                if s["n"] else "n 0")
    ok = {True: "ok", False: "MISSED"}
    g = m["goals"]
    return "\n".join([
        "v2x_crossing: A's lidar first hits the pedestrian at %.2f s, B's at %.2f s: hidden %.2f s"
        % (m["first_lidar_hit_s"]["A"], m["first_lidar_hit_s"]["B"], m["hidden_s"]),
        "  t_lidar %.2f s, t_v2x %.2f s: V2X gain %.2f s (goal %s) %s"
        % (m["t_lidar_s"], m["t_v2x_s"], m["v2x_gain_s"], m["goal_v2x_gain_s"], ok[g["v2x_gain"]]),
        "  position error of A's V2X-fed track [m]: %s (goal p95 <= %.2f) %s"
        % (fmt(m["position_error_m"]), m["goal_position_error_p95_m"], ok[g["position_error_p95"]]),
        "  latency B scan -> A prediction [s]: %s (goal p95 <= %.2f) %s"
        % (fmt(m["latency_s"]), m["goal_latency_p95_s"], ok[g["latency_p95"]]),
        "  latency stages (medians) [ms]: %s" % ", ".join(
            "%s %.0f" % (k, 1e3 * v) for k, v in m["latency_stage_medians_s"].items()),
        "  age of B's measurement in A's updates [s]: %s" % fmt(m["information_age_s"]),
        "  duplicates once A sees it: %d of %d updates (goal 0) %s"
        % (m["duplicate_frames"], m["frames_after_a_sees_it"], ok[g["no_duplicates"]])])


def render(runs, metrics, png_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from v2x_perception.coop.scene import A_POSE, B_POSE
    from v2x_perception.grid_report import BAND_COLOURS

    values = [-1, 0, 20, 40, 70, 100]
    cmap = ListedColormap([BAND_COLOURS[v] for v in values])
    fig, axes = plt.subplots(1, 3, figsize=(18, 6.2))

    def world(ax):
        for seg in scene().world.segments:
            ax.plot([seg.x1_m, seg.x2_m], [seg.y1_m, seg.y2_m],
                    color="black" if seg.kind == "wall" else "dimgray",
                    lw=2.0 if seg.kind == "wall" else 1.0)

    def truth(ax, t):
        x, y = truth_at(t)
        ax.add_patch(plt.Circle((x, y), 0.25, fill=False, color="lime", lw=2.0))

    ax = axes[0]
    world(ax)
    for label, pose, colour in (("A", A_POSE, "tab:blue"), ("B", B_POSE, "tab:orange")):
        ax.plot(pose[0], pose[1], marker=(3, 0, pose[2] - 90), ms=14, color=colour)
        ax.annotate("vehicle " + label, (pose[0], pose[1] + 0.6), color=colour)
    records = {mode: load(runs[mode]["A"]) for mode in ("lidar", "v2x")}
    t_snap = records["v2x"]["snapshot"].get("prediction", {}).get("t", 5.0)
    xs = np.linspace(0.0, scene().duration_s, 60)
    path = np.array([truth_at(t) for t in xs])
    ax.plot(path[:, 0], path[:, 1], ":", color="green")
    truth(ax, t_snap)
    ax.set_title("scene at t = %.1f s: the van hides the pedestrian from A" % t_snap)

    for ax, (mode, title) in zip(axes[1:], (("lidar", "A without V2X"), ("v2x", "A with V2X (RSU objects)"))):
        rec = records[mode]
        snap = rec["snapshot"].get("prediction")
        data = rec["arrays"].get("prediction")
        world(ax)
        if snap is not None and data is not None:
            info = snap["info"]
            ox, oy = info["origin"]
            extent = (ox, ox + info["width"] * info["resolution"], oy, oy + info["height"] * info["resolution"])
            idx = np.searchsorted(values, data[0])
            ax.imshow(idx, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=len(values) - 1,
                      interpolation="nearest")
            hs = np.asarray(snap["horizons_s"])
            for h, colour in ((2.0, "tab:red"), (4.0, "tab:purple"), (6.0, "tab:brown")):
                k = int(np.argmin(np.abs(hs - h)))
                layer = data[k]
                if np.any(layer >= 40):
                    ax.contour(ox + (np.arange(info["width"]) + 0.5) * info["resolution"],
                               oy + (np.arange(info["height"]) + 0.5) * info["resolution"],
                               (layer >= 40).astype(float), levels=[0.5], colors=[colour],
                               linewidths=1.2)
                ax.plot([], [], color=colour, label="predicted >= 40 at %.0f s" % hs[k])
            truth(ax, snap["t"])
            ax.set_title("%s, t = %.1f s: horizon 0 in Table 1 bands" % (title, snap["t"]))
            ax.legend(loc="upper left", fontsize=8)
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlim(-4.0, 16.0)
        ax.set_ylim(-10.0, 6.0)
        ax.set_xlabel("map x [m]")
    axes[0].set_ylabel("map y [m]")
    fig.suptitle("V2X gain %.2f s (hidden %.2f s), position error p95 %.2f m, latency p95 %.3f s, "
                 "duplicates %d" % (metrics["v2x_gain_s"], metrics["hidden_s"],
                                    metrics["position_error_m"].get("p95", math.nan),
                                    metrics["latency_s"].get("p95", math.nan),
                                    metrics["duplicate_frames"]))
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)

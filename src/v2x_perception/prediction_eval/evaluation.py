"""Scores the occupancy prediction of a demo bag against the simulator's ground truth.

The bag (``make demo``: ``launch/demo.launch`` with ``launch/prediction_eval.launch``) holds
``/ground_truth``, ``/dynamic_grid`` and, from two OccupancyPredictionNodelets that predict the
dynamic layer alone (static layer unknown), ``/prediction_eval/{tracked,paper_exact}/
{predicted_occupancy,tracked_objects}``. Four models are scored:

* ``tracked``: this model (``mode: tracked``, estimated velocities and covariances);
* ``paper_exact``: the paper's model (``mode: paper_exact``: every object at the known 0.1 m/s
  in +Y, spread growing 0.005 m/s);
* ``cv_heading``: constant velocity with sampled heading (sigma 25 deg, 64 Monte Carlo samples,
  seeded) from the tracked model's confirmed tracks (:mod:`.baselines`);
* ``nothing_moves``: the current ``dynamic_grid`` held constant.

**What is scored.** Samples: every ``tracked`` prediction message (t0 = its stamp) for which the
ground truth at t0 + h exists (t0 + h inside the scenario), for h = 1, 5, 10, 30 s (and h = 0 as
a reference); the other
models are scored at the same t0 (``paper_exact``: its own message of the nearest stamp, at most
half an update period away). Grids: the whole ``dynamic_grid`` (every cell), predictions read as
probabilities (band centres of Table 1; -1, no object, as 0; the two baselines quantised to the
same bands). Truth: the footprints at t0 + h (cells whose centre lies inside, as
:mod:`v2x_perception.sim.raster`) of the pedestrians *observed in the dynamic layer at t0* (a
``dynamic_grid`` cell of band >= 70 within radius + 0.1 m of the pedestrian): Waymo's "observed
occupancy". A pedestrian the grid holds as static (standing since the start) or that is occluded
at t0 is predicted by no model and is left out; the JSON also gives Brier / Soft-IoU / AUC
against *all* pedestrians (``*_all``). Soft-IoU and the AUCs average over samples with a
non-empty truth; Brier over all samples. ADE / FDE: the confirmed or coasting tracks at t0,
associated one-to-one with the true pedestrians at t0 (Hungarian, gate 1 m), predicted at
t0 + 1, 2, ..., h s; ADE averages the error over those steps, FDE is the error at h; for the
Monte Carlo model the errors are averaged over its samples.
"""

import json
import math

import numpy as np

from . import metrics as M
from .baselines import TrackState, cv_sampled_heading_occupancy, sample_headings

#: Scored horizons [s]; 0 (the prediction's first layer against the truth now) is a reference:
#: how much of a footprint the dynamic layer holds at all (the lidar sees the near side only).
HORIZONS_S = (0.0, 1.0, 5.0, 10.0, 30.0)
MODELS = ("tracked", "paper_exact", "cv_heading", "nothing_moves")
MODEL_TITLES = {"tracked": "this model (tracked)", "paper_exact": "paper exact",
                "cv_heading": "CV, sampled heading", "nothing_moves": "nothing moves"}
TOPIC_PREDICTION = "/prediction_eval/%s/predicted_occupancy"
TOPIC_TRACKS = "/prediction_eval/%s/tracked_objects"
#: Dynamic cells at or above this make a pedestrian "observed" at t0 (band 70, the seed level).
OBSERVED_MIN_PROBABILITY = 0.4
OBSERVED_MARGIN_M = 0.1
ASSOCIATION_GATE_M = 1.0
#: Two confirmed tracks this close to one observed pedestrian's footprint are one object split in
#: two [m] (0.6 m from a 0.25 m pedestrian's centre).
SPLIT_RADIUS_M = 0.35
#: A confirmed track this close to an observed pedestrian's footprint tracks it [m].
TRACKED_RADIUS_M = 0.25
#: ``tracking`` counts a pedestrian once it has been observed for this long [ns].
TRACKING_AFTER_NS = 1_000_000_000
STAMP_TOLERANCE_NS = 2_000_000


class _Stamped:
    """Messages by stamp [ns], looked up within a tolerance."""

    def __init__(self, items):
        self.items = sorted(items, key=lambda kv: kv[0])
        self.stamps = np.array([k for k, _ in self.items], dtype=np.int64)

    def get(self, stamp_ns, tolerance_ns=STAMP_TOLERANCE_NS):
        item = self.get_item(stamp_ns, tolerance_ns)
        return None if item is None else item[1]

    def get_item(self, stamp_ns, tolerance_ns=STAMP_TOLERANCE_NS):
        """``(stamp_ns, message)`` nearest to ``stamp_ns`` within the tolerance, else None."""
        if not self.items:
            return None
        i = int(np.searchsorted(self.stamps, stamp_ns))
        best = None
        for j in (i - 1, i):
            if 0 <= j < len(self.items) and abs(int(self.stamps[j]) - stamp_ns) <= tolerance_ns:
                if best is None or abs(int(self.stamps[j]) - stamp_ns) < abs(int(self.stamps[best]) - stamp_ns):
                    best = j
        return None if best is None else self.items[best]


def geometry_of(info):
    """:class:`~v2x_perception.sim.raster.GridGeometry` of a ``nav_msgs/MapMetaData``."""
    from v2x_perception.sim.raster import GridGeometry
    q = info.origin.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return GridGeometry(info.resolution, info.width, info.height, info.origin.position.x,
                        info.origin.position.y, yaw)


def rasterise_footprints(geometry, pedestrians):
    """Boolean ``(height, width)`` grid of the pedestrians' footprints (PedestrianState msgs)."""
    from v2x_perception.sim.raster import GridGeometry, rasterise_ellipses
    grid = geometry.empty()
    res = geometry.resolution_m
    for p in pedestrians:
        a, b = max(p.semi_axis_x, 1e-6), max(p.semi_axis_y, 1e-6)
        r = max(a, b, p.radius) + res
        c0 = max(int(math.floor((p.position.x - r - geometry.origin_x_m) / res)), 0)
        c1 = min(int(math.ceil((p.position.x + r - geometry.origin_x_m) / res)) + 1, geometry.width)
        r0 = max(int(math.floor((p.position.y - r - geometry.origin_y_m) / res)), 0)
        r1 = min(int(math.ceil((p.position.y + r - geometry.origin_y_m) / res)) + 1, geometry.height)
        if c0 >= c1 or r0 >= r1:
            continue
        window = GridGeometry(res, c1 - c0, r1 - r0, geometry.origin_x_m + c0 * res,
                              geometry.origin_y_m + r0 * res)
        grid[r0:r1, c0:c1] |= rasterise_ellipses(window, [[p.position.x, p.position.y, a, b, p.yaw]])
    return grid


def observed_ids(geometry, dynamic_p, pedestrians):
    """Ids of the pedestrians with a dynamic cell >= OBSERVED_MIN_PROBABILITY within radius + margin."""
    ids = set()
    ys, xs = np.nonzero(dynamic_p >= OBSERVED_MIN_PROBABILITY)
    if xs.size == 0:
        return ids
    cx = geometry.origin_x_m + (xs + 0.5) * geometry.resolution_m
    cy = geometry.origin_y_m + (ys + 0.5) * geometry.resolution_m
    for p in pedestrians:
        r = max(p.radius, p.semi_axis_x, p.semi_axis_y) + OBSERVED_MARGIN_M
        if np.any((cx - p.position.x) ** 2 + (cy - p.position.y) ** 2 <= r * r):
            ids.add(p.id)
    return ids


def _confirmed(track_msg):
    from v2x_perception.msg import TrackedObject
    return [o for o in track_msg.objects if o.state != TrackedObject.STATE_TENTATIVE]


def footprint_distance(p, x, y):
    """Distance of (x, y) from pedestrian ``p``'s footprint (a GroundTruth PedestrianState), 0
    inside; of an ellipse measured from the centre minus its radius in that direction."""
    dx, dy = x - p.position.x, y - p.position.y
    d = math.hypot(dx, dy)
    if p.shape != p.SHAPE_ELLIPSE:
        return max(0.0, d - p.radius)
    a = math.atan2(dy, dx) - p.yaw
    sa, sb = p.semi_axis_x, p.semi_axis_y
    r = sa * sb / math.hypot(sb * math.cos(a), sa * math.sin(a))
    return max(0.0, d - r)


def track_state(o):
    cells = np.array([[c.x, c.y] for c in o.footprint_cells]).reshape(-1, 2)
    return TrackState(np.array([o.position.x, o.position.y]), float(o.speed), float(o.heading),
                      cells, np.asarray(o.footprint_probabilities, dtype=np.float64))


def associate(tracks_xy, truth_xy, gate_m=ASSOCIATION_GATE_M):
    """One-to-one track -> truth pairs (Hungarian on the distance), pairs farther than the gate dropped."""
    from scipy.optimize import linear_sum_assignment
    if len(tracks_xy) == 0 or len(truth_xy) == 0:
        return []
    d = np.linalg.norm(np.asarray(tracks_xy)[:, None, :] - np.asarray(truth_xy)[None, :, :], axis=-1)
    rows, cols = linear_sum_assignment(np.where(d <= gate_m, d, 1e6))
    return [(int(r), int(c)) for r, c in zip(rows, cols) if d[r, c] <= gate_m]


class _Scores:
    """Per model and horizon accumulators."""

    def __init__(self):
        self.brier, self.brier_all = [], []
        self.soft_iou, self.soft_iou_all = [], []
        self.pr_auc, self.pr_auc_all = [], []
        self.roc_auc = []
        self.reliability = M.Reliability()
        self.ade, self.fde = [], []
        self.empty_truth = 0

    def add_grid(self, pred, truth, truth_all, free_cells=0):
        """One sample: the cells of interest (1D) and the number of other, empty cells."""
        self.brier.append(M.brier_score(pred, truth, free_cells))
        self.brier_all.append(M.brier_score(pred, truth_all, free_cells))
        self.reliability.add(pred, truth, free_cells)
        if truth.any():
            self.soft_iou.append(M.soft_iou(pred, truth))
            self.pr_auc.append(M.pr_auc(pred, truth, free_cells=free_cells))
            self.roc_auc.append(M.roc_auc(pred, truth, free_cells))
        else:
            self.empty_truth += 1
        if truth_all.any():
            self.soft_iou_all.append(M.soft_iou(pred, truth_all))
            self.pr_auc_all.append(M.pr_auc(pred, truth_all, free_cells=free_cells))

    def summary(self):
        mean = lambda v: float(np.mean(v)) if len(v) else None  # noqa: E731
        return {"samples": len(self.brier), "samples_with_empty_truth": self.empty_truth,
                "brier": mean(self.brier), "soft_iou": mean(self.soft_iou), "pr_auc": mean(self.pr_auc),
                "roc_auc": mean(self.roc_auc), "ece": self.reliability.ece(),
                "reliability": self.reliability.table(),
                "ade_m": mean(self.ade), "fde_m": mean(self.fde), "tracks_scored": len(self.ade),
                "brier_all": mean(self.brier_all), "soft_iou_all": mean(self.soft_iou_all),
                "pr_auc_all": mean(self.pr_auc_all)}


def evaluate(bag_path, horizons_s=HORIZONS_S, heading_sigma_deg=25.0, cv_samples=64, seed=0,
             paper_speed_mps=0.1, paper_heading_deg=90.0):
    """Scores the four models of a demo bag; returns the metrics dict (see the module doc)."""
    import rosbag

    horizons_ns = [int(round(h * 1e9)) for h in horizons_s]
    truth, preds, tracks = [], {"tracked": [], "paper_exact": []}, {"tracked": [], "paper_exact": []}
    topic_of = {TOPIC_PREDICTION % m: ("pred", m) for m in preds}
    topic_of.update({TOPIC_TRACKS % m: ("tracks", m) for m in preds})
    wanted_layers = None
    dynamic, recent_dynamic = {}, {}
    tracks_topics = [t for t, (k, _) in topic_of.items() if k == "tracks"]
    # One pass over the bag (its chunks are decompressed once); grids as numpy arrays. A
    # dynamic_grid is recorded before the predictions made from it: the last few are kept.
    with rosbag.Bag(bag_path) as bag:
        for topic, raw, _ in bag.read_messages(topics=["/ground_truth", "/dynamic_grid"] + list(topic_of), raw=True):
            msg = raw[4]()
            if topic == "/ground_truth" or topic in tracks_topics:
                msg.deserialize(raw[1])
                stamp = msg.header.stamp.to_nsec()
                if topic == "/ground_truth":
                    truth.append((stamp, msg))
                else:
                    tracks[topic_of[topic][1]].append((stamp, msg))
                continue
            msg.deserialize_numpy(raw[1], np)
            stamp = msg.header.stamp.to_nsec()
            if topic == "/dynamic_grid":
                recent_dynamic[stamp] = np.asarray(msg.data).reshape(msg.info.height, msg.info.width)
                while len(recent_dynamic) > 50:
                    del recent_dynamic[min(recent_dynamic)]
                continue
            hz = np.asarray(msg.horizons_s, dtype=np.float64)
            if wanted_layers is None:
                wanted_layers = {}
                for h in horizons_s:
                    k = int(np.argmin(np.abs(hz - h)))
                    if abs(hz[k] - h) > 1e-3:
                        print("%s has no %g s horizon (horizons %s): not scored" % (topic, h, hz))
                        continue
                    wanted_layers[h] = k
            n = msg.info.width * msg.info.height
            layers = {h: np.asarray(msg.data[k * n:(k + 1) * n]).reshape(msg.info.height, msg.info.width).copy()
                      for h, k in wanted_layers.items()}
            preds[topic_of[topic][1]].append((stamp, (msg.info, layers)))
            if topic_of[topic][1] == "tracked" and stamp in recent_dynamic:
                dynamic[stamp] = recent_dynamic[stamp]
    if not preds["tracked"]:
        raise RuntimeError("%s holds no %s: was demo.launch run with prediction_eval.launch?"
                           % (bag_path, TOPIC_PREDICTION % "tracked"))
    t0s = {s for s, _ in preds["tracked"]}
    truth_at = _Stamped(truth)
    paper_at = _Stamped(preds["paper_exact"])
    paper_tracks_at = _Stamped(tracks["paper_exact"])
    tracks_at = _Stamped(tracks["tracked"])
    period_ns = (int(np.median(np.diff(sorted(t0s)))) if len(t0s) > 1 else 200_000_000)
    duration_s = (truth_at.stamps[-1] - truth_at.stamps[0]) * 1e-9 if truth else 0.0

    scores = {h: {m: _Scores() for m in MODELS} for h in horizons_s}
    # Tracking quality of the tracked nodelet, per update and pedestrian observed for >= 1 s.
    tracking = {}
    seen_since = {}
    empty_brier = {h: [] for h in horizons_s}
    sigma = math.radians(heading_sigma_deg)
    paper_dir = np.array([math.cos(math.radians(paper_heading_deg)), math.sin(math.radians(paper_heading_deg))])
    truth_cache = {}
    geometry = None
    for t0, (info, layers) in preds["tracked"]:
        gt0 = truth_at.get(t0)
        dyn = dynamic.get(t0)
        trk = tracks_at.get(t0)
        if gt0 is None or dyn is None or trk is None:
            continue
        if geometry is None:
            geometry = geometry_of(info)
        dyn_p = M.band_probability(dyn)
        seen = observed_ids(geometry, dyn_p, gt0.pedestrians)
        confirmed = [track_state(o) for o in _confirmed(trk)]
        moving = [bool(o.moving) for o in _confirmed(trk)]
        rng = np.random.default_rng([seed, t0 % (2 ** 32), t0 // (2 ** 32)])
        headings = [sample_headings(c.heading_rad, sigma, cv_samples, rng) for c in confirmed]
        paper = paper_at.get_item(t0, period_ns // 2)          # (stamp, (info, layers)) or None
        paper_trk = paper_tracks_at.get(paper[0]) if paper is not None else None
        pairs = associate([c.position_m for c in confirmed], [[p.position.x, p.position.y] for p in gt0.pedestrians])
        seen_since = {pid: seen_since.get(pid, t0) for pid in seen}
        # dist[i][k]: track k from pedestrian i's footprint. Each track belongs to the pedestrian
        # nearest to it (a neighbour's own track next to a pedestrian is no split of it).
        dist = [[footprint_distance(p, *c.position_m) for c in confirmed] for p in gt0.pedestrians]
        owner = [min(range(len(dist)), key=lambda i: dist[i][k]) for k in range(len(confirmed))] if dist else []
        for i, p in enumerate(gt0.pedestrians):
            if p.id not in seen or t0 - seen_since[p.id] < TRACKING_AFTER_NS:
                continue
            g = tracking.setdefault(p.group or "-", {"frames": 0, "tracked": 0, "split": 0, "speed_errors": []})
            d = dist[i]
            g["frames"] += 1
            g["split"] += sum(x < SPLIT_RADIUS_M and owner[k] == i for k, x in enumerate(d)) >= 2
            near = [k for k, x in enumerate(d) if x < TRACKED_RADIUS_M]
            if near:
                g["tracked"] += 1
                k = min(near, key=lambda k: d[k])
                g["speed_errors"].append(abs(confirmed[k].speed_mps - math.hypot(p.velocity.x, p.velocity.y)))
        paper_confirmed = [track_state(o) for o in _confirmed(paper_trk)] if paper_trk is not None else []
        paper_pairs = associate([c.position_m for c in paper_confirmed],
                                [[p.position.x, p.position.y] for p in gt0.pedestrians])
        for h, h_ns in zip(horizons_s, horizons_ns):
            gth = truth_at.get(t0 + h_ns) if h in layers else None
            if gth is None:
                continue  # t0 + h is outside the scenario
            key = (t0 + h_ns, frozenset(seen))
            if key not in truth_cache:
                truth_cache[key] = rasterise_footprints(geometry, [p for p in gth.pedestrians if p.id in seen])
            all_key = (t0 + h_ns, None)
            if all_key not in truth_cache:
                truth_cache[all_key] = rasterise_footprints(geometry, gth.pedestrians)
            t_obs, t_all = truth_cache[key], truth_cache[all_key]
            empty_brier[h].append(float(np.count_nonzero(t_obs)) / t_obs.size)
            grids = {"tracked": M.band_probability(layers[h]),
                     "cv_heading": M.quantize(cv_sampled_heading_occupancy(geometry, confirmed, headings, h)),
                     "nothing_moves": dyn_p}
            if paper is not None and paper[0] == t0:
                grids["paper_exact"] = M.band_probability(paper[1][1][h])
            # Only the cells some grid or truth touches; the rest count as empty cells.
            keep = t_all.copy()
            for g in grids.values():
                keep |= g > 0.0
            free = int(keep.size - np.count_nonzero(keep))
            for m, g in grids.items():
                scores[h][m].add_grid(g[keep], t_obs[keep], t_all[keep], free)
            if paper is not None and paper[0] != t0:
                # Scored against the truth at its own t0 + h (the same t0 unless the two nodelets
                # started their update periods on different grids).
                gtp = truth_at.get(paper[0] + h_ns)
                if gtp is not None:
                    scores[h]["paper_exact"].add_grid(
                        M.band_probability(paper[1][1][h]).ravel(),
                        rasterise_footprints(geometry, [p for p in gtp.pedestrians if p.id in seen]).ravel(),
                        rasterise_footprints(geometry, gtp.pedestrians).ravel())
            if h <= 0.0:
                continue
            # ADE / FDE at t0 + 1, ..., h s.
            steps = np.arange(1, int(round(h)) + 1, dtype=np.float64)
            futures = [truth_at.get(t0 + int(round(k * 1e9))) for k in steps]
            if any(f is None for f in futures):
                continue
            true_xy = {p.id: [] for p in gt0.pedestrians}
            for f in futures:
                for p in f.pedestrians:
                    if p.id in true_xy:
                        true_xy[p.id].append((p.position.x, p.position.y))
            ids = [p.id for p in gt0.pedestrians]
            for ti, pi in pairs:
                truth_k = np.asarray(true_xy[ids[pi]])
                c = confirmed[ti]
                v = c.speed_mps * np.array([math.cos(c.heading_rad), math.sin(c.heading_rad)])
                own = c.position_m + (v if moving[ti] else 0.0) * steps[:, None]
                still = np.repeat(c.position_m[None], steps.size, axis=0)
                cv = c.position_m[None, None] + c.speed_mps * steps[None, :, None] * np.stack(
                    (np.cos(headings[ti]), np.sin(headings[ti])), -1)[:, None, :]
                for m, xy in (("tracked", own), ("nothing_moves", still), ("cv_heading", cv)):
                    ade, fde = M.displacement_errors(xy, truth_k)
                    scores[h][m].ade.append(ade)
                    scores[h][m].fde.append(fde)
            for ti, pi in paper_pairs:
                truth_k = np.asarray(true_xy[ids[pi]])
                xy = paper_confirmed[ti].position_m + paper_speed_mps * steps[:, None] * paper_dir
                ade, fde = M.displacement_errors(xy, truth_k)
                scores[h]["paper_exact"].ade.append(ade)
                scores[h]["paper_exact"].fde.append(fde)

    def gaps(stamps):
        """Messages missing from a regular stream (more than 1.5 median spacings between two)."""
        d = np.diff(np.sort(np.asarray(stamps, dtype=np.int64)))
        if d.size == 0:
            return 0
        step = np.median(d)
        return int(np.sum(np.maximum(np.round(d / step) - 1, 0)[d > 1.5 * step]))

    missing = {"ground_truth": gaps([s for s, _ in truth]),
               "tracked_predictions": gaps([s for s, _ in preds["tracked"]]),
               "paper_exact_predictions": gaps([s for s, _ in preds["paper_exact"]])}
    if any(missing.values()):
        print("WARNING: messages missing from the recording (dropped under load?): %s" % missing)
    return {
        "bag": bag_path,
        "missing_messages": missing,
        "scenario_duration_s": duration_s,
        "horizons_s": list(horizons_s),
        "models": {m: MODEL_TITLES[m] for m in MODELS},
        "prediction_messages": len(preds["tracked"]),
        "cv_heading": {"sigma_deg": heading_sigma_deg, "samples": cv_samples, "seed": seed},
        "paper_exact": {"speed_mps": paper_speed_mps, "heading_deg": paper_heading_deg},
        "scored": ("every tracked prediction with t0 + h inside the scenario; whole dynamic_grid; truth = "
                   "footprints at t0 + h of the pedestrians observed in the dynamic layer at t0 (*_all: of "
                   "every pedestrian); Soft-IoU / AUC over samples with non-empty truth"),
        "results": {"%g" % h: {m: scores[h][m].summary() for m in MODELS} for h in horizons_s},
        "tracking": {
            "by_group": {name: {"frames": g["frames"], "tracked_fraction": g["tracked"] / g["frames"],
                                "split_frames": g["split"],
                                "speed_error_median_mps": (float(np.median(g["speed_errors"]))
                                                           if g["speed_errors"] else None)}
                         for name, g in sorted(tracking.items())},
            "definition": ("per update of the tracked nodelet and pedestrian observed in the dynamic layer in "
                           "every update of the last %.0f s: tracked = a confirmed track within %.2f m of its "
                           "footprint (speed error of the nearest), split = two or more within %.2f m that are "
                           "nearer to it than to any other pedestrian"
                           % (TRACKING_AFTER_NS * 1e-9, TRACKED_RADIUS_M, SPLIT_RADIUS_M))},
        "brier_empty_prediction": {"%g" % h: (float(np.mean(v)) if v else None) for h, v in empty_brier.items()},
    }


def orderings(result):
    """Per scored horizon: the baselines this model beats ("beats") and those it does not ("not"),
    on Brier (lower) and Soft-IoU (higher) both; the empty prediction on Brier alone. Horizons
    whose truth is empty in every sample (nothing left to predict) are left out."""
    out = {}
    for h, per_model in result["results"].items():
        mine = per_model["tracked"]
        empty = result.get("brier_empty_prediction", {}).get(h)
        if not mine["samples"] or mine["brier"] is None or mine.get("samples_with_empty_truth") == mine["samples"]:
            continue
        beats, not_ = [], []
        if empty is not None:
            (beats if mine["brier"] < empty else not_).append("empty")
        for m in MODELS[1:]:
            s = per_model[m]
            if not s["samples"] or s["brier"] is None:
                continue
            ok = mine["brier"] < s["brier"] and (mine["soft_iou"] or 0.0) > (s["soft_iou"] or 0.0)
            (beats if ok else not_).append(m)
        out[h] = {"beats": beats, "not": not_}
    return out


def format_table(result, title=""):
    """The metrics as a fixed-width text table (one row per horizon and model)."""
    lines = []
    if title:
        lines.append(title)
    head = "%4s  %-22s %7s %10s %8s %7s %7s %6s %7s %7s %6s" % (
        "h[s]", "model", "samples", "Brier", "SoftIoU", "PR-AUC", "ROC-AUC", "ECE", "ADE[m]", "FDE[m]", "tracks")
    lines += [head, "-" * len(head)]
    fmt = lambda v, f: "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f % v  # noqa: E731
    for h, per_model in result["results"].items():
        for m, s in per_model.items():
            lines.append("%4s  %-22s %7d %10s %8s %7s %7s %6s %7s %7s %6d" % (
                h, MODEL_TITLES[m], s["samples"], fmt(s["brier"], "%.3e"), fmt(s["soft_iou"], "%.3f"),
                fmt(s["pr_auc"], "%.3f"), fmt(s["roc_auc"], "%.3f"), fmt(s["ece"], "%.1e"),
                fmt(s["ade_m"], "%.2f"), fmt(s["fde_m"], "%.2f"), s["tracks_scored"]))
    empty = result.get("brier_empty_prediction", {})
    lines.append("Brier of an empty prediction (nothing occupied anywhere): " + ", ".join(
        "%s s: %s" % (h, fmt(v, "%.3e")) for h, v in empty.items()))
    for h, o in orderings(result).items():
        lines.append("h = %s s: this model beats %s; not %s" % (
            h, ", ".join(MODEL_TITLES.get(m, m) for m in o["beats"]) or "none",
            ", ".join(MODEL_TITLES.get(m, m) for m in o["not"]) or "-"))
    for name, g in result.get("tracking", {}).get("by_group", {}).items():
        lines.append("Tracking (this model), %s: observed >= 1 s in %d updates, tracked in %.1f %%, split into "
                     "two tracks in %d, speed error median %s m/s" % (
                         name, g["frames"], 100.0 * g["tracked_fraction"], g["split_frames"],
                         fmt(g["speed_error_median_mps"], "%.2f")))
    return "\n".join(lines)


def main(argv=None):
    import argparse
    parser = argparse.ArgumentParser(description="Scores the occupancy prediction of a demo bag against ground truth.")
    parser.add_argument("bag")
    parser.add_argument("out_json")
    parser.add_argument("--heading-sigma-deg", type=float, default=25.0)
    parser.add_argument("--samples", type=int, default=64, help="Monte Carlo samples of the CV baseline")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", default=None,
                        help="occupancy_prediction.yaml for the paper-exact speed and heading "
                             "(default: the package's)")
    args = parser.parse_args(argv)
    import yaml
    path = args.config
    if path is None:
        import rospkg
        path = rospkg.RosPack().get_path("v2x_perception") + "/config/occupancy_prediction.yaml"
    with open(path) as f:
        cfg = yaml.safe_load(f)
    result = evaluate(args.bag, heading_sigma_deg=args.heading_sigma_deg, cv_samples=args.samples,
                      seed=args.seed, paper_speed_mps=float(cfg["paper_speed_mps"]),
                      paper_heading_deg=float(cfg["paper_heading_deg"]))
    result["orderings"] = orderings(result)
    with open(args.out_json, "w") as f:
        json.dump(result, f, indent=2)
    print(format_table(result, "prediction vs ground truth (%s, %d prediction messages)"
                       % (args.bag, result["prediction_messages"])))
    print("wrote %s" % args.out_json)
    return 0

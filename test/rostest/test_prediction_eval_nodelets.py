#!/usr/bin/python3
"""The prediction validation's two nodelets (launch/prediction_eval.launch) on the paper's scene.

Checks the wiring that make demo's prediction_report relies on, with the real nodelets:
both publish predicted_occupancy at the same stamps in their own mode; the layers hold the dynamic
occupancy alone (the static kerbs and sign post of the window, in static_grid, never appear); and,
scored against the ground truth with v2x_perception.prediction_eval, the paper's model (which knows the
pedestrian's 0.1 m/s in +Y) overlaps the true footprint 5 s later while "nothing moves" does not,
and the tracked model's positions beat "nothing moves" in ADE at 5 s; the pedestrian, completed
from the lidar's arc (issue 16), is one track centred on the truth (ADE at 1 s < 0.08 m) whose
horizon-0 footprint overlaps the true disc (Soft-IoU > 0.3; the arc gave 0.09); and this model
beats the empty prediction, nothing-moves and CV with sampled heading at 1 and 5 s (issue 16).

The test node waits for the scenario's last ground truth (wall-clock timeout, no fixed sleeps).
"""
import math
import unittest

import numpy as np
import rospy
from nav_msgs.msg import OccupancyGrid

from v2x_perception.msg import GroundTruth, PredictedOccupancy, TrackedObject, TrackedObjectArray
from v2x_perception.prediction_eval import baselines as B
from v2x_perception.prediction_eval import evaluation as E
from v2x_perception.prediction_eval import metrics as M
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import MessageCollector, stamp_seconds

START_S = 1.0
NS = "/prediction_eval/%s/"
MODELS = ("tracked", "paper_exact", "cv_heading", "nothing_moves", "empty")
#: This model's Brier score below this fraction of each baseline's (and its Soft-IoU above the
#: baseline's divided by it), per horizon [s]. At 1 s, within the first 26 s of the scene, CV with
#: sampled heading (the same tracks, no spread but the heading's) is as good: within 10 %.
MARGIN = {1.0: {"*": 0.8, "cv_heading": 1.1}, 5.0: {"*": 0.8, "cv_heading": 0.9}}
#: ... and below this multiple of the paper-exact oracle's (told the true speed and direction).
ORACLE_REACH = 1.75


def _layer(msg, horizon_s):
    k = int(np.argmin(np.abs(np.asarray(msg.horizons_s) - horizon_s)))
    assert abs(msg.horizons_s[k] - horizon_s) < 1e-3
    n = msg.info.width * msg.info.height
    data = np.frombuffer(msg.data, dtype=np.int8) if isinstance(msg.data, bytes) else np.asarray(msg.data, np.int8)
    return data[k * n:(k + 1) * n].reshape(msg.info.height, msg.info.width)


class TestPredictionEval(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.end_s = START_S + rospy.get_param("~duration_s")
        cls.pred = {m: MessageCollector(NS % m + "predicted_occupancy", PredictedOccupancy, queue_size=200)
                    for m in ("tracked", "paper_exact")}
        cls.tracks = MessageCollector(NS % "tracked" + "tracked_objects", TrackedObjectArray)
        cls.dynamic = MessageCollector("/dynamic_grid", OccupancyGrid, queue_size=1000)
        cls.static = MessageCollector("/static_grid", OccupancyGrid, queue_size=1000)
        cls.gt = MessageCollector("/ground_truth", GroundTruth)  # last: the simulator waits for it
        ok = cls.gt.wait_for(lambda m: bool(m) and stamp_seconds(m[-1]) >= cls.end_s - 0.05, timeout_s=100)
        assert ok, "scenario did not reach %.1f s" % cls.end_s
        for c in list(cls.pred.values()) + [cls.tracks]:
            c.wait_for(lambda m: bool(m) and stamp_seconds(m[-1]) >= cls.end_s - 0.3, timeout_s=30)
        cls.p = {m: c.snapshot() for m, c in cls.pred.items()}
        cls.track_msgs, cls.gt_msgs = cls.tracks.snapshot(), cls.gt.snapshot()
        cls.dyn = {m.header.stamp.to_nsec(): m for m in cls.dynamic.snapshot()}
        cls.static_msgs = cls.static.snapshot()
        cls.truth_at = E._Stamped([(m.header.stamp.to_nsec(), m) for m in cls.gt_msgs])

    def test_both_models_publish_at_the_same_stamps_in_their_mode(self):
        for m, mode in (("tracked", PredictedOccupancy.MODE_TRACKED), ("paper_exact", PredictedOccupancy.MODE_PAPER_EXACT)):
            self.assertGreaterEqual(len(self.p[m]), 40, "%s: %d predictions" % (m, len(self.p[m])))
            self.assertTrue(all(msg.mode == mode for msg in self.p[m]), m)
            self.assertEqual(len(self.p[m][0].horizons_s), 31)
        a = {msg.header.stamp for msg in self.p["tracked"]}
        b = {msg.header.stamp for msg in self.p["paper_exact"]}
        self.assertGreaterEqual(len(a & b), 0.9 * len(a), "stamps differ: %d common of %d" % (len(a & b), len(a)))

    def test_layers_hold_the_dynamic_occupancy_only(self):
        info = self.static_msgs[-1].info
        static_band = np.asarray(self.static_msgs[-1].data, np.int8).reshape(info.height, info.width)
        self.assertGreater(np.count_nonzero(static_band == 100), 30, "the window holds no static structure")
        geometry = E.geometry_of(info)
        checked = 0
        for m in ("tracked", "paper_exact"):
            for msg in self.p[m]:
                gt = self.truth_at.get(msg.header.stamp.to_nsec())
                ped = gt.pedestrians[0]
                for h in (0.0, 5.0):
                    layer = _layer(msg, h)
                    # Static layer unknown: every cell is -1 (no object) or an object's band; with a
                    # static layer the seen-free road would be 0 and the kerbs 100.
                    self.assertTrue(np.isin(layer, (-1, 20, 40, 70, 100)).all(), "%s: values %s"
                                    % (m, np.unique(layer)))
                    rows, cols = np.nonzero(layer >= 20)
                    if rows.size == 0:
                        continue
                    x = geometry.origin_x_m + (cols + 0.5) * geometry.resolution_m
                    y = geometry.origin_y_m + (rows + 0.5) * geometry.resolution_m
                    # No static structure (kerbs, the sign post) away from the pedestrian; and nothing
                    # farther than the walk of 5 s (0.5 m) plus a young track's spread and footprint.
                    d = np.hypot(x - ped.position.x, y - ped.position.y)
                    on_static = (static_band[rows, cols] == 100) & (d > 1.0)
                    self.assertFalse(on_static.any(), "%s t0 = %.1f h = %g: %d static cells in the prediction"
                                     % (m, stamp_seconds(msg) - START_S, h, np.count_nonzero(on_static)))
                    far = d > 2.5
                    self.assertFalse(far.any(), "%s t0 = %.1f h = %g: %d cells far from the pedestrian"
                                     % (m, stamp_seconds(msg) - START_S, h, np.count_nonzero(far)))
                    checked += 1
        self.assertGreater(checked, 20)

    def test_scores_against_ground_truth(self):
        horizon = 5.0
        paper, still, ade = [], [], {"tracked": [], "nothing_moves": []}
        for msg in self.p["paper_exact"]:
            t0 = msg.header.stamp.to_nsec()
            future = self.truth_at.get(t0 + int(horizon * 1e9))
            dyn = self.dyn.get(t0)
            if future is None or dyn is None or stamp_seconds(msg) < START_S + 3.0:
                continue
            geometry = E.geometry_of(msg.info)
            truth = E.rasterise_footprints(geometry, future.pedestrians)
            paper.append(M.soft_iou(M.band_probability(_layer(msg, horizon)), truth))
            still.append(M.soft_iou(M.band_probability(np.asarray(dyn.data, np.int8).reshape(truth.shape)), truth))
        self.assertGreaterEqual(len(paper), 15, "too few scored predictions")
        print("Soft-IoU at 5 s: paper_exact %.3f, nothing moves %.3f (%d samples)"
              % (np.mean(paper), np.mean(still), len(paper)), flush=True)
        self.assertGreater(np.mean(paper), 0.03)
        self.assertGreater(np.mean(paper), 3.0 * np.mean(still) + 0.01)
        for msg in self.track_msgs:
            t0 = msg.header.stamp.to_nsec()
            futures = [self.truth_at.get(t0 + int(k * 1e9)) for k in range(1, 6)]
            conf = [o for o in msg.objects if o.state != TrackedObject.STATE_TENTATIVE]
            # From 5 s on: the velocity estimate has settled (the track is confirmed after ~2 s).
            if any(f is None for f in futures) or not conf or stamp_seconds(msg) < START_S + 5.0:
                continue
            o = conf[0]
            truth_xy = np.array([[f.pedestrians[0].position.x, f.pedestrians[0].position.y] for f in futures])
            p0 = np.array([o.position.x, o.position.y])
            v = np.array([o.velocity.x, o.velocity.y]) if o.moving else np.zeros(2)
            steps = np.arange(1, 6)[:, None]
            ade["tracked"].append(M.displacement_errors(p0 + v * steps, truth_xy)[0])
            ade["nothing_moves"].append(M.displacement_errors(np.repeat(p0[None], 5, 0), truth_xy)[0])
        self.assertGreaterEqual(len(ade["tracked"]), 15)
        print("ADE over 5 s: tracked %.3f m, nothing moves %.3f m" % (np.mean(ade["tracked"]),
                                                                    np.mean(ade["nothing_moves"])), flush=True)
        self.assertLess(np.mean(ade["tracked"]), 0.8 * np.mean(ade["nothing_moves"]))


    def test_the_whole_pedestrian_one_track_where_it_is(self):
        """Issue 16: the track and footprint of the lidar's near-side arc completed to the whole
        pedestrian: one track, centred on the truth (the arc's centroid sat ~0.2 m toward the
        lidar), and the horizon-0 footprint overlapping the true disc."""
        errors_1s, soft_iou, updates = [], [], 0
        for msg in self.track_msgs:
            t0 = msg.header.stamp.to_nsec()
            gt, future = self.truth_at.get(t0), self.truth_at.get(t0 + 1_000_000_000)
            if gt is None or future is None or stamp_seconds(msg) < START_S + 5.0:
                continue
            ped = gt.pedestrians[0]
            held = [o for o in msg.objects if o.state != TrackedObject.STATE_TENTATIVE]
            near = [o for o in held if E.footprint_distance(ped, o.position.x, o.position.y) < E.SPLIT_RADIUS_M]
            self.assertLessEqual(len(near), 1, "%.1f s: %d tracks on one pedestrian" % (stamp_seconds(msg), len(near)))
            updates += 1
            if near:
                o = near[0]
                v = np.array([o.velocity.x, o.velocity.y]) if o.moving else np.zeros(2)
                p1 = np.array([o.position.x, o.position.y]) + v
                f = future.pedestrians[0].position
                errors_1s.append(float(np.hypot(p1[0] - f.x, p1[1] - f.y)))
        for msg in self.p["tracked"]:
            gt = self.truth_at.get(msg.header.stamp.to_nsec())
            if gt is None or stamp_seconds(msg) < START_S + 5.0:
                continue
            truth = E.rasterise_footprints(E.geometry_of(msg.info), gt.pedestrians)
            soft_iou.append(M.soft_iou(M.band_probability(_layer(msg, 0.0)), truth))
        self.assertGreaterEqual(updates, 15)
        self.assertGreaterEqual(len(errors_1s), 0.9 * updates, "the pedestrian is not tracked")
        print("issue 16: ADE at 1 s %.3f m, Soft-IoU at h = 0 %.3f" % (np.mean(errors_1s), np.mean(soft_iou)),
              flush=True)
        self.assertLess(np.mean(errors_1s), 0.08)
        self.assertGreater(np.mean(soft_iou), 0.3)

    def test_tracked_beats_the_baselines(self):
        """Issue 16: with its track settled (t0 >= 5 s), this model beats the empty prediction,
        nothing-moves (both by 20 %) and constant velocity with sampled heading (the same track,
        headings drawn from N(estimate, 25 deg), 64 samples, seeded; by 10 % at 5 s, within 10 %
        at 1 s) on Brier and Soft-IoU, and comes within 1.75x of the paper-exact oracle (told the
        true motion). (One run: 1 s 9.0 vs CV 9.1, 5 s 13.6 vs CV 17.0 and oracle 9.4 [1e-4].)"""
        rng = np.random.default_rng(0)
        tracks_at = E._Stamped([(m.header.stamp.to_nsec(), m) for m in self.track_msgs])
        paper_at = E._Stamped([(m.header.stamp.to_nsec(), m) for m in self.p["paper_exact"]])
        for horizon in (1.0, 5.0):
            brier, iou = {m: [] for m in MODELS}, {m: [] for m in MODELS}
            for msg in self.p["tracked"]:
                t0 = msg.header.stamp.to_nsec()
                future = self.truth_at.get(t0 + int(horizon * 1e9))
                dyn, trk, paper = self.dyn.get(t0), tracks_at.get(t0), paper_at.get(t0)
                if future is None or dyn is None or trk is None or paper is None or stamp_seconds(msg) < START_S + 5.0:
                    continue
                geometry = E.geometry_of(msg.info)
                truth = E.rasterise_footprints(geometry, future.pedestrians)
                confirmed = [E.track_state(o) for o in E._confirmed(trk)]
                headings = [B.sample_headings(c.heading_rad, math.radians(25.0), 64, rng) for c in confirmed]
                grids = {"tracked": M.band_probability(_layer(msg, horizon)),
                         "paper_exact": M.band_probability(_layer(paper, horizon)),
                         "cv_heading": M.quantize(B.cv_sampled_heading_occupancy(geometry, confirmed, headings, horizon)),
                         "nothing_moves": M.band_probability(np.asarray(dyn.data, np.int8).reshape(truth.shape)),
                         "empty": np.zeros(truth.shape)}
                for m, g in grids.items():
                    brier[m].append(M.brier_score(g, truth))
                    iou[m].append(M.soft_iou(g, truth) if m != "empty" else 0.0)
            self.assertGreaterEqual(len(brier["tracked"]), 15, "h = %g s: too few scored predictions" % horizon)
            b = {m: float(np.mean(v)) for m, v in brier.items()}
            q = {m: float(np.mean(v)) for m, v in iou.items()}
            print("h = %g s (%d samples): Brier [1e-4] %s; Soft-IoU %s" % (
                horizon, len(brier["tracked"]), ", ".join("%s %.3f" % (m, 1e4 * v) for m, v in b.items()),
                ", ".join("%s %.3f" % (m, v) for m, v in q.items())), flush=True)
            for m in ("empty", "nothing_moves", "cv_heading"):
                margin = MARGIN[horizon].get(m, MARGIN[horizon]["*"])
                self.assertLess(b["tracked"], margin * b[m], "h = %g s: Brier not below %g x %s's" % (horizon, margin, m))
                if m != "empty":
                    self.assertGreater(q["tracked"], q[m] / margin, "h = %g s: Soft-IoU not above %s's / %g"
                                       % (horizon, m, margin))
            self.assertLess(b["tracked"], ORACLE_REACH * b["paper_exact"], "h = %g s: far from the oracle" % horizon)


if __name__ == "__main__":
    rospy.init_node("test_prediction_eval")
    rostest_runner.rosrun("v2x_perception", "test_prediction_eval", TestPredictionEval)

#!/usr/bin/python3
"""OccupancyPredictionNodelet on the simulated scenes, against the simulator's ground truth.

single_pedestrian (the paper's Fig. 7 pedestrian, 0.1 m/s in +Y): the estimated velocity
converges to 0.1 m/s, and the highest predicted band at t = 5 s lies near the true position 5 s
later. mixed: the standing pedestrians are predicted not to move. Both: one track per pedestrian.

The test node waits for the scenario's last ground truth (wall-clock timeout, no fixed sleeps),
then checks every update recorded.
"""
import math
import unittest

import numpy as np
import rospy
from nav_msgs.msg import OccupancyGrid

from v2x_perception.msg import GroundTruth, PredictedOccupancy, TrackedObject, TrackedObjectArray
from v2x_perception.prediction_eval import evaluation as E
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import MessageCollector, stamp_seconds

START_S = 1.0            # scenario t = 0 in ROS time (start_time_s of the .test)
# The pedestrian stands in the scene from the start, so the grid first holds it as static (never
# seen free); only the cells it walks into are dynamic evidence, and the cluster's centroid moves
# at half its speed until it has left its start footprint (0.5 m at 0.1 m/s: 5 s). The velocity
# must be converged this long after the start.
CONVERGED_AFTER_S = 12.0
SPEED_TOL_MPS = 0.04     # |speed - 0.1| within this after convergence
HEADING_TOL_DEG = 30.0   # direction within this of +Y after convergence
PEAK_TOL_M = 0.4         # highest predicted band at t = 5 s within this of the true position
STANDING_MOVING_MAX = 0.1  # at most this fraction of a standing pedestrian's updates "moving"


def nearest(msgs, stamp_s):
    return min(msgs, key=lambda m: abs(stamp_seconds(m) - stamp_s))


class _PredictionTest(unittest.TestCase):
    """Collects the run of the scenario given as ~scenario; the subclasses check it."""

    @classmethod
    def setUpClass(cls):
        cls.scenario = rospy.get_param("~scenario")
        cls.end_s = START_S + rospy.get_param("~duration_s")
        cls.tracks = MessageCollector("tracked_objects", TrackedObjectArray)
        cls.prediction = MessageCollector("predicted_occupancy", PredictedOccupancy, queue_size=100)
        cls.static = MessageCollector("static_grid", OccupancyGrid, queue_size=1000)
        cls.gt = MessageCollector("ground_truth", GroundTruth)  # last: the simulator waits for it
        ok = cls.gt.wait_for(lambda m: bool(m) and stamp_seconds(m[-1]) >= cls.end_s - 0.05, timeout_s=90)
        assert ok, "scenario did not reach %.1f s" % cls.end_s
        # The last grids of the last scan are on their way: wait for the update of the end.
        cls.tracks.wait_for(lambda m: bool(m) and stamp_seconds(m[-1]) >= cls.end_s - 0.6, timeout_s=30)
        cls.gt_msgs, cls.track_msgs = cls.gt.snapshot(), cls.tracks.snapshot()
        cls.pred_msgs, cls.static_msgs = cls.prediction.snapshot(), cls.static.snapshot()

    def _layer(self, msg, horizon_s):
        k = int(np.argmin(np.abs(np.asarray(msg.horizons_s) - horizon_s)))
        self.assertAlmostEqual(msg.horizons_s[k], horizon_s, places=3)
        n = msg.info.width * msg.info.height
        self.assertEqual(len(msg.data), n * len(msg.horizons_s))
        data = np.frombuffer(msg.data, dtype=np.int8) if isinstance(msg.data, bytes) else np.asarray(msg.data, np.int8)
        return data[k * n:(k + 1) * n].reshape(msg.info.height, msg.info.width)

    @staticmethod
    def _cell_centres(info, rows, cols):
        return (info.origin.position.x + (cols + 0.5) * info.resolution,
                info.origin.position.y + (rows + 0.5) * info.resolution)

    def test_one_track_per_pedestrian(self):
        """Issue 16: one object, one track. No update holds two confirmed tracks near one
        pedestrian's footprint that are nearer to it than to any other (the split count of
        prediction_report, v2x_perception.prediction_eval.evaluation)."""
        checked = 0
        for msg in self.track_msgs:
            gt = nearest(self.gt_msgs, stamp_seconds(msg))
            held = [o for o in msg.objects if o.state != TrackedObject.STATE_TENTATIVE]
            if not held or not gt.pedestrians:
                continue
            dist = [[E.footprint_distance(p, o.position.x, o.position.y) for o in held] for p in gt.pedestrians]
            owner = [min(range(len(dist)), key=lambda i: dist[i][k]) for k in range(len(held))]
            for i, p in enumerate(gt.pedestrians):
                split = [held[k].id for k in range(len(held)) if owner[k] == i and dist[i][k] < E.SPLIT_RADIUS_M]
                self.assertLessEqual(len(split), 1, "t = %.1f s: tracks %s on pedestrian %d"
                                     % (stamp_seconds(msg) - START_S, split, p.id))
            checked += 1
        self.assertGreaterEqual(checked, 10, "too few updates with tracks")

    def _walker_samples(self):
        """(tracks msg, nearest confirmed track, true pedestrian) after convergence."""
        out = []
        for msg in self.track_msgs:
            t = stamp_seconds(msg)
            if t < START_S + CONVERGED_AFTER_S:
                continue
            ped = nearest(self.gt_msgs, t).pedestrians[0]
            conf = [o for o in msg.objects if o.state != TrackedObject.STATE_TENTATIVE]
            best = min(conf, key=lambda o: math.hypot(o.position.x - ped.position.x, o.position.y - ped.position.y),
                       default=None)
            out.append((msg, best, ped))
        return out



class TestSinglePedestrian(_PredictionTest):
    def test_walker_velocity_converges(self):
        samples = self._walker_samples()
        self.assertGreaterEqual(len(samples), 8, "too few updates after convergence: %d track messages, "
                                "last stamp %s, objects per message %s" % (
                                    len(self.track_msgs), self.track_msgs and stamp_seconds(self.track_msgs[-1]),
                                    [len(m.objects) for m in self.track_msgs]))
        for msg, track, ped in samples:
            t = stamp_seconds(msg) - START_S
            self.assertIsNotNone(track, "t = %.1f s: no confirmed track" % t)
            d = math.hypot(track.position.x - ped.position.x, track.position.y - ped.position.y)
            self.assertLess(d, 0.5, "t = %.1f s: track %.2f m from the pedestrian" % (t, d))
            self.assertLess(abs(track.speed - 0.1), SPEED_TOL_MPS,
                            "t = %.1f s: speed %.3f m/s (+- %.3f), truth 0.1" % (t, track.speed, track.speed_std))
            heading_err = math.degrees(abs(math.atan2(math.sin(track.heading - math.pi / 2),
                                                      math.cos(track.heading - math.pi / 2))))
            self.assertLess(heading_err, HEADING_TOL_DEG, "t = %.1f s: heading off by %.0f deg" % (t, heading_err))
            self.assertTrue(track.moving, "t = %.1f s: walker predicted to stand (speed %.3f +- %.3f m/s)" % (
                t, track.speed, track.speed_std))

    def test_walker_peak_at_5s_near_truth(self):
        checked = 0
        for msg in self.pred_msgs:
            t0 = stamp_seconds(msg)
            if t0 < START_S + CONVERGED_AFTER_S or t0 + 5.0 > self.end_s:
                continue
            static = [s for s in self.static_msgs if s.header.stamp == msg.header.stamp]
            self.assertTrue(static, "no static_grid at %.2f" % t0)
            static_band = np.asarray(static[0].data, np.int8).reshape(msg.info.height, msg.info.width)
            layer = self._layer(msg, 5.0)
            # Cells the prediction raises above the static layer: the dynamic part.
            raised = layer > static_band
            layer0 = self._layer(msg, 0.0)
            tr = nearest(self.track_msgs, t0)
            self.assertTrue(raised.any(), "t0 = %.1f: nothing predicted at t = 5 s (t = 0: %d cells raised, max %d; "
                            "tracks %s)" % (t0 - START_S, np.count_nonzero(layer0 > static_band), layer0.max(),
                                            [(o.id, o.state, round(o.speed, 3), len(o.footprint_cells))
                                             for o in tr.objects]))
            top = raised & (layer == layer[raised].max())
            rows, cols = np.nonzero(top)
            x, y = self._cell_centres(msg.info, rows, cols)
            ped = nearest(self.gt_msgs, t0 + 5.0).pedestrians[0]
            d = math.hypot(x.mean() - ped.position.x, y.mean() - ped.position.y)
            self.assertLess(d, PEAK_TOL_M, "t0 = %.1f: band-%d peak at (%.2f, %.2f), pedestrian at (%.2f, %.2f) "
                            "5 s later" % (t0 - START_S, layer[raised].max(), x.mean(), y.mean(),
                                           ped.position.x, ped.position.y))
            checked += 1
        self.assertGreaterEqual(checked, 3, "too few predictions checked")



class TestMixed(_PredictionTest):
    def test_standing_pedestrians_predicted_not_to_move(self):
        # Pedestrians standing from the start are never seen free, so the grid holds them in the
        # static layer; either way they must stay occupied at t = 5 s where they stand, and no
        # track on them may be predicted to move.
        ever_moving = {p.id for m in self.gt_msgs for p in m.pedestrians if p.moving}
        standing = [p for p in self.gt_msgs[0].pedestrians if p.id not in ever_moving]
        self.assertGreaterEqual(len(standing), 4)
        tracks = {m.header.stamp: m for m in self.track_msgs}
        stats = {p.id: [0, 0, 0] for p in standing}  # id -> [occupied at 0 s, ... and at 5 s, moving track on it]
        for pred in self.pred_msgs:
            t0 = stamp_seconds(pred)
            if t0 < START_S + 2.0:
                continue
            occ = {}
            for h in (0.0, 5.0):
                rows, cols = np.nonzero(self._layer(pred, h) >= 70)
                occ[h] = self._cell_centres(pred.info, rows, cols)
            msg = tracks.get(pred.header.stamp)
            self.assertIsNotNone(msg, "no tracked_objects for the prediction at %.2f" % t0)
            gt = nearest(self.gt_msgs, t0)
            walkers = [w for w in gt.pedestrians if w.id in ever_moving]
            for p in standing:
                if any(math.hypot(w.position.x - p.position.x, w.position.y - p.position.y) < 1.5 for w in walkers):
                    continue  # a walker close by may merge with it into one moving cluster
                def occupied(h):
                    x, y = occ[h]
                    return bool(np.any(np.hypot(x - p.position.x, y - p.position.y) < p.radius + 0.1))
                if not occupied(0.0):
                    continue  # not (yet) seen by the grid: nothing to predict
                s = stats[p.id]
                s[0] += 1
                s[1] += occupied(5.0)
                s[2] += any(o.moving and o.state != TrackedObject.STATE_TENTATIVE and
                            math.hypot(o.position.x - p.position.x, o.position.y - p.position.y) < p.radius + 0.2
                            for o in msg.objects)
        print("standing pedestrians {id: [occupied at 0 s, and at 5 s, moving track on it]}: %s" % stats, flush=True)
        seen = {pid: st for pid, st in stats.items() if st[0] >= 10}
        self.assertGreaterEqual(len(seen), 3, "fewer than 3 standing pedestrians in the grid: %s" % stats)
        for pid, (n, occupied, moving) in seen.items():
            self.assertGreaterEqual(occupied, 0.9 * n, "pedestrian %d: occupied at t = 5 s in %d of %d predictions"
                                    % (pid, occupied, n))
            self.assertLessEqual(moving, STANDING_MOVING_MAX * n, "pedestrian %d: a moving track on it in %d of %d"
                                 % (pid, moving, n))


if __name__ == "__main__":
    rospy.init_node("test_occupancy_prediction")
    case = {"single_pedestrian": TestSinglePedestrian, "mixed": TestMixed}[rospy.get_param("~scenario")]
    rostest_runner.rosrun("v2x_perception", "test_occupancy_prediction", case)

#!/usr/bin/python3
"""The Gmapping chain: real Intel lab map -> BinaryGridConversionNodelet -> OccupancyPredictionNodelet.

The prediction takes the converted map (prob_map, 4000 x 4000 at 0.05 m, origin (-100, -100)) as its
static layer, resampled onto its dynamic grid (200 x 200 at 0.05 m in map, 10 m x 10 m around the
lab's top corridor, origin 0.01 m off the map's cell edges so that every cell centre has one nearest
map cell). This node is the simulated pedestrian: a disc (radius 0.25 m, dynamic band 100) walking
along the corridor at 0.5 m/s in +x, one dynamic_grid per 0.2 s of stamps, in lockstep (grid k, then
wait for the tracks and the prediction of that stamp). The first grids go out before the map.

Checks: before the map the static cells are unknown (-1); once prob_map is there the horizon-0 layer
equals, away from the pedestrian, the Table 1 band of the prob_map cell under each grid cell centre
(the walls of the real map >= 70, free space 0); the pedestrian is one confirmed moving track on the
truth with its speed and heading; its predicted footprint at 2 s lies 1 m further along its path.

Maps go out as raw serialized bytes and prob_map comes back through rospy.AnyMsg, parsed with numpy
(a 16 MB OccupancyGrid through genpy's int8[] code would take seconds).
"""
import math
import os
import threading
import time
import unittest

import numpy as np
import rospy
from nav_msgs.msg import OccupancyGrid
from scipy import ndimage

from v2x_perception.msg import PredictedOccupancy, TrackedObject, TrackedObjectArray
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.raw_grid import parse_grid as parse, raw_occupancy_grid_class, shared_data_dir
from v2x_perception.testing.wait import wait_for

RawOccupancyGrid = raw_occupancy_grid_class()




FINAL = os.path.join(shared_data_dir(), "intel_gmapping_map.bag")

# The dynamic grid (frame map): inside the Intel map's known area, the top corridor (free from
# y = -0.6 to 0.7 m for x in 0.5 .. 7.5 m) across it, rooms, walls and unknown cells around.
FRAME = "map"
RES_M = 0.05
WIDTH = HEIGHT = 200
ORIGIN_M = (0.01, -4.99)
# The pedestrian.
START_M = np.array([1.0, 0.1])
VELOCITY_MPS = np.array([0.5, 0.0])
RADIUS_M = 0.25
T0_NS = 100 * 10 ** 9
DT_NS = 200 * 10 ** 6
GRIDS_BEFORE_MAP = 5     # dynamic grids published before the map
GRIDS = 30               # in all (6 s of stamps)
CONVERGED_FROM = 20      # tracks and predictions checked from this grid on
# Checks.
EXCLUDE_M = 0.8          # static cells checked farther than this from the pedestrian
HORIZON_S = 2.0
POSITION_TOL_M = 0.1
SPEED_TOL_MPS = 0.05
HEADING_TOL_DEG = 5.0
FOOTPRINT_TOL_M = 0.15   # predicted footprint's centre at 2 s from the true position then
RUN_TIME_MAX_S = 60.0





def cell_centres():
    """(x, y) [m] of the dynamic grid's cell centres, (HEIGHT, WIDTH) each."""
    cols, rows = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    return ORIGIN_M[0] + (cols + 0.5) * RES_M, ORIGIN_M[1] + (rows + 0.5) * RES_M


def under_centres(grid, res, origin):
    """Value of ``grid`` (rows = y) in the cell under each dynamic-grid cell centre (nearest cell)."""
    x, y = cell_centres()
    fx, fy = (x - origin[0]) / res, (y - origin[1]) / res
    # No centre may lie on a cell edge (the lookup would be ambiguous).
    assert np.min(np.abs(fx - np.round(fx))) > 0.05 and np.min(np.abs(fy - np.round(fy))) > 0.05
    return grid[np.floor(fy).astype(int), np.floor(fx).astype(int)]


def truth(k):
    return START_M + VELOCITY_MPS * (k * DT_NS * 1e-9)


def dynamic_grid(k):
    msg = OccupancyGrid()
    stamp = T0_NS + k * DT_NS
    msg.header.stamp = rospy.Time(stamp // 10 ** 9, stamp % 10 ** 9)
    msg.header.frame_id = FRAME
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = RES_M
    msg.info.width, msg.info.height = WIDTH, HEIGHT
    msg.info.origin.position.x, msg.info.origin.position.y = ORIGIN_M
    msg.info.origin.orientation.w = 1.0
    x, y = cell_centres()
    p = truth(k)
    data = np.where(np.hypot(x - p[0], y - p[1]) <= RADIUS_M, 100, 0).astype(np.int8)
    msg.data = data.ravel().tolist()
    return msg


class _ByStamp:
    """Messages of a topic by header stamp [ns], with a wait on a stamp."""

    def __init__(self, topic, msg_type):
        self.cond = threading.Condition()
        self.msgs = {}
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=50)

    def _cb(self, msg):
        with self.cond:
            self.msgs[msg.header.stamp.to_nsec()] = msg
            self.cond.notify_all()

    def wait(self, stamp_ns, timeout_s=60.0):
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while stamp_ns not in self.msgs and not rospy.is_shutdown():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self.cond.wait(min(remaining, 0.5))
            return self.msgs.get(stamp_ns)


def layer(msg, horizon_s):
    k = int(np.argmin(np.abs(np.asarray(msg.horizons_s) - horizon_s)))
    assert abs(msg.horizons_s[k] - horizon_s) < 1e-3, msg.horizons_s
    n = msg.info.width * msg.info.height
    assert len(msg.data) == n * len(msg.horizons_s)
    data = np.frombuffer(msg.data, np.int8) if isinstance(msg.data, bytes) else np.asarray(msg.data, np.int8)
    return data[k * n:(k + 1) * n].reshape(msg.info.height, msg.info.width)


@unittest.skipUnless(os.path.exists(FINAL), "real data absent: %s (see README, Test data)" % FINAL)
class TestGmappingPrediction(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        import rosbag
        t_start = time.monotonic()
        cls.timing = {}
        with rosbag.Bag(FINAL) as bag:
            raw = next(m[1] for _, m, _ in bag.read_messages(topics=["/map"], raw=True))
        cls.raw_map = parse(raw)
        cls.prob_map = None
        prob_lock = threading.Lock()

        def on_prob_map(msg):
            with prob_lock:
                cls.prob_map = parse(msg._buff)

        prob_sub = rospy.Subscriber("prob_map", rospy.AnyMsg, on_prob_map, queue_size=1)
        map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1)
        grid_pub = rospy.Publisher("dynamic_grid", OccupancyGrid, queue_size=5)
        tracks = _ByStamp("tracked_objects", TrackedObjectArray)
        prediction = _ByStamp("predicted_occupancy", PredictedOccupancy)
        connected = wait_for(lambda: (map_pub.get_num_connections() > 0 and grid_pub.get_num_connections() > 0 and
                                      prob_sub.get_num_connections() > 0 and tracks.sub.get_num_connections() > 0 and
                                      prediction.sub.get_num_connections() > 0), timeout_s=60)
        assert connected, "nodelets not connected"
        cls.timing["connect"] = time.monotonic() - t_start

        cls.track_msgs, cls.pred_msgs = {}, {}
        cls.first_after_map = None
        t_walk = time.monotonic()
        for k in range(GRIDS):
            if k == GRIDS_BEFORE_MAP:
                t_map = time.monotonic()
                map_pub.publish(RawOccupancyGrid(raw))
                assert wait_for(lambda: cls.prob_map is not None, timeout_s=60), "no prob_map"
                cls.timing["conversion"] = time.monotonic() - t_map
                cls.first_after_map = k
            stamp = T0_NS + k * DT_NS
            grid_pub.publish(dynamic_grid(k))
            cls.track_msgs[k] = tracks.wait(stamp)
            assert cls.track_msgs[k] is not None, "no tracked_objects for grid %d" % k
            cls.pred_msgs[k] = prediction.wait(stamp)
            assert cls.pred_msgs[k] is not None, "no predicted_occupancy for grid %d" % k
        cls.timing["walk (%d grids)" % GRIDS] = time.monotonic() - t_walk - cls.timing["conversion"]
        cls.timing["total"] = time.monotonic() - t_start
        print("gmapping_prediction wall times [s]: %s" % {k: round(v, 2) for k, v in cls.timing.items()}, flush=True)
        for s in (prob_sub, tracks.sub, prediction.sub):
            s.unregister()

        frame, _, res, w, h, origin, data = cls.prob_map
        cls.expected = under_centres(data, res, origin)
        cls.raw_under = under_centres(cls.raw_map[6], cls.raw_map[2], cls.raw_map[5])
        cls.centres = cell_centres()

    def away(self, k):
        x, y = self.centres
        p = truth(k)
        return np.hypot(x - p[0], y - p[1]) > EXCLUDE_M

    def test_prob_map_is_the_converted_map(self):
        frame, _, res, w, h, origin, data = self.prob_map
        self.assertEqual((frame, w, h, origin), ("map", 4000, 4000, (-100.0, -100.0)))
        self.assertAlmostEqual(res, 0.05, places=6)
        # The window holds walls, free space and unknown cells of the real map.
        self.assertGreater(np.count_nonzero(self.raw_under == 100), 1000)
        self.assertGreater(np.count_nonzero(self.raw_under == 0), 20000)
        self.assertGreater(np.count_nonzero(self.raw_under == -1), 5000)

    def test_static_cells_unknown_before_the_map(self):
        for k in range(GRIDS_BEFORE_MAP):
            l0 = layer(self.pred_msgs[k], 0.0)[self.away(k)]
            self.assertTrue(np.all(l0 == -1), "grid %d (before the map): %d static cells known, bands %s" % (
                k, np.count_nonzero(l0 != -1), np.unique(l0)))

    def test_static_layer_is_the_converted_map(self):
        # prob_map reached this node before grid first_after_map went out; the nodelet got it at the
        # same time (one manager), but its callback may run one grid later at most.
        matched = []
        for k in range(self.first_after_map, GRIDS):
            away = self.away(k)
            l0 = layer(self.pred_msgs[k], 0.0)
            if np.all(l0[away] == -1) and not matched:
                continue
            wrong = away & (l0 != self.expected)
            self.assertFalse(wrong.any(), "grid %d: %d of %d cells differ from prob_map under the cell centre, "
                             "e.g. (row, col, got, expected) %s" % (
                                 k, np.count_nonzero(wrong), np.count_nonzero(away),
                                 [(r, c, l0[r, c], self.expected[r, c]) for r, c in zip(*np.nonzero(wrong))][:5]))
            # The real map's walls are occupied, its free space away from walls free, its unknown unknown.
            walls = self.raw_under == 100
            self.assertTrue(np.all(l0[away & walls] >= 70), "grid %d: Gmapping walls below band 70" % k)
            near = ndimage.binary_dilation(walls, iterations=3)
            free = away & (self.raw_under == 0) & ~near
            self.assertGreater(np.count_nonzero(free), 15000)
            self.assertTrue(np.all(l0[free] == 0), "grid %d: Gmapping free space not 0" % k)
            self.assertTrue(np.all(l0[away & (self.raw_under == -1) & ~near] == -1), "grid %d: unknown not -1" % k)
            matched.append(k)
        print("static layer = prob_map from grid %s (prob_map received before grid %d)" % (
            matched[:1], self.first_after_map), flush=True)
        self.assertTrue(matched, "the static layer never became the converted map")
        self.assertLessEqual(matched[0], self.first_after_map + 1, "prob_map used only from grid %d" % matched[0])
        self.assertEqual(matched, list(range(matched[0], GRIDS)))

    def test_pedestrian_tracked(self):
        worst = [0.0, 0.0, 0.0]  # position [m], speed [m/s], heading [deg] errors
        for k in range(CONVERGED_FROM, GRIDS):
            confirmed = [o for o in self.track_msgs[k].objects if o.state != TrackedObject.STATE_TENTATIVE]
            self.assertEqual(len(confirmed), 1, "grid %d: %d confirmed tracks" % (k, len(confirmed)))
            o, p = confirmed[0], truth(k)
            d = math.hypot(o.position.x - p[0], o.position.y - p[1])
            worst = np.maximum(worst, [d, abs(o.speed - 0.5), abs(math.degrees(o.heading))])
            print("grid %d: track at %.3f m, %.3f m/s, %.1f deg; worst so far %s" % (
                k, d, o.speed, math.degrees(o.heading), np.round(worst, 3)), flush=True)
            self.assertLess(d, POSITION_TOL_M, "grid %d: track %.3f m from the pedestrian" % (k, d))
            self.assertLess(abs(o.speed - 0.5), SPEED_TOL_MPS, "grid %d: speed %.3f m/s, truth 0.5" % (k, o.speed))
            self.assertLess(abs(math.degrees(o.heading)), HEADING_TOL_DEG, "grid %d: heading %.1f deg, truth 0" % (
                k, math.degrees(o.heading)))
            self.assertTrue(o.moving, "grid %d: the walker predicted to stand" % k)
            self.assertEqual(o.state, TrackedObject.STATE_CONFIRMED)

    def test_predicted_footprint_further_along_the_path(self):
        x, y = self.centres
        for k in range(CONVERGED_FROM, GRIDS):
            msg = self.pred_msgs[k]
            future = truth(k) + VELOCITY_MPS * HORIZON_S
            for h, where in ((0.0, truth(k)), (HORIZON_S, future)):
                lh = layer(msg, h)
                raised = lh > self.expected  # the dynamic part: above the static layer
                self.assertTrue(raised.any(), "grid %d: nothing predicted at %.0f s" % (k, h))
                far = np.hypot(x[raised] - where[0], y[raised] - where[1]).max()
                self.assertLess(far, 1.0, "grid %d, %.0f s: a raised cell %.2f m from the pedestrian" % (k, h, far))
                top = raised & (lh == lh[raised].max())
                peak = np.array([x[top].mean(), y[top].mean()])
                centre = np.array([x[raised].mean(), y[raised].mean()])
                print("grid %d, %.0f s: peak band %d %.3f m, centre %.3f m from the truth, farthest raised cell %.2f m"
                      % (k, h, lh[raised].max(), np.linalg.norm(peak - where), np.linalg.norm(centre - where), far),
                      flush=True)
                for name, c in (("peak", peak), ("centre", centre)):
                    d = np.linalg.norm(c - where)
                    self.assertLess(d, FOOTPRINT_TOL_M, "grid %d, %.0f s: %s of the footprint at (%.2f, %.2f), "
                                    "pedestrian at (%.2f, %.2f)" % (k, h, name, c[0], c[1], where[0], where[1]))

    def test_runs_fast(self):
        self.assertLess(self.timing["total"], RUN_TIME_MAX_S, self.timing)


if __name__ == "__main__":
    rospy.init_node("test_gmapping_prediction")
    rostest_runner.rosrun("v2x_perception", "test_gmapping_prediction", TestGmappingPrediction)

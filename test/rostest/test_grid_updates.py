#!/usr/bin/python3
"""Full grids vs. map_msgs/OccupancyGridUpdate (grid_updates.test).

The test node is the clock: one synthetic SICK scan at a time (a wall, a standing and a walking
pedestrian, as in test_dynamic_grid_nodelet), then it waits for what both chains publish at that
stamp. A receiver that applies every update to the last full grid, as rviz does, must hold the
grid the "full" nodelet sent (prob_grid and static_grid send one update per band of 16 rows with
changes, dynamic_grid one per scan), and the prediction fed by updates must equal the one fed by grids
(without the static layer: which of static_grid and dynamic_grid a prediction sees first is up to
the manager's threads, in either chain).
"""
import math
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from map_msgs.msg import OccupancyGridUpdate
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from v2x_perception.sim.geometry import cast_rays, directions_from_angles
from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner

N_BEAMS = 541
ANGLE_MIN = -3 * math.pi / 4
ANGLE_INC = math.radians(0.5)
RANGE_MAX = 20.0
SCAN_PERIOD = 0.04
FULL_PERIOD_S = 1.0
WALL = np.array([[6.025, -6.0, 6.025, 0.5], [6.025, 1.5, 6.025, 6.0]])
STANDING = (3.0, -2.5, 0.25)
LAYERS = ("prob_grid", "dynamic_grid", "static_grid")


def as_array(data, width, height):
    return np.array(data, dtype=np.int8).reshape(height, width)


class TestGridUpdates(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.full = {name: {} for name in LAYERS + ("predicted_grid",)}
        self.patched_full = {name: {} for name in LAYERS}   # stamp -> full grid sent by "patched"
        self.updates = {name: {} for name in LAYERS}        # stamp -> the updates of that scan
        self.patched_prediction = {}
        self.subs = []
        for name in LAYERS:
            self.subs.append(rospy.Subscriber("/full/" + name, OccupancyGrid, self._store,
                                              callback_args=self.full[name], queue_size=100))
            self.subs.append(rospy.Subscriber("/patched/" + name, OccupancyGrid, self._store,
                                              callback_args=self.patched_full[name], queue_size=100))
            self.subs.append(rospy.Subscriber("/patched/" + name + "_updates", OccupancyGridUpdate, self._append,
                                              callback_args=self.updates[name], queue_size=100))
        self.subs.append(rospy.Subscriber("/full/predicted_grid", OccupancyGrid, self._store,
                                          callback_args=self.full["predicted_grid"], queue_size=100))
        self.subs.append(rospy.Subscriber("/patched/predicted_grid", OccupancyGrid, self._store,
                                          callback_args=self.patched_prediction, queue_size=100))
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=10)
        self.tf_static = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = "map", "laser"
        t.transform.rotation.w = 1.0
        self.tf_static.sendTransform(t)
        self.t = 10.0
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
        self.assertTrue(wait_for(lambda: self.scan_pub.get_num_connections() > 0 and all(
            s.get_num_connections() > 0 for s in self.subs), timeout_s=60), "nodelets not connected")
        self.directions = directions_from_angles(ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS))

    def _store(self, msg, store):
        with self.lock:
            store[msg.header.stamp.to_nsec()] = msg

    def _append(self, msg, store):
        with self.lock:
            store.setdefault(msg.header.stamp.to_nsec(), []).append(msg)

    def _scan(self, circles):
        dist, _ = cast_rays((0.0, 0.0), self.directions, segments=WALL, circles=circles)
        msg = LaserScan()
        msg.header.stamp = rospy.Time.from_sec(self.t)
        msg.header.frame_id = "laser"
        msg.angle_min, msg.angle_increment = ANGLE_MIN, ANGLE_INC
        msg.angle_max = ANGLE_MIN + ANGLE_INC * (N_BEAMS - 1)
        msg.range_min, msg.range_max = 0.05, RANGE_MAX
        msg.scan_time = SCAN_PERIOD
        msg.ranges = [float(r) if r < RANGE_MAX else float("inf") for r in dist]
        return msg

    def test_updates_rebuild_the_full_grids_and_feed_the_prediction(self):
        held = {}          # layer -> the grid a receiver of "patched" holds
        full_at = {name: [] for name in LAYERS}
        update_cells = []
        messages = {name: [] for name in LAYERS}  # updates per scan
        full_cells = None
        predictions_compared = 0
        for k in range(150):  # 6 s: the walker crosses y = -2 .. +4 m at 1 m/s
            self.t += SCAN_PERIOD
            key = rospy.Time.from_sec(self.t).to_nsec()
            self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
            self.scan_pub.publish(self._scan([STANDING, (4.0, -2.0 + 1.0 * SCAN_PERIOD * k, 0.25)]))

            def arrived():
                return all(key in self.full[n] and (key in self.patched_full[n] or key in self.updates[n])
                           for n in LAYERS) and key in self.full["predicted_grid"] and key in self.patched_prediction
            self.assertTrue(wait_for(arrived, timeout_s=30), "step %d: not every output arrived" % k)
            for name in LAYERS:
                with self.lock:
                    ref = self.full[name].pop(key)
                    w, h = ref.info.width, ref.info.height
                    full_cells = w * h
                    expect = as_array(ref.data, w, h)
                    if key in self.patched_full[name]:
                        self.assertNotIn(key, self.updates[name], "%s: a full grid and an update for one scan" % name)
                        full = self.patched_full[name].pop(key)
                        held[name] = as_array(full.data, w, h).copy()
                        full_at[name].append(self.t)
                        np.testing.assert_array_equal(held[name], expect, "step %d: %s differs" % (k, name))
                        continue
                    self.assertIn(name, held, "%s: an update before any full grid" % name)
                cells = [0, 0]  # cells, messages

                def rebuilt():
                    # Every update of this scan received so far applied; the bands may still be on the way.
                    with self.lock:
                        for u in self.updates[name].pop(key, []):
                            if u.width and u.height:
                                held[name][u.y:u.y + u.height, u.x:u.x + u.width] = as_array(u.data, u.width, u.height)
                            cells[0] += u.width * u.height
                            cells[1] += 1
                    return np.array_equal(held[name], expect)
                rebuilt_in_time = wait_for(rebuilt, timeout_s=30)
                update_cells.append(cells[0])
                messages[name].append(cells[1])
                np.testing.assert_array_equal(held[name], expect, "step %d: %s rebuilt from updates differs%s" % (
                    k, name, "" if rebuilt_in_time else " after 30 s"))
            with self.lock:
                ref = self.full["predicted_grid"].pop(key)
                got = self.patched_prediction.pop(key)
                np.testing.assert_array_equal(as_array(got.data, got.info.width, got.info.height),
                                              as_array(ref.data, ref.info.width, ref.info.height),
                                              "step %d: prediction on updates differs" % k)
                predictions_compared += 1
        self.assertEqual(predictions_compared, 150)
        for name in LAYERS:
            gaps = np.diff(full_at[name])
            # The first scan, then one full grid per period of grid time.
            self.assertGreaterEqual(len(full_at[name]), 5, name)
            self.assertTrue(np.all(gaps >= FULL_PERIOD_S - 1e-6) and np.all(gaps < FULL_PERIOD_S + SCAN_PERIOD + 1e-6),
                            "%s: full grids at %s" % (name, full_at[name]))
        # One update per scan for the prediction's input; bands of rows for the others.
        self.assertEqual(set(messages["dynamic_grid"]), {1})
        self.assertGreater(max(messages["prob_grid"] + messages["static_grid"]), 1)
        # A pedestrian walking changes a small window: far less than a full grid on average.
        self.assertGreater(len(update_cells), 0)
        self.assertLess(np.mean(update_cells), 0.25 * full_cells, "updates as big as full grids")


if __name__ == "__main__":
    rospy.init_node("test_grid_updates")
    rostest_runner.rosrun("v2x_perception", "test_grid_updates", TestGridUpdates)

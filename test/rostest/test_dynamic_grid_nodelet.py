#!/usr/bin/python3
"""The DynamicGridNodelet on synthetic SICK scans of a pedestrian crossing in front of the sensor.

The test node is the clock: it publishes one scan at a time (sim time) and waits for the grids of
exactly that scan, so the result does not depend on the machine's load.

Scene (map frame, laser at the origin looking along +x, 270 deg / 0.5 deg / range_max 20 m):
a wall at x = 6 m with a door gap for y in [0.5, 1.5] (beams through it return no echo), a
standing pedestrian at (3, -2.5), and a pedestrian walking along x = 4 m in +y at 1 m/s.
"""
import math
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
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
WALL = np.array([[6.025, -6.0, 6.025, 0.5], [6.025, 1.5, 6.025, 6.0]])  # mid-cell
STANDING = (3.0, -2.5, 0.25)
WALK_X, WALK_R, WALK_SPEED = 4.0, 0.25, 1.0


class TestDynamicGridNodelet(unittest.TestCase):
    t = 10.0  # sim time [s], shared by the test methods: one nodelet, one clock

    def setUp(self):
        self.grids = {"prob_grid": {}, "static_grid": {}, "dynamic_grid": {}}
        self.lock = threading.Lock()
        self.subs = [rospy.Subscriber(name, OccupancyGrid, self._on_grid, callback_args=name, queue_size=50)
                     for name in self.grids]
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        self.tf_static = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = "map", "laser"
        t.transform.rotation.w = 1.0
        self.tf_static.sendTransform(t)
        self._tick(self.t)
        self.assertTrue(wait_for(lambda: self.scan_pub.get_num_connections() > 0 and all(
            s.get_num_connections() > 0 for s in self.subs), timeout_s=60), "nodelet not connected")
        self.directions = directions_from_angles(ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS))

    def _on_grid(self, msg, name):
        with self.lock:
            self.grids[name][msg.header.stamp.to_nsec()] = msg

    def _tick(self, t):
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(t)))

    def _ranges(self, circles):
        dist, _ = cast_rays((0.0, 0.0), self.directions, segments=WALL, circles=circles)
        return np.where(dist < RANGE_MAX, dist, np.inf)

    def _scan(self, ranges, frame="laser", n_angles=N_BEAMS):
        msg = LaserScan()
        msg.header.stamp = rospy.Time.from_sec(self.t)
        msg.header.frame_id = frame
        msg.angle_min, msg.angle_increment = ANGLE_MIN, ANGLE_INC
        msg.angle_max = ANGLE_MIN + ANGLE_INC * (n_angles - 1)
        msg.range_min, msg.range_max = 0.05, RANGE_MAX
        msg.scan_time, msg.time_increment = SCAN_PERIOD, SCAN_PERIOD / 1080
        msg.ranges = [float(r) for r in ranges]
        return msg

    def _step(self, ranges, expect_output=True, **kwargs):
        """Publishes one scan at the next time step; returns its {layer: int8 grid} or None."""
        TestDynamicGridNodelet.t += SCAN_PERIOD
        self._tick(self.t)
        self.scan_pub.publish(self._scan(ranges, **kwargs))
        key = rospy.Time.from_sec(self.t).to_nsec()
        if not expect_output:
            return None
        ok = wait_for(lambda: all(key in g for g in self.grids.values()), timeout_s=30)
        self.assertTrue(ok, "no grid for the scan at t=%.2f" % self.t)
        with self.lock:
            out = {name: self.grids[name].pop(key) for name in self.grids}
            for g in self.grids.values():
                g.clear()
        info = out["prob_grid"].info
        self.info = info
        return {name: np.array(m.data, dtype=np.int8).reshape(info.height, info.width) for name, m in out.items()}

    def _cell(self, x, y):
        return (int(math.floor((y - self.info.origin.position.y) / self.info.resolution)),
                int(math.floor((x - self.info.origin.position.x) / self.info.resolution)))

    def _hit_cells(self, ranges, circle):
        """Per echo on the given circle, the cells it may fall in: an echo within 1 mm of a cell
        border may land on either side (float32 ranges, another trigonometry in the nodelet)."""
        pts = self.directions * ranges[:, None]
        on = np.isfinite(ranges) & (np.abs(np.hypot(pts[:, 0] - circle[0], pts[:, 1] - circle[1]) - circle[2]) < 1e-6)
        jitter = [(0, 0), (1e-3, 0), (-1e-3, 0), (0, 1e-3), (0, -1e-3)]
        return {frozenset(self._cell(x + dx, y + dy) for dx, dy in jitter) for x, y in pts[on]}

    def test_pedestrian_crossing(self):
        # Warm-up: the scene without the walking pedestrian, 1 s.
        for _ in range(25):
            grids = self._step(self._ranges([STANDING]))
        # Cells holding echoes of the wall (at 6 m the beams are 5.2 cm apart: not every wall cell
        # gets an echo, and grazing beams may legitimately clear a wall cell they pass through).
        dist, index = cast_rays((0.0, 0.0), self.directions, segments=WALL, circles=[STANDING])
        pts = self.directions[index < len(WALL)] * dist[index < len(WALL)][:, None]
        wall_cells = {self._cell(x, y) for x, y in pts if abs(y) < 3.0}
        self.assertTrue(all(grids["static_grid"][c] == 100 for c in wall_cells), "wall not static occupied")
        self.assertTrue(all(grids["dynamic_grid"][c] == 0 for c in wall_cells), "wall in the dynamic layer")

        y0, steps = -2.0, 125  # walk y = -2 .. +3 m
        standing_cells = self._hit_cells(self._ranges([STANDING]), STANDING)
        for k in range(steps):
            y = y0 + WALK_SPEED * SCAN_PERIOD * k
            walker = (WALK_X, y, WALK_R)
            ranges = self._ranges([STANDING, walker])
            grids = self._step(ranges)
            total, dynamic = grids["prob_grid"], grids["dynamic_grid"]
            if k >= 1:
                cells = self._hit_cells(ranges, walker)
                at_100 = sum(any(total[c] == 100 for c in cands) for cands in cells)
                self.assertGreaterEqual(at_100, 0.95 * len(cells),
                                        "step %d: only %d of %d pedestrian cells at band 100: %s" % (
                                            k, at_100, len(cells), [sorted(cands) for cands in cells
                                                                    if not any(total[c] == 100 for c in cands)]))
            # The standing pedestrian stays visible.
            self.assertTrue(all(any(total[c] == 100 for c in cands) for cands in standing_cells),
                            "standing pedestrian lost")
            # No trail: in the walking corridor, nothing occupied more than 0.5 m behind the walker.
            r0, c0 = self._cell(WALK_X - 0.6, -6.0)
            r1, c1 = self._cell(WALK_X + 0.6, y - 0.5 - WALK_R)
            if r1 > self._cell(0, y0)[0]:
                behind = total[self._cell(0, y0)[0]:r1, c0:c1 + 1]
                self.assertEqual(int(np.count_nonzero(behind > 0)), 0,
                                 "step %d: %d stale cells behind the walker" % (k, np.count_nonzero(behind > 0)))
            # Static structure never enters the dynamic layer.
            self.assertTrue(all(dynamic[c] == 0 for c in wall_cells), "step %d: wall in the dynamic layer" % k)

        # In front of the door gap (no echo behind the walker) the cells it left are free again.
        gap = total[self._cell(0, 0.5)[0]:self._cell(0, 1.5)[0], self._cell(WALK_X - 0.4, 0)[1]:
                    self._cell(WALK_X + 0.4, 0)[1]]
        self.assertEqual(int(np.count_nonzero(gap != 0)), 0, "stale cells in front of the door gap")

    def test_bad_input_does_not_crash_or_corrupt(self):
        for _ in range(10):
            grids = self._step(self._ranges([STANDING]))
        before = grids["prob_grid"].copy()
        # A scan from a frame without tf is dropped (bounded wait, no output, no crash).
        self._step(self._ranges([(2.0, 0.0, 0.3)]), expect_output=False, frame="ghost_laser")
        # Wrong number of ranges for the angles: rejected.
        self._step(self._ranges([(2.0, 0.0, 0.3)])[:100], expect_output=False)
        # NaN and inf ranges are handled.
        r = self._ranges([STANDING])
        r[::7] = np.nan
        grids = self._step(r)
        self.assertTrue(np.array_equal(grids["prob_grid"] > 0, before > 0),
                        "dropped scans changed the grid")
        for layer in grids.values():
            self.assertTrue(set(np.unique(layer)).issubset({-1, 0, 20, 40, 70, 100}))


if __name__ == "__main__":
    rospy.init_node("test_dynamic_grid_nodelet")
    rostest_runner.rosrun("v2x_perception", "test_dynamic_grid_nodelet", TestDynamicGridNodelet)

#!/usr/bin/python3
"""Scenario -> dynamic grid -> binary_grid -> BinaryGridConversionNodelet, against ground truth.

After 7 s of the mixed scene: the standing pedestrians' visible outline is band 100 in prob_map,
with the uncertainty rings (20..70) in front of it and free space (0) farther out; the kerb is
band 100 and the road in front of it free.
"""
import math
import threading
import unittest

import numpy as np
import rospy
from nav_msgs.msg import OccupancyGrid

from v2x_perception.msg import GroundTruth
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.wait import wait_for

LASER = (0.16, -1.75)  # scenario ego pose (0, -1.75) + the Pioneer's laser mount offset


class TestBinaryGridConversionChain(unittest.TestCase):
    def test_bands_around_pedestrians_and_kerb(self):
        lock = threading.Lock()
        latest = {}

        def keep(name):
            def cb(msg):
                with lock:
                    latest[name] = msg
            return cb

        subs = [rospy.Subscriber("prob_map", OccupancyGrid, keep("prob_map"), queue_size=1),
                rospy.Subscriber("ground_truth", GroundTruth, keep("gt"), queue_size=1)]
        self.assertTrue(wait_for(lambda: "gt" in latest and latest["gt"].header.stamp.to_sec() > 8.0, timeout_s=120),
                        "the scenario did not reach t = 7 s")
        self.assertTrue(wait_for(lambda: "prob_map" in latest and latest["prob_map"].header.stamp.to_sec() > 7.5,
                                 timeout_s=60), "no prob_map")
        with lock:
            grid_msg, gt = latest["prob_map"], latest["gt"]
        for s in subs:
            s.unregister()
        info = grid_msg.info
        grid = np.array(grid_msg.data, dtype=np.int8).reshape(info.height, info.width)
        self.assertTrue(set(np.unique(grid)).issubset({-1, 0, 20, 40, 70, 100}))

        def band(x, y):
            col = int(math.floor((x - info.origin.position.x) / info.resolution))
            row = int(math.floor((y - info.origin.position.y) / info.resolution))
            return int(grid[row, col])

        standing = [p for p in gt.pedestrians if not p.moving and p.shape == 0 and p.position.y > -3.0]
        self.assertGreaterEqual(len(standing), 3)
        checked = 0
        for p in standing:
            dx, dy = LASER[0] - p.position.x, LASER[1] - p.position.y
            d = math.hypot(dx, dy)
            ux, uy = dx / d, dy / d
            # The point of its outline nearest to the laser (seen unless another one hides it).
            ex, ey = p.position.x + ux * (p.radius - 0.01), p.position.y + uy * (p.radius - 0.01)
            if band(ex, ey) == -1:
                continue  # occluded by another pedestrian
            checked += 1
            self.assertEqual(band(ex, ey), 100, "pedestrian %d outline not 100" % p.id)
            ring = band(ex + ux * 0.07, ey + uy * 0.07)
            self.assertIn(ring, (20, 40, 70), "pedestrian %d: no uncertainty ring (band %d)" % (p.id, ring))
            self.assertEqual(band(ex + ux * 0.6, ey + uy * 0.6), 0, "pedestrian %d: free space not 0" % p.id)
        self.assertGreaterEqual(checked, 2)
        # The south kerb (y = -3.5, on a cell border) seen from the waiting vehicle.
        for x in (1.0, 2.0, 3.0, 4.0):
            self.assertEqual(max(band(x, -3.49), band(x, -3.51)), 100, "kerb at x = %.1f" % x)
            self.assertIn(band(x, -3.42), (20, 40, 70), "kerb ring at x = %.1f" % x)
            self.assertEqual(band(x, -3.0), 0, "road at x = %.1f" % x)


if __name__ == "__main__":
    rospy.init_node("test_binary_grid_conversion")
    rostest_runner.rosrun("v2x_perception", "test_binary_grid_conversion", TestBinaryGridConversionChain)

#!/usr/bin/python3
"""dynamic_reconfigure of the 2D nodelets (reconfigure.test), through its real service (the
client dynparam uses): the next output follows the new value as the model says; an out-of-range
value is clamped to its range, a combination the model refuses leaves the previous values; every
tunable's default on the parameter server is the one v2x_perception.tunables declares."""
import math
import threading
import unittest

import dynamic_reconfigure.client
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner
from v2x_perception.tunables import CONFIGS

NODES = {"DynamicGrid": "/dynamic_grid", "BinaryGridConversion": "/binary_grid_conversion",
         "OccupancyPrediction": "/occupancy_prediction"}


class TestReconfigure(unittest.TestCase):
    t = 10.0

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.grids = {}
        cls.maps = []
        cls.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        cls.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=10)
        cls.subs = [rospy.Subscriber("prob_grid", OccupancyGrid, cls._on_grid, queue_size=20),
                    rospy.Subscriber("prob_map", OccupancyGrid, cls._on_map, queue_size=20)]
        cls.tf_static = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = "map", "laser"
        t.transform.rotation.w = 1.0
        cls.tf_static.sendTransform(t)
        cls.clock_pub.publish(Clock(clock=rospy.Time.from_sec(cls.t)))
        assert wait_for(lambda: cls.scan_pub.get_num_connections() > 0 and cls.map_pub.get_num_connections() > 0
                        and all(s.get_num_connections() > 0 for s in cls.subs), timeout_s=60), "not connected"
        cls.clients = {name: dynamic_reconfigure.client.Client(node, timeout=60) for name, node in NODES.items()}

    @classmethod
    def _on_grid(cls, msg):
        with cls.lock:
            cls.grids[msg.header.stamp.to_nsec()] = msg

    @classmethod
    def _on_map(cls, msg):
        with cls.lock:
            cls.maps.append(msg)

    def _scan(self, angle_min_deg):
        """One no-return scan (every beam +inf) over 10 deg from angle_min_deg; its prob_grid."""
        TestReconfigure.t += 0.04
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
        msg = LaserScan()
        msg.header.stamp, msg.header.frame_id = rospy.Time.from_sec(self.t), "laser"
        msg.angle_min, msg.angle_increment = math.radians(angle_min_deg), math.radians(0.5)
        msg.angle_max = msg.angle_min + 20 * msg.angle_increment
        msg.range_min, msg.range_max = 0.05, 20.0
        msg.ranges = [float("inf")] * 21
        self.scan_pub.publish(msg)
        key = msg.header.stamp.to_nsec()
        self.assertTrue(wait_for(lambda: key in self.grids, timeout_s=30), "no prob_grid")
        g = self.grids[key]
        return np.array(g.data, dtype=np.int8).reshape(g.info.height, g.info.width), g.info

    @staticmethod
    def _cell(info, x, y):
        return (int(math.floor((y - info.origin.position.y) / info.resolution)),
                int(math.floor((x - info.origin.position.x) / info.resolution)))

    def test_defaults_on_the_server_are_the_declared_ones(self):
        for name, (_, tunables) in CONFIGS.items():
            config = self.clients[name].get_configuration(timeout=30)
            for t in tunables:
                got = rospy.get_param(NODES[name] + "/" + t.name)
                self.assertAlmostEqual(float(got), float(t.default), delta=1e-9 * max(1.0, abs(t.default)),
                                       msg="%s/%s" % (NODES[name], t.name))
                self.assertAlmostEqual(float(config[t.name]), float(t.default), delta=1e-9 * max(1.0, abs(t.default)))

    def test_grid_clear_range_follows_the_new_value(self):
        grid, info = self._scan(0.0)       # along +x: cleared to 20 m (capped by the grid: 6 m)
        self.assertEqual(grid[self._cell(info, 3.0, 0.1)], 0)
        new = self.clients["DynamicGrid"].update_configuration({"no_return_clear_range_m": 2.0})
        self.assertEqual(new["no_return_clear_range_m"], 2.0)
        self.assertEqual(rospy.get_param("/dynamic_grid/no_return_clear_range_m"), 2.0)
        grid, info = self._scan(85.0)      # along +y, never observed: cleared to 2 m only
        self.assertEqual(grid[self._cell(info, 0.1, 1.5)], 0)
        self.assertEqual(grid[self._cell(info, 0.1, 3.0)], -1)
        self.clients["DynamicGrid"].update_configuration({"no_return_clear_range_m": 20.0})

    def test_grid_refuses_and_clamps(self):
        client = self.clients["DynamicGrid"]
        before = client.get_configuration(timeout=30)
        # static_free_threshold below static_min_probability (0.03): the model refuses it.
        refused = client.update_configuration({"static_free_threshold": 0.01})
        self.assertAlmostEqual(refused["static_free_threshold"], before["static_free_threshold"])
        self.assertAlmostEqual(rospy.get_param("/dynamic_grid/static_free_threshold"), before["static_free_threshold"])
        clamped = client.update_configuration({"dynamic_decay_time_s": 1000.0})
        self.assertEqual(clamped["dynamic_decay_time_s"], 60.0)   # the range's maximum
        client.update_configuration({"dynamic_decay_time_s": before["dynamic_decay_time_s"]})
        self._scan(180.0)  # and the nodelet still works

    def _map(self, wall):
        """A 10 x 10 map at 0.05 m, unknown but for one wall cell; the prob_map it gives."""
        with self.lock:
            n = len(self.maps)
        m = OccupancyGrid()
        m.header.frame_id = "map"
        m.header.stamp = rospy.Time.from_sec(self.t)
        m.info.resolution, m.info.width, m.info.height = 0.05, 10, 10
        m.info.origin.orientation.w = 1.0
        data = [-1] * 100
        data[wall[1] * 10 + wall[0]] = 100
        m.data = data
        self.map_pub.publish(m)
        self.assertTrue(wait_for(lambda: len(self.maps) > n, timeout_s=30), "no prob_map")
        with self.lock:
            return np.array(self.maps[-1].data, dtype=np.int8).reshape(10, 10)

    def test_conversion_occupied_probability_follows_the_new_value(self):
        bands = self._map((2, 2))
        self.assertEqual(bands[2, 2], 100)                     # one map at p = 0.8: band 100
        client = self.clients["BinaryGridConversion"]
        new = client.update_configuration({"occupied_probability": 0.6})
        self.assertAlmostEqual(new["occupied_probability"], 0.6)
        bands = self._map((7, 7))
        self.assertEqual(bands[7, 7], 70)                      # a first 100 at p = 0.6: band 70
        self.assertEqual(bands[2, 2], 100)                     # the evidence so far is kept
        refused = client.update_configuration({"min_probability": 0.3})  # above free_probability
        self.assertAlmostEqual(refused["min_probability"], 0.02)
        client.update_configuration({"occupied_probability": 0.8})


if __name__ == "__main__":
    rospy.init_node("test_reconfigure")
    rostest_runner.rosrun("v2x_perception", "test_reconfigure", TestReconfigure)

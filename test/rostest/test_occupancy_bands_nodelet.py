#!/usr/bin/python3
"""The OccupancyBandsNodelet, loaded by a real nodelet manager, re-bands grids per Table 1."""
import threading
import unittest

import rospy
from nav_msgs.msg import OccupancyGrid

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner


class TestOccupancyBandsNodelet(unittest.TestCase):
    def setUp(self):
        self.received = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber("banded_grid", OccupancyGrid, self._on_grid)
        self.pub = rospy.Publisher("input_grid", OccupancyGrid, queue_size=1, latch=True)
        self.assertTrue(wait_for(lambda: self.pub.get_num_connections() > 0, timeout_s=30),
                        "the nodelet never subscribed to input_grid")

    def _on_grid(self, msg):
        with self.lock:
            self.received.append(msg)

    def _grid(self, data, width, height):
        msg = OccupancyGrid()
        msg.header.frame_id = "map"
        msg.header.stamp = rospy.Time(12, 5)
        msg.info.resolution = 0.05
        msg.info.width, msg.info.height = width, height
        msg.data = data
        return msg

    def test_bands_and_rejection(self):
        values = [-1, 0, 9, 10, 19, 20, 39, 40, 74, 75, 100, 50]
        expected = [-1, 0, 0, 20, 20, 40, 40, 70, 70, 100, 100, 70]
        self.pub.publish(self._grid(values, 4, 3))
        self.assertTrue(wait_for(lambda: len(self.received) >= 1, timeout_s=30))
        out = self.received[0]
        self.assertEqual(list(out.data), expected)
        self.assertEqual(out.header.frame_id, "map")
        self.assertEqual(out.header.stamp, rospy.Time(12, 5))
        self.assertEqual((out.info.width, out.info.height), (4, 3))

        # A grid whose data does not match width*height is rejected, the nodelet keeps running.
        self.pub.publish(self._grid([0, 100], 4, 3))
        self.pub.publish(self._grid([100, 30], 2, 1))
        self.assertTrue(wait_for(lambda: len(self.received) >= 2, timeout_s=30))
        self.assertEqual(list(self.received[1].data), [100, 40])
        self.assertEqual(len(self.received), 2, "the malformed grid must not be republished")


if __name__ == "__main__":
    rospy.init_node("test_occupancy_bands_nodelet")
    rostest_runner.rosrun("v2x_perception", "test_occupancy_bands_nodelet", TestOccupancyBandsNodelet)

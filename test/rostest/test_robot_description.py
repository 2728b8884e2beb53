#!/usr/bin/python3
"""urdf/pioneer3dx.urdf via robot_state_publisher (robot_description.test): the sensor frames the
nodes look up exist under base_link with their mounts, the camera's optical frame REP 103's
(z forward, x right, y down)."""
import unittest

import numpy as np
import rospy
import tf2_ros

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner


def rotation(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class TestRobotDescription(unittest.TestCase):
    def test_sensor_mounts(self):
        buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(buffer)
        frames = ("laser", "radar", "camera_color_optical_frame")

        def all_there():
            return all(buffer.can_transform("base_link", f, rospy.Time(0)) for f in frames)
        self.assertTrue(wait_for(all_there, timeout_s=30), "sensor frames missing: %s" % buffer.all_frames_as_string())
        t = {f: buffer.lookup_transform("base_link", f, rospy.Time(0)).transform for f in frames}
        laser = t["laser"]
        np.testing.assert_allclose([laser.translation.x, laser.translation.y, laser.translation.z], [0.16, 0, 0.30])
        np.testing.assert_allclose(rotation(laser.rotation), np.eye(3), atol=1e-9)  # scan plane level
        self.assertGreater(t["radar"].translation.x, 0.15)  # at the front, looking forward
        np.testing.assert_allclose(rotation(t["radar"].rotation), np.eye(3), atol=1e-9)
        r = rotation(t["camera_color_optical_frame"].rotation)
        np.testing.assert_allclose(r[:, 2], [1, 0, 0], atol=1e-6)   # optical z = base x (forward)
        np.testing.assert_allclose(r[:, 0], [0, -1, 0], atol=1e-6)  # optical x = right
        np.testing.assert_allclose(r[:, 1], [0, 0, -1], atol=1e-6)  # optical y = down


if __name__ == "__main__":
    rospy.init_node("test_robot_description")
    rostest_runner.rosrun("v2x_perception", "test_robot_description", TestRobotDescription)

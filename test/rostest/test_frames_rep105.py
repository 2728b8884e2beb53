#!/usr/bin/python3
"""One tf tree with the OBU, a base driver and Gmapping (frames_rep105.test).

The test node plays the driver (odom -> base_link on /tf), Gmapping (map -> odom) and the GNSS
receiver (fix + nav_odom). Every frame must have exactly one parent, the chain must be
v2x_map -> enu -> map -> odom -> base_link, and the vehicle's pose read through that chain must be
the GPS pose global_frame_node reports on global_odom."""
import math
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import NavSatFix, NavSatStatus
from tf2_msgs.msg import TFMessage

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner


def transform(parent, child, x, y, yaw, stamp):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y = x, y
    t.transform.rotation.z, t.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return t


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


class TestFramesRep105(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.parents = {}  # child frame -> parents seen on /tf and /tf_static
        self.global_odom = None
        rospy.Subscriber("/tf", TFMessage, self._on_tf, queue_size=100)
        rospy.Subscriber("/tf_static", TFMessage, self._on_tf, queue_size=100)
        rospy.Subscriber("global_odom", Odometry, self._on_odom, queue_size=10)
        self.fix_pub = rospy.Publisher("fix", NavSatFix, queue_size=10)
        self.nav_pub = rospy.Publisher("nav_odom", Odometry, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster()
        self.buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.listener = tf2_ros.TransformListener(self.buffer)

    def _on_tf(self, msg):
        with self.lock:
            for t in msg.transforms:
                self.parents.setdefault(t.child_frame_id.lstrip("/"), set()).add(t.header.frame_id.lstrip("/"))

    def _on_odom(self, msg):
        with self.lock:
            self.global_odom = msg

    def _publish(self, k):
        now = rospy.Time.now()
        # driver: the robot 1.2 m ahead in odom, turned 0.3 rad; Gmapping: odom drifted in map
        self.tf.sendTransform([transform("odom", "base_link", 1.2, 0.4, 0.3, now),
                               transform("map", "odom", 0.25, -0.1, 0.05, now)])
        fix = NavSatFix()
        fix.header.stamp, fix.header.frame_id = now, "gps"
        fix.status.status, fix.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
        fix.latitude, fix.longitude, fix.altitude = 50.7801, 6.0031, 180.0
        fix.position_covariance = [0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.09]
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
        self.fix_pub.publish(fix)
        nav = Odometry()
        nav.header.stamp, nav.header.frame_id, nav.child_frame_id = now, "enu", "base_link"
        nav.pose.pose.orientation.z, nav.pose.pose.orientation.w = math.sin(0.6), math.cos(0.6)  # ENU yaw 1.2
        self.nav_pub.publish(nav)

    def test_one_tree_and_the_gps_pose_through_it(self):
        k = [0]

        def chain_complete():
            self._publish(k[0])
            k[0] += 1
            rospy.sleep(0.05)
            try:
                self.buffer.lookup_transform("v2x_map", "base_link", rospy.Time(0))
            except tf2_ros.TransformException:
                return False
            with self.lock:
                return self.global_odom is not None
        self.assertTrue(wait_for(chain_complete, timeout_s=60, poll_s=0.0), "no v2x_map -> base_link")
        for _ in range(20):  # a steady state: same driver, Gmapping and GPS poses
            self._publish(0)
            rospy.sleep(0.05)

        with self.lock:
            parents = {c: set(p) for c, p in self.parents.items()}
            odom = self.global_odom
        self.assertEqual({c: p for c, p in parents.items() if len(p) != 1}, {}, "frames with two parents")
        chain = ["base_link"]
        while chain[-1] in parents:
            chain.append(next(iter(parents[chain[-1]])))
        self.assertEqual(chain, ["base_link", "odom", "map", "enu", "v2x_map"])

        t = self.buffer.lookup_transform("v2x_map", "base_link", rospy.Time(0)).transform
        p = odom.pose.pose
        self.assertEqual(odom.header.frame_id, "v2x_map")
        np.testing.assert_allclose([t.translation.x, t.translation.y], [p.position.x, p.position.y], atol=0.02)
        self.assertAlmostEqual(yaw_of(t.rotation), yaw_of(p.orientation), delta=0.01)
        # The driver's and Gmapping's transforms are untouched: base_link in map as they say.
        m = self.buffer.lookup_transform("map", "base_link", rospy.Time(0)).transform
        self.assertAlmostEqual(yaw_of(m.rotation), 0.35, delta=1e-6)


if __name__ == "__main__":
    rospy.init_node("test_frames_rep105")
    rostest_runner.rosrun("v2x_perception", "test_frames_rep105", TestFramesRep105)

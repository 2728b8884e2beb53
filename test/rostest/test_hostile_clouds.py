#!/usr/bin/python3
"""Hostile PointCloud2 headers into PointCloudGridNodelet and StaticMappingNodelet (issue 18).

Each cloud below once crashed the nodelet manager or would read outside its data: x/y/z field
offsets 0xFFFFFFFC..0xFFFFFFFF (a 32-bit wrap made them pass, then pcl read ~4 GiB past the
buffer), point_step 0, row_step < width * point_step, data shorter than announced, a field
count > 1. After them a valid cloud (a wall 2 m ahead) is processed by both nodelets: their
outputs carry its stamp, and the wall is in both grids.
"""
import math
import struct
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField

from v2x_perception.testing import rostest_runner
from v2x_perception.testing.wait import wait_for

WALL_X_M = 2.0


def cloud(stamp, points, point_step=16, offsets=(0, 4, 8), count=1, row_step=None, cut=0):
    msg = PointCloud2()
    msg.header.stamp = stamp
    msg.header.frame_id = "sensor"
    msg.height, msg.width = 1, len(points)
    msg.point_step = point_step
    msg.row_step = point_step * len(points) if row_step is None else row_step
    msg.fields = [PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=count)
                  for n, o in zip("xyz", offsets)]
    data = bytearray()
    for p in points:
        data += struct.pack("<fff", *p) + b"\0" * max(point_step - 12, 0)
    msg.data = bytes(data[:len(data) - cut] if cut else data[:msg.row_step])
    msg.is_dense = True
    return msg


def wall():
    """A vertical wall at x = WALL_X_M (y -1..1, z 0.3..1.5) and ground in front of it."""
    pts = [(WALL_X_M, y, z) for y in np.arange(-1.0, 1.0, 0.05) for z in np.arange(0.3, 1.5, 0.1)]
    pts += [(x, y, 0.0) for x in np.arange(0.5, 1.9, 0.1) for y in np.arange(-1.0, 1.0, 0.1)]
    return pts


class TestHostileClouds(unittest.TestCase):
    def test_hostile_headers_then_a_valid_cloud(self):
        lock = threading.Lock()
        got = {}

        def keep(name):
            def cb(msg):
                with lock:
                    got.setdefault(name, []).append(msg)
            return cb

        subs = [rospy.Subscriber("cloud_binary_grid", OccupancyGrid, keep("cloud_binary_grid")),
                rospy.Subscriber("static_map", OccupancyGrid, keep("static_map"))]
        pub = rospy.Publisher("points", PointCloud2, queue_size=20)
        tf = TransformStamped()
        tf.header.frame_id, tf.child_frame_id = "map", "sensor"
        tf.transform.rotation.w = 1.0
        tf.transform.translation.z = 0.0
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        broadcaster.sendTransform(tf)
        # Both nodelets live in one manager process: one connection carries points to both.
        self.assertTrue(wait_for(lambda: pub.get_num_connections() >= 1 and
                                 all(s.get_num_connections() > 0 for s in subs), timeout_s=60),
                        "nodelets not connected")
        pts = wall()
        t0 = rospy.Time(1000, 0)
        hostile = [cloud(t0, pts, offsets=(off, 4, 8)) for off in
                   (0xFFFFFFFC, 0xFFFFFFFD, 0xFFFFFFFE, 0xFFFFFFFF)]
        hostile += [cloud(t0, pts, offsets=(0, 4, off)) for off in (0xFFFFFFFC, 0xFFFFFFFF)]
        hostile += [cloud(t0, pts, point_step=0, offsets=(0, 0, 0)),
                    cloud(t0, pts, row_step=16 * len(pts) - 16),
                    cloud(t0, pts, cut=100),
                    cloud(t0, pts, count=2)]
        # Each hostile cloud is followed by a valid one with a stamp of its own, sent until both
        # nodelets answer it: the subscriber queues (2) hold both, so every hostile cloud went
        # through the callbacks before its valid successor was answered.
        def answered(stamp):
            with lock:
                return all(any(m.header.stamp == stamp for m in got.get(n, []))
                           for n in ("cloud_binary_grid", "static_map"))
        for k, msg in enumerate(hostile):
            valid_stamp = rospy.Time(1001 + k, 0)
            pub.publish(msg)
            pub.publish(cloud(valid_stamp, pts))
            ok = wait_for(lambda: answered(valid_stamp), timeout_s=5.0)
            for _ in range(10):
                if ok:
                    break
                pub.publish(cloud(valid_stamp, pts))
                ok = wait_for(lambda: answered(valid_stamp), timeout_s=3.0)
            self.assertTrue(ok, "hostile cloud %d: the nodelets did not process the next valid cloud: %s"
                            % (k, {n: [m.header.stamp.to_sec() for m in v] for n, v in got.items()}))
        with lock:
            outputs = {n: [m for m in got[n] if m.header.stamp == valid_stamp][-1]
                       for n in ("cloud_binary_grid", "static_map")}
        # Nothing was answered for a hostile cloud (they all carry stamp t0).
        with lock:
            self.assertFalse(any(m.header.stamp == t0 for v in got.values() for m in v))
        for name, grid in outputs.items():
            data = np.asarray(grid.data, np.int8).reshape(grid.info.height, grid.info.width)
            col = int(math.floor((WALL_X_M - grid.info.origin.position.x) / grid.info.resolution))
            row = int(math.floor((0.0 - grid.info.origin.position.y) / grid.info.resolution))
            window = data[max(row - 2, 0):row + 3, max(col - 2, 0):col + 3]
            self.assertTrue(np.any(window == 100), "%s: no wall at x = %.1f m" % (name, WALL_X_M))


if __name__ == "__main__":
    rospy.init_node("test_hostile_clouds")
    rostest_runner.rosrun("v2x_perception", "test_hostile_clouds", TestHostileClouds)

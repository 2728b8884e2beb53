#!/usr/bin/python3
"""The DynamicGridNodelet on real data: the 910 scans of the Intel Research Lab bag.

The bag lives outside the package (../shared/data, see README); the test skips with a message
where it is absent. Scans and their tf are replayed in lockstep: one scan, then wait for its grid.
"""
import os
import struct
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.raw_grid import shared_data_dir




BAG = os.path.join(shared_data_dir(), "intel.bag")


def _copy_transform(raw):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = raw.header.stamp, raw.header.frame_id, raw.child_frame_id
    for a in "xyz":
        setattr(t.transform.translation, a, getattr(raw.transform.translation, a))
    for a in "xyzw":
        setattr(t.transform.rotation, a, getattr(raw.transform.rotation, a))
    return t


def _copy_scan(raw):
    s = LaserScan()
    for field in LaserScan.__slots__:
        setattr(s, field, getattr(raw, field))
    return s


class TestIntelLabBag(unittest.TestCase):
    @unittest.skipUnless(os.path.exists(BAG), "real data absent: %s (see README, Test data)" % BAG)
    def test_walls_static_and_a_grid_per_scan(self):
        import rosbag

        stamps, lock, last = [], threading.Lock(), {}

        def on_raw(msg, name):
            _, secs, nsecs = struct.unpack_from("<III", msg._buff, 0)  # Header: seq, stamp
            with lock:
                if name == "static_grid":
                    stamps.append(secs * 10 ** 9 + nsecs)
                last[name] = msg._buff

        subs = [rospy.Subscriber(n, rospy.AnyMsg, on_raw, callback_args=n, queue_size=100)
                for n in ("static_grid", "dynamic_grid")]
        clock = rospy.Publisher("/clock", Clock, queue_size=10)
        scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        tf_pub = tf2_ros.TransformBroadcaster()
        self.assertTrue(wait_for(lambda: scan_pub.get_num_connections() > 0 and tf_pub.pub_tf.get_num_connections() > 0
                                 and all(s.get_num_connections() > 0 for s in subs), timeout_s=60),
                        "nodelet not connected")

        with rosbag.Bag(BAG) as bag:
            tf_msgs = [[_copy_transform(t) for t in m.transforms] for _, m, _ in bag.read_messages(topics=["/tf"])]
            raw_scans = [_copy_scan(m) for _, m, _ in bag.read_messages(topics=["/scan"])]
        self.assertEqual(len(tf_msgs), len(raw_scans))
        # The tf of a scan goes out a few scans ahead (a tf buffer keeps 30 s): a lone TFMessage
        # on a fresh connection was seen to linger on loopback, which the lockstep would stall on.
        ahead = 3
        for transforms in tf_msgs[:ahead]:
            tf_pub.sendTransform(transforms)
        scans, poses = [], []
        for k, scan in enumerate(raw_scans):
            if k + ahead < len(tf_msgs):
                tf_pub.sendTransform(tf_msgs[k + ahead])
            clock.publish(Clock(clock=scan.header.stamp))
            n_before = len(stamps)
            scan_pub.publish(scan)
            key = scan.header.stamp.to_nsec()
            self.assertTrue(wait_for(lambda: key in stamps[n_before:], timeout_s=30),
                            "no grid for scan %d at %.3f" % (k, scan.header.stamp.to_sec()))
            scans.append(scan)
            poses.append(next(t.transform for t in tf_msgs[k] if t.child_frame_id == "base_link"))
        self.assertEqual(len(scans), 910)
        self.assertEqual(len(set(stamps)), 910, "one static_grid per scan")

        grid_msg = OccupancyGrid().deserialize(last["static_grid"])
        dyn_msg = OccupancyGrid().deserialize(last["dynamic_grid"])
        info = grid_msg.info
        static = np.array(grid_msg.data, dtype=np.int8).reshape(info.height, info.width)
        dynamic = np.array(dyn_msg.data, dtype=np.int8).reshape(info.height, info.width)

        # Echoes of the last 200 scans fall on static occupied cells (walls); the cells half-way
        # along their beams are free.
        on_wall = on_free = total = 0
        for scan, pose in zip(scans[-200:], poses[-200:]):
            q = pose.rotation
            yaw = np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            r = np.asarray(scan.ranges)
            a = yaw + scan.angle_min + scan.angle_increment * np.arange(r.size)
            ok = np.isfinite(r) & (r < scan.range_max) & (r > scan.range_min) & (r < 20.0)
            for frac, counter in ((1.0, "wall"), (0.5, "free")):
                x = pose.translation.x + frac * r[ok] * np.cos(a[ok])
                y = pose.translation.y + frac * r[ok] * np.sin(a[ok])
                col = np.floor((x - info.origin.position.x) / info.resolution).astype(int)
                row = np.floor((y - info.origin.position.y) / info.resolution).astype(int)
                inside = (col >= 0) & (row >= 0) & (col < info.width) & (row < info.height)
                values = static[row[inside], col[inside]]
                if counter == "wall":
                    # the echo's cell or one of its 8 neighbours (1 cell of pose / range error)
                    near = np.zeros(values.size, dtype=bool)
                    for dr in (-1, 0, 1):
                        for dc in (-1, 0, 1):
                            rr = np.clip(row[inside] + dr, 0, info.height - 1)
                            cc = np.clip(col[inside] + dc, 0, info.width - 1)
                            near |= static[rr, cc] == 100
                    on_wall += int(np.count_nonzero(near))
                    total += values.size
                else:
                    on_free += int(np.count_nonzero(values == 0))
        self.assertGreater(total, 10000)
        self.assertGreater(on_wall / total, 0.85, "only %.1f %% of echoes on static walls" % (100.0 * on_wall / total))
        self.assertGreater(on_free / total, 0.9, "only %.1f %% of mid-beam cells free" % (100.0 * on_free / total))
        occupied = np.count_nonzero(static == 100)
        moving = np.count_nonzero(dynamic >= 70)
        self.assertGreater(occupied, 5000)
        self.assertLess(moving, 0.05 * occupied, "%d dynamic cells vs %d static occupied" % (moving, occupied))
        rospy.loginfo("intel lab: %.1f %% echoes on walls, %.1f %% mid-beam free, %d occupied, %d dynamic cells",
                      100.0 * on_wall / total, 100.0 * on_free / total, occupied, moving)


if __name__ == "__main__":
    rospy.init_node("test_intel_lab_bag")
    rostest_runner.rosrun("v2x_perception", "test_intel_lab_bag", TestIntelLabBag)

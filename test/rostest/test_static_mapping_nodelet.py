#!/usr/bin/python3
"""StaticMappingNodelet on depth clouds of a 6 m x 4 m room (walls, a table) from six camera poses.

The paper's Fig. 4 representations are checked against the room's geometry: the 2D grid (walls and
table occupied, the open floor free), the occupied voxels (on surfaces, coloured by Table 1 band)
and the voxel-filtered point cloud map; then the map is saved (.bt + .pgm/.yaml + .pcd) and
loaded back by service, and bad input is rejected without losing the map.
"""
import math
import os
import shutil
import tempfile
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from v2x_perception.sim import lidar3d
from v2x_perception.srv import MapFile
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import point_cloud2_message
from v2x_perception.testing.wait import wait_for

ROOM = np.array([[-0.1, -0.1, 0.0, 6.1, 0.0, 2.5], [-0.1, 4.0, 0.0, 6.1, 4.1, 2.5],
                 [-0.1, 0.0, 0.0, 0.0, 4.0, 2.5], [6.0, 0.0, 0.0, 6.1, 4.0, 2.5],
                 [2.5, 1.7, 0.0, 3.5, 2.3, 0.75]])               # four walls, a table
VIEWS = [((0.5, 2.0, 1.0), 0.0, -0.25), ((5.5, 2.0, 1.0), math.pi, -0.25),
         ((3.0, 0.4, 1.0), math.pi / 2, -0.25), ((3.0, 3.6, 1.0), -math.pi / 2, -0.25),
         ((0.5, 0.5, 1.0), math.pi / 4, -0.1), ((5.5, 3.5, 1.0), -3 * math.pi / 4, -0.1)]
#: rviz costmap palette (RGB) of the bands an occupied voxel can have.
BAND_RGB = {70: (178, 0, 76), 100: (255, 0, 255)}


def quaternion(yaw, pitch):
    """(x, y, z, w) of lidar3d.rotation_yaw_pitch: yaw about z, then -pitch about y."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(-pitch / 2), math.sin(-pitch / 2)
    return (-sy * sp, cy * sp, sy * cp, cy * cp)


def lidar3d_rotation(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class TestStaticMappingNodelet(unittest.TestCase):
    t = 50.0

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="v2x_static_map_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        self.lock = threading.Lock()
        self.latest = {}
        self.subs = [rospy.Subscriber("static_map", OccupancyGrid, self._on, "static_map"),
                     rospy.Subscriber("occupied_voxels", MarkerArray, self._on, "occupied_voxels"),
                     rospy.Subscriber("map_cloud", PointCloud2, self._on, "map_cloud")]
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.cloud_pub = rospy.Publisher("points", PointCloud2, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster()
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
        # /tf is not latched: a transform sent before the manager's listener connects is lost.
        self.assertTrue(wait_for(lambda: self.cloud_pub.get_num_connections() > 0
                                 and self.tf.pub_tf.get_num_connections() > 0, timeout_s=60))
        for name in ("save_map", "load_map"):
            rospy.wait_for_service("static_mapping/" + name, timeout=60)
        self.save = rospy.ServiceProxy("static_mapping/save_map", MapFile)
        self.load = rospy.ServiceProxy("static_mapping/load_map", MapFile)
        self.camera = lidar3d.DepthCameraModel(range_max_m=7.0)

    def _on(self, msg, name):
        with self.lock:
            self.latest[name] = msg

    def _stamp(self, name):
        with self.lock:
            msg = self.latest.get(name)
        if msg is None:
            return None
        header = msg.markers[0].header if isinstance(msg, MarkerArray) else msg.header
        return header.stamp

    def _publish_view(self, origin, yaw, pitch, frame="camera", fields=None, expect=True):
        TestStaticMappingNodelet.t += 0.5
        stamp = rospy.Time.from_sec(self.t)
        self.clock_pub.publish(Clock(clock=stamp))
        rotation = lidar3d.rotation_yaw_pitch(yaw, pitch)
        tf = TransformStamped()
        tf.header.stamp, tf.header.frame_id, tf.child_frame_id = stamp, "map", "camera"
        tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = origin
        q = quaternion(yaw, pitch)
        assert np.allclose(lidar3d_rotation(q), rotation)
        tf.transform.rotation.x, tf.transform.rotation.y, tf.transform.rotation.z, tf.transform.rotation.w = q
        self.tf.sendTransform(tf)
        msg = point_cloud2_message(self.camera.cast(ROOM, origin, rotation), stamp, frame)
        if fields is not None:
            msg.fields = msg.fields[:fields]
        self.cloud_pub.publish(msg)
        if expect:
            self.assertTrue(wait_for(lambda: all(self._stamp(n) == stamp for n in
                                                 ("static_map", "occupied_voxels", "map_cloud")), timeout_s=60),
                            "no map for the cloud at t=%.1f" % self.t)
        return stamp

    @staticmethod
    def _grid(msg):
        return np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)

    @staticmethod
    def _value(msg, grid, x, y):
        c = int(math.floor((x - msg.info.origin.position.x) / msg.info.resolution))
        r = int(math.floor((y - msg.info.origin.position.y) / msg.info.resolution))
        return grid[r, c] if 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] else None

    def test_room_map_save_load_and_bad_input(self):
        for origin, yaw, pitch in VIEWS:
            self._publish_view(origin, yaw, pitch)
        with self.lock:
            grid_msg, voxels, cloud = (self.latest[n] for n in ("static_map", "occupied_voxels", "map_cloud"))
        grid = self._grid(grid_msg)
        self.assertEqual(grid_msg.header.frame_id, "map")
        self.assertAlmostEqual(grid_msg.info.resolution, 0.05, places=5)
        self.assertTrue(set(np.unique(grid)).issubset({-1, 0, 100}))

        def face(x, y, along_x):  # the cell on either side of a wall face
            d = 0.025
            a = self._value(grid_msg, grid, x - d if along_x else x, y if along_x else y - d)
            b = self._value(grid_msg, grid, x + d if along_x else x, y if along_x else y + d)
            return 100 in (a, b)
        self.assertTrue(face(6.0, 2.0, True) and face(0.0, 2.0, True), "east/west walls")
        self.assertTrue(face(3.0, 4.0, False) and face(3.0, 0.0, False), "north/south walls")
        self.assertTrue(face(2.5, 2.0, True), "table")
        floor = [self._value(grid_msg, grid, x, y) for x in np.arange(0.4, 5.6, 0.1) for y in (0.8, 1.2, 2.8, 3.2)]
        self.assertGreater(np.mean(np.array(floor) == 0), 0.9, "open floor free")
        self.assertNotIn(100, floor)

        # Occupied voxels: one DELETEALL, then CUBE_LISTs in the costmap colour of their band.
        self.assertEqual(voxels.markers[0].action, Marker.DELETEALL)
        cubes = voxels.markers[1:]
        self.assertGreater(sum(len(m.points) for m in cubes), 1000)
        for m in cubes:
            self.assertEqual(m.type, Marker.CUBE_LIST)
            band = int(m.ns.split("_")[1])
            self.assertIn(band, BAND_RGB)
            rgb = tuple(int(round(c * 255)) for c in (m.color.r, m.color.g, m.color.b))
            np.testing.assert_allclose(rgb, BAND_RGB[band], atol=1)
            pts = np.array([[p.x, p.y, p.z] for p in m.points])
            half = m.scale.x
            inside = np.zeros(len(pts), bool)
            for b in ROOM:
                inside |= np.all((pts >= b[:3] - half) & (pts <= b[3:] + half), axis=1)
            inside |= pts[:, 2] < half   # the floor
            self.assertTrue(np.all(inside), "voxels off every surface")

        # The point cloud map is voxel-filtered: one point per 5 cm voxel.
        points = np.frombuffer(bytes(cloud.data), dtype=np.float32).reshape(-1, cloud.point_step // 4)[:, :3]
        self.assertGreater(len(points), 1000)
        keys = {tuple(k) for k in np.floor(points * np.float32(1.0 / 0.05)).astype(int)}  # as PCL does
        self.assertEqual(len(keys), len(points))

        # Save, then load into the running nodelet: the same 2D map is published again.
        path = os.path.join(self.tmp, "room.bt")
        res = self.save(path)
        self.assertTrue(res.success, res.message)
        for ext in (".bt", ".pgm", ".yaml", ".pcd"):
            self.assertTrue(os.path.getsize(os.path.join(self.tmp, "room" + ext)) > 0, ext)
        with open(os.path.join(self.tmp, "room.yaml")) as f:
            self.assertIn("image: room.pgm", f.read())
        res = self.load(os.path.join(self.tmp, "missing.bt"))
        self.assertFalse(res.success)
        res = self.save("/nonexistent_dir/room.bt")
        self.assertFalse(res.success)
        with self.lock:
            self.latest.pop("static_map")
        res = self.load(path)
        self.assertTrue(res.success, res.message)
        self.assertTrue(wait_for(lambda: self._stamp("static_map") is not None, timeout_s=60))
        with self.lock:
            reloaded = self.latest["static_map"]
        np.testing.assert_array_equal(self._grid(reloaded), grid)
        self.assertEqual(reloaded.info.width, grid_msg.info.width)

        # Bad input: no z field, and a frame without tf. Both are dropped; the map stays.
        before = self._stamp("static_map")
        self._publish_view(*VIEWS[0], fields=2, expect=False)
        self._publish_view(*VIEWS[0], frame="no_such_frame", expect=False)
        stamp = self._publish_view(*VIEWS[1])
        self.assertNotEqual(before, stamp)
        with self.lock:
            after = self._grid(self.latest["static_map"])
        self.assertEqual(after.shape, grid.shape)
        self.assertGreater(np.mean(after == grid), 0.99, "bad clouds must not change the map")

        # The 2D map seeds the dynamic grid's static layer: a scan of nothing but NaN beams (no
        # evidence) already shows the walls and the table at 100 and the floor free.
        prob = {}
        sub = rospy.Subscriber("prob_grid", OccupancyGrid, lambda m: prob.update(last=m))
        scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        self.assertTrue(wait_for(lambda: scan_pub.get_num_connections() > 0 and sub.get_num_connections() > 0,
                                 timeout_s=60))

        def seeded():
            TestStaticMappingNodelet.t += 0.1
            stamp = rospy.Time.from_sec(self.t)
            self.clock_pub.publish(Clock(clock=stamp))
            tf = TransformStamped()
            tf.header.stamp, tf.header.frame_id, tf.child_frame_id = stamp, "map", "laser"
            tf.transform.translation.x, tf.transform.translation.y = 3.0, 1.0
            tf.transform.rotation.w = 1.0
            self.tf.sendTransform(tf)
            scan = LaserScan()
            scan.header.stamp, scan.header.frame_id = stamp, "laser"
            scan.angle_min, scan.angle_increment, scan.angle_max = -1.0, 0.01, -1.0 + 0.01 * 199
            scan.range_min, scan.range_max = 0.05, 20.0
            scan.ranges = [float("nan")] * 200
            scan_pub.publish(scan)
            m = prob.get("last")
            if m is None:
                return False
            g = self._grid(m)
            return (self._value(m, g, 6.02, 2.0) == 100 and self._value(m, g, 2.52, 2.0) == 100 and
                    self._value(m, g, 1.5, 2.8) == 0)
        self.assertTrue(wait_for(seeded, timeout_s=60, poll_s=0.5), "static layer not seeded from static_map")


if __name__ == "__main__":
    rospy.init_node("test_static_mapping_nodelet")
    rostest_runner.rosrun("v2x_perception", "test_static_mapping_nodelet", TestStaticMappingNodelet)

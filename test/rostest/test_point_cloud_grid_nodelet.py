#!/usr/bin/python3
"""PointCloudGridNodelet on 64-beam lidar clouds generated from the mixed scenario's street.

The lidar (sim.lidar3d, HDL-64-like, 115k rays, 2 cm range noise) sits 1.8 m above the ego
vehicle's position. Ground truth: the cells of the noise-free obstacle returns (walls, fences,
poles, pedestrians above the obstacle band) and the labels of every point (ground, kerb).
The test node is the clock (sim time) and waits for the outputs of each cloud it publishes.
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
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

from v2x_perception.sim import lidar3d
from v2x_perception.sim.scenario import load_scenario
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import point_cloud2_message
from v2x_perception.testing.wait import wait_for

MIN_OBSTACLE_HEIGHT_M = 0.2   # the nodelet's default obstacle band starts here
PERIOD_S = 0.1


def dilate(mask, radius):
    out = mask.copy()
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            out |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    return out


class TestPointCloudGridNodelet(unittest.TestCase):
    t = 100.0

    def setUp(self):
        self.scenario = load_scenario("mixed")
        self.ego = self.scenario.ego.pose(0.0)
        self.sensor = (self.ego.x_m, self.ego.y_m, self.ego.yaw_rad)
        self.model = lidar3d.Lidar3DModel()
        self.outputs = {"cloud_binary_grid": {}, "cloud_scan": {}, "prob_grid": {}}
        self.lock = threading.Lock()
        self.subs = [rospy.Subscriber("cloud_binary_grid", OccupancyGrid, self._on, "cloud_binary_grid", 10),
                     rospy.Subscriber("cloud_scan", LaserScan, self._on, "cloud_scan", 10),
                     rospy.Subscriber("prob_grid", OccupancyGrid, self._on, "prob_grid", 10)]
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.cloud_pub = rospy.Publisher("points", PointCloud2, queue_size=10)
        self.tf_static = tf2_ros.StaticTransformBroadcaster()
        tf = TransformStamped()
        tf.header.frame_id, tf.child_frame_id = "map", "ego_lidar"
        tf.transform.translation.x, tf.transform.translation.y = self.sensor[0], self.sensor[1]
        tf.transform.translation.z = self.model.mount_height_m
        tf.transform.rotation.z, tf.transform.rotation.w = math.sin(self.sensor[2] / 2), math.cos(self.sensor[2] / 2)
        self.tf_static.sendTransform(tf)
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
        self.assertTrue(wait_for(lambda: self.cloud_pub.get_num_connections() > 0 and all(
            s.get_num_connections() > 0 for s in self.subs), timeout_s=60), "nodelets not connected")

    def _on(self, msg, name):
        with self.lock:
            self.outputs[name][msg.header.stamp.to_nsec()] = msg

    def _cloud(self, t_s, noise=True):
        model = self.model if noise else lidar3d.Lidar3DModel(noise_std_m=0.0)
        return model.cast(self.scenario.world, self.scenario.pedestrian_states(t_s), self.sensor,
                          rng=np.random.default_rng(int(t_s * 100)))

    def _publish(self, msg, wait=("cloud_binary_grid", "cloud_scan", "prob_grid")):
        TestPointCloudGridNodelet.t += PERIOD_S
        stamp = rospy.Time.from_sec(self.t)
        self.clock_pub.publish(Clock(clock=stamp))
        msg.header.stamp = stamp
        self.cloud_pub.publish(msg)
        key = stamp.to_nsec()
        if not wait:
            return None
        self.assertTrue(wait_for(lambda: all(key in self.outputs[n] for n in wait), timeout_s=60),
                        "no outputs for the cloud at t=%.1f" % self.t)
        with self.lock:
            return {n: self.outputs[n].pop(key) for n in wait}

    @staticmethod
    def _grid(msg):
        return np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)

    def _cells(self, info, xy):
        col = np.floor((xy[:, 0] - info.origin.position.x) / info.resolution).astype(int)
        row = np.floor((xy[:, 1] - info.origin.position.y) / info.resolution).astype(int)
        ok = (col >= 0) & (row >= 0) & (col < info.width) & (row < info.height)
        return row[ok], col[ok]

    def _to_map(self, points):
        c, s = math.cos(self.sensor[2]), math.sin(self.sensor[2])
        x = self.sensor[0] + c * points[:, 0] - s * points[:, 1]
        y = self.sensor[1] + s * points[:, 0] + c * points[:, 1]
        return np.stack((x, y), axis=-1), points[:, 2] + self.model.mount_height_m

    def test_street_cloud_to_grid_scan_and_dynamic_grid(self):
        points, labels, ids = self._cloud(0.0)
        self.assertGreater(len(points), 80000)
        out = self._publish(point_cloud2_message(points, rospy.Time(0), "ego_lidar"))
        info = out["cloud_binary_grid"].info
        grid = self._grid(out["cloud_binary_grid"])
        self.assertEqual(out["cloud_binary_grid"].header.frame_id, "map")
        self.assertTrue(set(np.unique(grid)).issubset({-1, 0, 100}))

        exact, exact_labels, exact_ids = self._cloud(0.0, noise=False)
        xy, z = self._to_map(exact)
        truth = np.zeros(grid.shape, bool)
        obstacle = (exact_labels >= lidar3d.STATIC) & (z > MIN_OBSTACLE_HEIGHT_M + 0.05) & (z < 2.0)
        truth[self._cells(info, xy[obstacle])] = True
        predicted = grid == 100
        border = np.zeros(grid.shape, bool)
        border[2:-2, 2:-2] = True
        # IoU with a one-cell tolerance (2 cm range noise straddles cell borders).
        tp = np.count_nonzero(predicted & dilate(truth, 1) & border)
        fp = np.count_nonzero(predicted & ~dilate(truth, 1) & border)
        fn = np.count_nonzero(truth & ~dilate(predicted, 1) & border)
        iou = tp / float(tp + fp + fn)
        rospy.loginfo("occupied-cell IoU (1-cell tolerance) %.3f: tp %d fp %d fn %d", iou, tp, fp, fn)
        self.assertGreater(iou, 0.85)
        far = predicted & ~dilate(truth, 2) & border
        self.assertEqual(np.count_nonzero(far), 0, "ground or kerb marked as obstacle")

        # The kerb faces (0.12 m) are below the obstacle band: no kerb cell away from obstacles.
        kerb_rows, kerb_cols = self._cells(info, xy[exact_labels == lidar3d.KERB])
        kerb = np.zeros(grid.shape, bool)
        kerb[kerb_rows, kerb_cols] = True
        self.assertGreater(np.count_nonzero(kerb), 50, "the lidar sees the kerbs")
        self.assertEqual(np.count_nonzero(predicted & kerb & ~dilate(truth, 2)), 0, "kerb marked")
        ground_rows, ground_cols = self._cells(info, xy[exact_labels == lidar3d.GROUND])
        self.assertGreater(np.mean(grid[ground_rows, ground_cols] == 0), 0.9, "road cells with returns are free")

        # Every pedestrian the lidar sees is marked within its footprint.
        for state in self.scenario.pedestrian_states(0.0):
            if np.count_nonzero(exact_ids == state.id) < 20:
                continue
            foot = np.zeros(grid.shape, bool)
            r, c = self._cells(info, state.position[None, :2])
            if len(r) == 0:
                continue
            reach = int(math.ceil((state.shape.radius_m + 0.1) / info.resolution))
            foot[max(r[0] - reach, 0):r[0] + reach + 1, max(c[0] - reach, 0):c[0] + reach + 1] = True
            self.assertGreater(np.count_nonzero(predicted & foot), 2, "pedestrian %d not marked" % state.id)

        # cloud_scan: per beam, the nearest obstacle return in the sensor's horizontal plane.
        scan = out["cloud_scan"]
        self.assertEqual(scan.header.frame_id, "ego_lidar")
        ranges = np.array(scan.ranges)
        p = exact[obstacle]
        beam = np.rint((np.arctan2(p[:, 1], p[:, 0]) - scan.angle_min) / scan.angle_increment).astype(int) % len(ranges)
        horizontal = np.hypot(p[:, 0], p[:, 1])
        nearest = np.full(len(ranges), np.inf)
        np.minimum.at(nearest, beam, horizontal)
        ped_beams = np.unique(beam[exact_ids[obstacle] >= 0])
        self.assertGreater(len(ped_beams), 10)
        # Beams on a pedestrian, away from its silhouette's edges (where 0.2 deg rays and 0.5 deg
        # beams disagree on which side of the edge they fall).
        inner = [b for b in ped_beams if b - 1 in ped_beams and b + 1 in ped_beams]
        self.assertGreater(len(inner), 5)
        np.testing.assert_allclose(ranges[inner], nearest[inner], atol=0.1)
        self.assertTrue(np.all(np.isinf(ranges[np.isinf(nearest)])), "no obstacle -> +inf")

        # The same probabilistic pipeline on 3D lidar: after 2.5 s (the static layer learns slowly)
        # the facades are occupied in the dynamic grid fed by cloud_scan, the road is free.
        for k in range(1, 26):
            pts, _, _ = self._cloud(k * PERIOD_S)
            out = self._publish(point_cloud2_message(pts, rospy.Time(0), "ego_lidar"))
        prob = self._grid(out["prob_grid"])
        pinfo = out["prob_grid"].info
        # At 9 m the 0.5 deg beams are 8 cm apart: not every facade cell gets an echo.
        for y in (7.0, -7.0):
            xs = np.arange(-5.0, 5.0, pinfo.resolution) + 0.5 * pinfo.resolution
            near = prob[self._cells(pinfo, np.stack((xs, np.full_like(xs, y - 0.025)), axis=-1))]
            far = prob[self._cells(pinfo, np.stack((xs, np.full_like(xs, y + 0.025)), axis=-1))]
            seen = np.maximum(near, far) >= 70
            self.assertGreater(np.mean(seen), 0.5, "facade at y=%.1f: %s" % (y, np.maximum(near, far)))
        road = self._cells(pinfo, np.array([[2.0, -1.75], [4.0, -1.0]]))
        self.assertTrue(np.all(prob[road] == 0), prob[road])

    def test_bad_clouds_are_rejected_and_the_nodelet_keeps_working(self):
        good_points, _, _ = self._cloud(0.0)
        no_z = point_cloud2_message(good_points, rospy.Time(0), "ego_lidar")
        no_z.fields = no_z.fields[:2]
        self._publish(no_z, wait=())
        short = point_cloud2_message(good_points, rospy.Time(0), "ego_lidar")
        short.data = short.data[:-5]
        self._publish(short, wait=())
        unknown_frame = point_cloud2_message(good_points, rospy.Time(0), "no_such_frame")
        self._publish(unknown_frame, wait=())
        nan_points = good_points.copy()
        nan_points[::3] = np.nan
        nan_points[1::3, 0] = np.inf
        out = self._publish(point_cloud2_message(nan_points, rospy.Time(0), "ego_lidar"),
                            wait=("cloud_binary_grid",))
        self.assertGreater(np.count_nonzero(self._grid(out["cloud_binary_grid"]) == 100), 100)
        empty = point_cloud2_message(np.zeros((0, 3), np.float32), rospy.Time(0), "ego_lidar")
        out = self._publish(empty, wait=("cloud_binary_grid",))
        self.assertTrue(np.all(self._grid(out["cloud_binary_grid"]) == -1), "an empty cloud knows nothing")
        out = self._publish(point_cloud2_message(good_points, rospy.Time(0), "ego_lidar"),
                            wait=("cloud_binary_grid",))
        self.assertGreater(np.count_nonzero(self._grid(out["cloud_binary_grid"]) == 100), 100)
        with self.lock:
            self.outputs["cloud_binary_grid"].clear()


if __name__ == "__main__":
    rospy.init_node("test_point_cloud_grid_nodelet")
    rostest_runner.rosrun("v2x_perception", "test_point_cloud_grid_nodelet", TestPointCloudGridNodelet)

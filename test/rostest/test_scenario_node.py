#!/usr/bin/python3
"""scenario_node (single_pedestrian): scans, stamps, tf tree and ground truth, via the harness."""
import math
import unittest

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import LaserScan
from nav_msgs.msg import MapMetaData

from v2x_perception.msg import GroundTruth, PedestrianState
from v2x_perception.sim.geometry import distance_to_boundaries
from v2x_perception.sim.scenario import load_scenario
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import (MessageCollector, compare_grids,
                                            ground_truth_primitives, laser_pose_in_map,
                                            rasterise_ground_truth, scan_points_in_map,
                                            stamp_seconds)

NODE = "/scenario_node"
SCAN_PERIOD_S = 0.04


class TestScenarioNode(unittest.TestCase):
    """Collects the whole run once, then each test checks one property of it."""

    @classmethod
    def setUpClass(cls):
        cls.start_s = rospy.get_param(NODE + "/start_time_s")
        cls.duration_s = rospy.get_param(NODE + "/duration_s")
        cls.scenario = load_scenario(rospy.get_param(NODE + "/scenario"))
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0), debug=False)
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.gt = MessageCollector("ground_truth", GroundTruth)
        cls.scan = MessageCollector("scan", LaserScan)   # last: the node waits for all three
        end_s = cls.start_s + cls.duration_s
        cls.scans = cls.scan.collect_window(cls.start_s, end_s, timeout_s=90.0)
        cls.gts = cls.gt.collect_window(cls.start_s, end_s, timeout_s=30.0)
        cls.gt_by_stamp = {m.header.stamp: m for m in cls.gts}

    def test_scans_have_the_sick_lms1xx_layout(self):
        self.assertTrue(self.scans)
        for scan in self.scans:
            self.assertEqual(len(scan.ranges), 541)
            self.assertEqual(scan.header.frame_id, "laser")
        s = self.scans[0]
        self.assertAlmostEqual(s.angle_min, -math.radians(135.0), places=5)
        self.assertAlmostEqual(s.angle_max, math.radians(135.0), places=5)
        self.assertAlmostEqual(s.angle_increment, math.radians(0.5), places=6)
        self.assertAlmostEqual(s.scan_time, SCAN_PERIOD_S, places=6)
        self.assertAlmostEqual(s.time_increment, SCAN_PERIOD_S / 720.0, places=9)
        self.assertAlmostEqual(s.range_min, 0.05, places=6)
        self.assertAlmostEqual(s.range_max, 20.0, places=6)
        # Beams that hit nothing (behind the kerb gap, far up the road) are inf, not range_max.
        self.assertTrue(any(math.isinf(r) for r in s.ranges))

    def test_every_scan_arrives_with_monotonic_periodic_sim_stamps(self):
        stamps = np.array([stamp_seconds(m) for m in self.scans])
        expected = int(round(self.duration_s / SCAN_PERIOD_S)) + 1
        self.assertEqual(len(stamps), expected, "scans lost or duplicated")
        self.assertAlmostEqual(stamps[0], self.start_s, places=6)
        np.testing.assert_allclose(np.diff(stamps), SCAN_PERIOD_S, atol=1e-6)

    def test_ground_truth_has_the_same_stamps_as_the_scans(self):
        self.assertEqual([m.header.stamp for m in self.gts],
                         [m.header.stamp for m in self.scans])
        self.assertEqual(self.gts[0].header.frame_id, "map")

    def test_map_to_laser_resolves_at_scan_stamps(self):
        for scan in self.scans[::10] + [self.scans[-1]]:
            pose = laser_pose_in_map(self.tf_buffer, scan, timeout_s=30.0)
            # Ego waits at (0, -1.75) facing +x; the laser mount is 0.16 m ahead of base_link.
            self.assertAlmostEqual(pose.x_m, 0.16, places=6)
            self.assertAlmostEqual(pose.y_m, -1.75, places=6)
            self.assertAlmostEqual(pose.yaw_rad, 0.0, places=6)
        chain = self.tf_buffer.lookup_transform_core("base_link", "laser",
                                                     self.scans[0].header.stamp)
        self.assertAlmostEqual(chain.transform.translation.z, 0.25 + 0.07, places=6)
        self.assertTrue(self.tf_buffer.can_transform_core("odom", "laser_mount_link",
                                                          self.scans[0].header.stamp)[0])

    def test_ground_truth_pedestrian_walks_0_1_mps_in_plus_y(self):
        t = np.array([stamp_seconds(m) for m in self.gts])
        peds = [m.pedestrians[0] for m in self.gts]
        self.assertTrue(all(len(m.pedestrians) == 1 for m in self.gts))
        y = np.array([p.position.y for p in peds])
        x = np.array([p.position.x for p in peds])
        vy, _ = np.polyfit(t, y, 1)
        self.assertAlmostEqual(vy, 0.1, places=6)
        self.assertLess(np.ptp(x), 1e-9)
        self.assertAlmostEqual(y[-1] - y[0], 0.1 * self.duration_s, places=6)
        for p in peds:
            self.assertTrue(p.moving)
            self.assertEqual(p.shape, PedestrianState.SHAPE_CIRCLE)
            self.assertAlmostEqual(p.velocity.y, 0.1, places=9)
            self.assertAlmostEqual(p.velocity.x, 0.0, places=9)

    def test_lidar_hits_lie_on_the_pedestrian_and_static_world(self):
        sigma = self.scenario.lidar.range_noise_std_m
        world = self.scenario.world
        for scan in self.scans[::5]:
            gt = self.gt_by_stamp[scan.header.stamp]
            pose = laser_pose_in_map(self.tf_buffer, scan, timeout_s=30.0)
            points, _ = scan_points_in_map(scan, pose)
            circles, ellipses = ground_truth_primitives(gt)
            d_world = distance_to_boundaries(points, world.segment_array(), world.pole_array())
            d_ped = distance_to_boundaries(points, circles=circles, ellipses=ellipses)
            self.assertGreater(len(points), 400)
            # Range noise is along the beam: 6 sigma bounds the distance to the true surface.
            self.assertLess(np.max(np.minimum(d_world, d_ped)), 6.0 * sigma)
            self.assertGreaterEqual(np.count_nonzero(d_ped < 6.0 * sigma), 5,
                                    "the pedestrian should be hit by several beams")

    def test_ground_truth_rasterises_on_a_map_metadata_grid(self):
        info = MapMetaData()
        info.resolution = 0.1
        info.width, info.height = 200, 200
        info.origin.position.x, info.origin.position.y = 0.0, -10.0
        info.origin.orientation.w = 1.0
        gt = self.gts[len(self.gts) // 2]
        grid = rasterise_ground_truth(gt, info)
        rows, cols = np.nonzero(grid)
        ped = gt.pedestrians[0]
        # A 0.25 m disc covers about pi * 0.25^2 / 0.01 = 19.6 cells.
        self.assertTrue(12 <= len(rows) <= 28, len(rows))
        self.assertAlmostEqual(np.mean(cols + 0.5) * 0.1, ped.position.x, delta=0.05)
        self.assertAlmostEqual(np.mean(rows + 0.5) * 0.1 - 10.0, ped.position.y, delta=0.05)
        later = rasterise_ground_truth(self.gts[-1], info)
        comparison = compare_grids(later, grid)
        self.assertGreater(comparison.misses, 0, "the pedestrian moved 0.3 m")
        self.assertLess(comparison.iou, 1.0)
        self.assertEqual(compare_grids(grid, grid).iou, 1.0)


if __name__ == "__main__":
    rospy.init_node("test_scenario_node")
    rostest_runner.rosrun("v2x_perception", "test_scenario_node", TestScenarioNode)

#!/usr/bin/python3
"""rostest: the OBU end to end in simulated time (see obu.test).

Ground truth lives in the shared global frame ``map`` (ENU about the global datum):

* the vehicle drives a gentle left curve at 5 m/s (yaw rate 0.05 rad/s) starting ~400 m west of
  the datum, i.e. west of 6 deg E in UTM zone 31 while the datum is in zone 32; its fixes are the
  truth converted to WGS-84, its nav_odom carries the ENU heading at the vehicle and body twist;
* from ``t0 + 4 s`` two pedestrians (one standing, one walking at 1.4 m/s) are in the radar's
  object list: the CAN log (written here with python-can before the clock starts) holds their
  exact relative positions and velocities, quantised by the ARS408 encoding, one lost cycle and
  some garbage frames;
* from ``t0 + 4 s`` the camera sees a walker (a person cut from vtest.avi, pasted onto a grey
  image) 6 m in front of it (depth image), which moves with the car;
* at 10 Hz the occupancy tracker's ``tracked_objects`` arrive in a grid frame ``odom_lidar``
  (a static tf from map, rotated by 30 deg): a confirmed moving track with a footprint, a
  tentative, a coasting and a NaN one (none of which may be sent), and a confirmed track on the
  standing pedestrian (fused into the radar's object once the radar sees it).

Checks: positions / velocities of the sent objects against truth at their measurement times,
the lidar track in map coordinates (rotated covariances, SENSOR_LIDAR), and the send
intervals: 0.8 s before the pedestrians (4 m at 5 m/s), 0.5 s after (CPM rule).
"""

import math
import os
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, NavSatFix, NavSatStatus

from v2x_perception.msg import TrackedObject, TrackedObjectArray, V2XObjectList
from v2x_perception.obu import ars408
from v2x_perception.obu import camera_model as cm
from v2x_perception.obu.geodesy import LocalCartesian, RigidTransform
from v2x_perception.obu.object_list_builder import LIDAR_ID_BASE
from v2x_perception.obu.ros_conversions import transform_stamped
from v2x_perception.v2x.conversions import object_list_from_msg
from v2x_perception.v2x.objects import ObjectClass, Sensor
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.can_log import write_log

PKG = "v2x_perception"
VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"

SPEED = 5.0                    # [m/s]
YAW_RATE = 0.05                # [rad/s]
START = np.array([-400.0, 100.0])
YAW0 = math.radians(20.0)
RADAR_MOUNT = (3.6, 0.0)       # config/obu.yaml
CAMERA_MOUNT = (1.8, 0.0, 1.3)
RADAR_PERIOD = 0.072
PED_START = 4.0                # pedestrians from t0 + 4 s
PASTE = (150, 300)             # top, left of the pasted walker [px]
PED_DEPTH = 6.0                # [m]
K = (600.0, 600.0, 320.0, 240.0)

# Tolerances: ARS408 quantisation is 0.2 m / 0.25 m/s; tf interpolation between 20 Hz fixes.
POS_TOL_RADAR = 0.35
VEL_TOL_RADAR = 0.35
POS_TOL_CAMERA = 0.6
RATE_TOL = 0.07


def vehicle(tau):
    """Pose and velocity of base_link in map at ``tau`` seconds after t0."""
    yaw = YAW0 + YAW_RATE * tau
    r = SPEED / YAW_RATE
    pos = START + r * np.array([math.sin(yaw) - math.sin(YAW0), -(math.cos(yaw) - math.cos(YAW0))])
    vel = SPEED * np.array([math.cos(yaw), math.sin(yaw)])
    return pos, yaw, vel


def pedestrians(tau):
    """id -> (position, velocity) in map."""
    p0, yaw0, _ = vehicle(6.0)
    fwd, left = np.array([math.cos(yaw0), math.sin(yaw0)]), np.array([-math.sin(yaw0),
                                                                       math.cos(yaw0)])
    standing = p0 + 25.0 * fwd + 4.0 * left
    walk_v = -1.4 * left
    walking = p0 + 30.0 * fwd + 6.0 * left + walk_v * (tau - 6.0)
    return {11: (standing, np.zeros(2)), 42: (walking, walk_v)}


# Lidar tracks (in GRID_FRAME, T_MAP_GRID from map; published by this test as a static tf).
GRID_FRAME = "odom_lidar"
GRID_YAW = math.radians(30.0)
T_MAP_GRID = RigidTransform.from_yaw(-390.0, 95.0, GRID_YAW)
LIDAR_MOVING, LIDAR_TENTATIVE, LIDAR_COASTING, LIDAR_NAN, LIDAR_ON_PED = 5, 6, 7, 8, 9
LIDAR_VEL_GRID = np.array([0.8, 0.0])                      # along the grid's x [m/s]
LIDAR_POS_COV_GRID = np.array([[0.04, 0.01], [0.01, 0.25]])
LIDAR_VEL_COV_GRID = np.array([[0.09, 0.0], [0.0, 0.01]])
LIDAR_PITCH = 0.1                                          # grid cell size [m]
LIDAR_ON_PED_COV = 0.09                                    # per axis [m^2]: less precise than
                                                           # the radar's (0.1 m, 0.2 m rms)


def rot(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def lidar_truth(tau):
    """id -> map position of the lidar tracks at ``tau``: the moving one drives along the grid's
    x axis, 8 m right of the vehicle's path; the others stand (more than 5 m from everything)."""
    p0, yaw0, _ = vehicle(6.0)
    fwd, left = np.array([math.cos(yaw0), math.sin(yaw0)]), np.array([-math.sin(yaw0),
                                                                       math.cos(yaw0)])
    v_map = rot(GRID_YAW) @ LIDAR_VEL_GRID
    return {LIDAR_MOVING: p0 + 20.0 * fwd - 8.0 * left + v_map * tau,
            LIDAR_TENTATIVE: p0 + 10.0 * fwd - 6.0 * left,
            LIDAR_COASTING: p0 + 35.0 * fwd + 12.0 * left,
            LIDAR_ON_PED: pedestrians(tau)[11][0]}


def tracked_objects(stamp, tau):
    """The tracker's output at ``tau`` in GRID_FRAME."""
    msg = TrackedObjectArray()
    msg.header.stamp = stamp
    msg.header.frame_id = GRID_FRAME
    to_grid = T_MAP_GRID.inverse()
    truth = lidar_truth(tau)
    states = {LIDAR_MOVING: TrackedObject.STATE_CONFIRMED,
              LIDAR_TENTATIVE: TrackedObject.STATE_TENTATIVE,
              LIDAR_COASTING: TrackedObject.STATE_COASTING,
              LIDAR_NAN: TrackedObject.STATE_CONFIRMED,
              LIDAR_ON_PED: TrackedObject.STATE_CONFIRMED}
    for tid, state in sorted(states.items()):
        m = TrackedObject()
        m.id, m.state, m.hits, m.age_s = tid, state, 10, 1.0
        if tid == LIDAR_NAN:
            m.position.x, m.position.y = math.nan, 3.0
            m.position_covariance = [0.04, 0.0, 0.0, 0.04]
            m.velocity_covariance = [0.04, 0.0, 0.0, 0.04]
            msg.objects.append(m)
            continue
        p = to_grid.apply([truth[tid][0], truth[tid][1], 0.0])
        m.position.x, m.position.y = p[0], p[1]
        if tid == LIDAR_ON_PED:
            m.position_covariance = [LIDAR_ON_PED_COV, 0.0, 0.0, LIDAR_ON_PED_COV]
            m.velocity_covariance = [0.04, 0.0, 0.0, 0.04]
        else:
            m.position_covariance = LIDAR_POS_COV_GRID.ravel().tolist()
            m.velocity_covariance = LIDAR_VEL_COV_GRID.ravel().tolist()
        if tid == LIDAR_MOVING:
            m.velocity.x, m.velocity.y = LIDAR_VEL_GRID
            m.speed, m.heading, m.moving = float(np.linalg.norm(LIDAR_VEL_GRID)), 0.0, True
            # 5 x 3 cells along / across the motion.
            for i in range(5):
                for j in range(3):
                    m.footprint_cells.append(Point(p[0] + LIDAR_PITCH * (i - 2),
                                                   p[1] + LIDAR_PITCH * (j - 1), 0.0))
                    m.footprint_probabilities.append(0.9)
        msg.objects.append(m)
    return msg


def radar_view(tau):
    """SimObjects as the radar sees the truth at ``tau``."""
    pos, yaw, vel = vehicle(tau)
    r = rot(yaw)
    sensor = pos + r @ np.array(RADAR_MOUNT)
    v_sensor = vel + YAW_RATE * np.array([-(r @ RADAR_MOUNT)[1], (r @ RADAR_MOUNT)[0]])
    out = []
    for pid, (p, v) in sorted(pedestrians(tau).items()):
        p_s = r.T @ (p - sensor)
        # Rate of change of p_s in the rotating radar frame.
        v_rel = r.T @ (v - v_sensor) - YAW_RATE * np.array([-p_s[1], p_s[0]])
        out.append(ars408.SimObject(pid, p_s[0], p_s[1], v_rel[0], v_rel[1],
                                    ars408.ObjClass.PEDESTRIAN, dist_rms_m=(0.1, 0.2)))
    return out


def write_radar_log(path, t0, duration):
    frames = []
    k = 0
    counter = 500
    while k * RADAR_PERIOD <= duration:
        tau = k * RADAR_PERIOD
        t = t0 + tau
        objs = radar_view(tau) if tau >= PED_START else []
        if k == 30:
            counter += 1                       # a lost cycle
        cyc = ars408.cycle_frames(counter, objs)
        if k % 10 == 3:
            cyc.insert(1, (0x60B, b"\x01\x02"))   # a short frame
            cyc.append((0x701, bytes(8)))          # cluster frame: unknown here
        for i, (arb_id, data) in enumerate(cyc):
            frames.append((t + i * 2e-4, arb_id, data))
        counter += 1
        k += 1
    write_log(path, frames)


def camera_truth(tau):
    """Map position of the pasted walker (its centre pixel at PED_DEPTH) at ``tau``."""
    fx, fy, cx, cy = K
    u = PASTE[1] + 95 / 2.0
    v = PASTE[0] + 175 / 2.0
    x_opt = (u - cx) * PED_DEPTH / fx
    y_opt = (v - cy) * PED_DEPTH / fy
    base = np.array([CAMERA_MOUNT[0] + PED_DEPTH, -x_opt])
    pos, yaw, _ = vehicle(tau)
    return pos + rot(yaw) @ base, CAMERA_MOUNT[2] - y_opt


class ObuEndToEnd(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_obu_node")
        cls.t0 = float(rospy.get_param("~t0", 100.0))
        cls.duration = float(rospy.get_param("~duration_s", 12.0))
        cls.log_path = rospy.get_param("~can_log")
        cls.datum = LocalCartesian(float(rospy.get_param("~global_datum_lat")),
                                   float(rospy.get_param("~global_datum_lon")),
                                   float(rospy.get_param("~global_datum_alt")))
        write_radar_log(cls.log_path, cls.t0, cls.duration)
        cls.lists = []
        cls.lock = threading.Lock()
        rospy.Subscriber("obu/object_list", V2XObjectList, cls._on_list, queue_size=100)
        cls.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        cls.fix_pub = rospy.Publisher("fix", NavSatFix, queue_size=10)
        cls.nav_pub = rospy.Publisher("nav_odom", Odometry, queue_size=10)
        cls.img_pub = rospy.Publisher("camera/color/image_raw", Image, queue_size=2)
        cls.depth_pub = rospy.Publisher("camera/aligned_depth_to_color/image_raw", Image,
                                        queue_size=2)
        cls.info_pub = rospy.Publisher("camera/color/camera_info", CameraInfo, queue_size=2)
        cls.tracks_pub = rospy.Publisher("tracked_objects", TrackedObjectArray, queue_size=5)
        cls.static_tf = tf2_ros.StaticTransformBroadcaster()
        cls.static_tf.sendTransform(transform_stamped(T_MAP_GRID, "map", GRID_FRAME,
                                                      rospy.Time.from_sec(cls.t0 - 2.0)))
        cls.camera = cls._camera_images()
        cls._drive()

    @classmethod
    def _on_list(cls, msg):
        with cls.lock:
            cls.lists.append(msg)

    @classmethod
    def _camera_images(cls):
        if not os.path.exists(VTEST):
            rospy.logwarn("%s absent (Debian opencv-doc): camera part not tested", VTEST)
            return None
        import cv2
        cap = cv2.VideoCapture(VTEST)
        cap.set(cv2.CAP_PROP_POS_FRAMES, 100)
        ok, frame = cap.read()
        if not ok:
            return None
        crop = frame[95:270, 555:650]
        empty = np.full((480, 640, 3), 128, np.uint8)
        person = empty.copy()
        person[PASTE[0]:PASTE[0] + crop.shape[0], PASTE[1]:PASTE[1] + crop.shape[1]] = crop
        depth = np.full((480, 640), 25000, np.uint16)
        depth[PASTE[0]:PASTE[0] + crop.shape[0], PASTE[1]:PASTE[1] + crop.shape[1]] = \
            int(PED_DEPTH * 1000)
        return empty, person, depth

    @classmethod
    def _publish_image(cls, stamp, tau):
        empty, person, depth = cls.camera
        for pub, arr, enc in ((cls.depth_pub, depth, "16UC1"),
                              (cls.img_pub, person if tau >= PED_START else empty, "bgr8")):
            msg = Image(**cm.numpy_to_image_fields(arr, enc))
            msg.header.stamp = stamp
            msg.header.frame_id = "camera_color_optical_frame"
            pub.publish(msg)
        info = CameraInfo()
        info.header.stamp = stamp
        info.header.frame_id = "camera_color_optical_frame"
        info.width, info.height = 640, 480
        fx, fy, cx, cy = K
        info.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1]
        info.D = [0.0] * 5
        info.distortion_model = "plumb_bob"
        cls.info_pub.publish(info)

    @classmethod
    def _publish_gps(cls, stamp, tau):
        pos, yaw, _ = vehicle(tau)
        antenna = np.array([pos[0], pos[1], 1.5])   # config antenna_offset_m: [0, 0, 1.5]
        lat, lon, alt = cls.datum.reverse(antenna[0], antenna[1], cls.datum.alt_m + antenna[2])
        fix = NavSatFix()
        fix.header.stamp = stamp
        fix.header.frame_id = "gps"
        fix.status.status = NavSatStatus.STATUS_FIX
        fix.latitude, fix.longitude, fix.altitude = lat, lon, alt
        fix.position_covariance = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.04]
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
        nav = Odometry()
        nav.header.stamp = stamp
        nav.header.frame_id = "ins"
        nav.child_frame_id = "base_link"
        # ENU heading at the vehicle: the map yaw minus the rotation between the two ENU planes.
        yaw_local = yaw - cls.datum.heading_offset_rad(lat, lon)
        nav.pose.pose.orientation.z, nav.pose.pose.orientation.w = (math.sin(yaw_local / 2),
                                                                   math.cos(yaw_local / 2))
        nav.pose.covariance[35] = 1e-4
        nav.twist.twist.linear.x = SPEED
        nav.twist.twist.angular.z = YAW_RATE
        cls.nav_pub.publish(nav)
        cls.fix_pub.publish(fix)

    @classmethod
    def _drive(cls):
        """Advance the clock in 5 ms steps from t0 - 1.5 s at ``~real_time_factor`` (0.5: the
        camera's detector latency must stay well below the OBU's 0.5 s object age limit on a
        loaded 2-core machine); GPS at 20 Hz, camera at 5 Hz. Waits first until the OBU graph is
        connected (a condition, not a sleep)."""
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if (cls.fix_pub.get_num_connections() and cls.nav_pub.get_num_connections()
                    and cls.clock_pub.get_num_connections() >= 3
                    and cls.tracks_pub.get_num_connections()
                    and (cls.camera is None or cls.img_pub.get_num_connections())):
                break
            time.sleep(0.05)
        step = 0.005
        wall_step = step / float(rospy.get_param("~real_time_factor", 0.5))
        n = int(round((cls.duration + 1.5) / step))
        wall0 = time.monotonic()
        for k in range(n + 1):
            tau = -1.5 + k * step
            stamp = rospy.Time.from_sec(cls.t0 + tau)
            cls.clock_pub.publish(Clock(clock=stamp))
            if k % 10 == 0 and tau >= -1.0:
                cls._publish_gps(stamp, tau)
            if cls.camera is not None and k % 40 == 0 and tau >= -1.0:
                cls._publish_image(stamp, tau)
            if k % 20 == 5 and tau >= -1.0:
                cls.tracks_pub.publish(tracked_objects(stamp, tau))
            # Pace at about real time so the nodes keep up (wall pacing only; no fixed waits).
            ahead = wall0 + (k + 1) * wall_step - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)

    def _lists(self):
        with self.lock:
            return [object_list_from_msg(m) for m in self.lists]

    def test_lists_are_in_the_global_frame_with_ego_truth(self):
        lists = self._lists()
        self.assertGreater(len(lists), 10, "too few object lists: %d" % len(lists))
        for ol in lists:
            self.assertEqual(ol.frame_id, "map")
            self.assertEqual(ol.station_id, 7)
            pos, yaw, vel = vehicle(ol.stamp_s - self.t0)
            self.assertLess(np.linalg.norm(ol.ego.position - pos), 0.3, ol.stamp_s)
            self.assertLess(abs(math.remainder(ol.ego.yaw - yaw, math.tau)), 0.01)
            self.assertLess(np.linalg.norm(ol.ego.velocity - vel), 0.1)

    def test_radar_pedestrians_match_truth(self):
        seen = {11: 0, 42: 0}
        worst = worst_v = 0.0
        for ol in self._lists():
            for o in ol.objects:
                if not o.source_sensors & Sensor.RADAR:
                    continue
                self.assertIn(o.object_id, seen)
                tau = o.stamp_s - self.t0
                p, v = pedestrians(tau)[o.object_id]
                err = np.linalg.norm(o.position - p)
                self.assertLess(err, POS_TOL_RADAR, "object %d at %.3f: %s vs %s"
                                % (o.object_id, tau, o.position, p))
                self.assertLess(np.linalg.norm(o.velocity - v), VEL_TOL_RADAR,
                                "object %d velocity %s vs %s" % (o.object_id, o.velocity, v))
                self.assertEqual(o.classification, ObjectClass.PEDESTRIAN)
                worst = max(worst, err)
                worst_v = max(worst_v, float(np.linalg.norm(o.velocity - v)))
                seen[o.object_id] += 1
        sys.stderr.write("radar objects seen %s, worst position error %.3f m, velocity %.3f m/s\n"
                         % (seen, worst, worst_v))
        self.assertTrue(all(n >= 5 for n in seen.values()), seen)

    def test_camera_pedestrian_matches_truth(self):
        if self.camera is None:
            self.skipTest("%s absent: install Debian's opencv-doc" % VTEST)
        n, worst = 0, 0.0
        for ol in self._lists():
            for o in ol.objects:
                if o.source_sensors != Sensor.CAMERA:
                    continue
                truth, _ = camera_truth(o.stamp_s - self.t0)
                self.assertLess(np.linalg.norm(o.position - truth), POS_TOL_CAMERA,
                                "camera object at %.3f: %s vs %s" % (o.stamp_s - self.t0,
                                                                    o.position, truth))
                self.assertEqual(o.classification, ObjectClass.PEDESTRIAN)
                worst = max(worst, float(np.linalg.norm(o.position - truth)))
                n += 1
        sys.stderr.write("camera objects %d, worst position error %.3f m\n" % (n, worst))
        self.assertGreaterEqual(n, 5)

    def test_lidar_track_in_map_coordinates(self):
        rot_grid = rot(GRID_YAW)
        n = 0
        for ol in self._lists():
            for o in ol.objects:
                if o.object_id != LIDAR_ID_BASE + LIDAR_MOVING:
                    continue
                tau = o.stamp_s - self.t0
                self.assertEqual(o.source_sensors, Sensor.LIDAR)
                self.assertEqual(o.classification, ObjectClass.UNKNOWN)
                truth = lidar_truth(tau)[LIDAR_MOVING]
                self.assertLess(np.linalg.norm(o.position - truth), 1e-4,
                                "lidar track at %.3f: %s vs %s" % (tau, o.position, truth))
                np.testing.assert_allclose(o.velocity, rot_grid @ LIDAR_VEL_GRID, atol=1e-9)
                # Plus the near-side centroid bias the OBU adds for the RSU's association.
                bias = rospy.get_param("/obu/lidar_centroid_bias_std_m", 0.15)
                np.testing.assert_allclose(o.position_cov, rot_grid @ LIDAR_POS_COV_GRID @ rot_grid.T
                                           + bias ** 2 * np.eye(2), atol=1e-9)
                np.testing.assert_allclose(o.velocity_cov,
                                           rot_grid @ LIDAR_VEL_COV_GRID @ rot_grid.T, atol=1e-9)
                self.assertAlmostEqual(o.yaw, GRID_YAW, delta=1e-6)     # direction of motion
                np.testing.assert_allclose(o.dimensions, [0.5, 0.3, 0.0], atol=1e-6)
                n += 1
        sys.stderr.write("lidar track %d sent %d times\n" % (LIDAR_MOVING, n))
        self.assertGreaterEqual(n, 10)

    def test_tentative_coasting_and_nan_tracks_are_not_sent(self):
        unwanted = {LIDAR_ID_BASE + i for i in (LIDAR_TENTATIVE, LIDAR_COASTING, LIDAR_NAN)}
        truth = lidar_truth(0.0)
        lidar_seen = 0
        for ol in self._lists():
            for o in ol.objects:
                self.assertNotIn(o.object_id, unwanted, "object %d sent" % o.object_id)
                for tid in (LIDAR_TENTATIVE, LIDAR_COASTING):
                    self.assertGreater(np.linalg.norm(o.position - truth[tid]), 1.0,
                                       "an object at track %d: %s" % (tid, o))
                lidar_seen += o.object_id == LIDAR_ID_BASE + LIDAR_MOVING
        # Not vacuous: the same messages' confirmed track went through.
        self.assertGreaterEqual(lidar_seen, 10)

    def test_lidar_track_on_the_radar_pedestrian_is_fused_not_sent_twice(self):
        alone, fused = 0, 0
        for ol in self._lists():
            tau = ol.stamp_s - self.t0
            ped = pedestrians(tau)[11][0]
            near = [o for o in ol.objects if o.source_sensors & Sensor.LIDAR
                    and np.linalg.norm(o.position - ped) < 1.5]
            if tau < PED_START:
                # Before the radar sees the pedestrian: the lidar track alone, with its own id.
                ids = [o.object_id for o in near]
                self.assertIn(ids, ([], [LIDAR_ID_BASE + LIDAR_ON_PED]), tau)
                alone += bool(ids)
            elif tau > PED_START + 1.0:
                self.assertEqual(len(near), 1, "at %.3f: %s" % (tau, near))
                o = near[0]
                self.assertEqual(o.object_id, 11)
                self.assertTrue(o.source_sensors & Sensor.RADAR, o)
                self.assertEqual(o.classification, ObjectClass.PEDESTRIAN)
                # The radar's position is the more precise one: kept.
                self.assertLess(np.trace(o.position_cov), 2 * LIDAR_ON_PED_COV - 1e-3)
                fused += 1
        sys.stderr.write("lidar track on pedestrian 11: alone in %d lists, fused in %d\n"
                         % (alone, fused))
        self.assertGreaterEqual(alone, 3)
        self.assertGreaterEqual(fused, 5)

    def test_send_intervals_follow_the_policy(self):
        stamps = [ol.stamp_s - self.t0 for ol in self._lists()]
        gaps = np.diff(stamps)
        sys.stderr.write("send times %s\n" % np.round(stamps, 3).tolist())
        self.assertTrue(np.all(gaps >= 0.1 - 1e-6) and np.all(gaps <= 1.0 + RATE_TOL), gaps)
        # Before the pedestrians: the 4 m rule at 5 m/s (the chord of the curve is a hair
        # shorter than the arc, hence the 20 ms check period's extra tick).
        early = [g for s, g in zip(stamps[1:], gaps) if -0.2 < s - g and s < PED_START]
        self.assertGreaterEqual(len(early), 3, stamps)
        for g in early:
            self.assertAlmostEqual(g, 0.8, delta=RATE_TOL)
        # With pedestrians in the list: the CPM 500 ms rule.
        late = [g for s, g in zip(stamps[1:], gaps) if s - g > PED_START + 0.6]
        self.assertGreaterEqual(len(late), 8, stamps)
        for g in late:
            self.assertAlmostEqual(g, 0.5, delta=RATE_TOL)


if __name__ == "__main__":
    try:
        rostest_runner.rosrun(PKG, "obu_end_to_end", ObuEndToEnd, sys.argv)
    finally:
        path = rospy.get_param("~can_log", "") if rospy.core.is_initialized() else ""
        if path and os.path.exists(path):
            os.remove(path)

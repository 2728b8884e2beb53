"""GPS section nodes: ``geo_nav_transform_node`` (fix -> local ENU) and ``global_frame_node``
(local ENU -> shared global frame + tf).

tf tree they build (REP-105 style)::

    map (global_frame, ENU at the shared datum)
     └── enu (local_frame, ENU at the vehicle's datum)      static, global_frame_node
          └── base_link                                     dynamic, global_frame_node
               ├── radar                                    static, launch file
               └── camera_link -> camera_color_optical_frame  static, launch file

All world frames are ENU (x east, y north, z up), bodies x forward, y left, z up (REP-103).
"""

import dataclasses
import math
import threading
from typing import List, Union

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import Odometry
from sensor_msgs.msg import NavSatFix, NavSatStatus

from v2x_perception.obu.geodesy import (LocalCartesian, RigidTransform, enu_to_enu,
                                        is_valid_fix, rotate_covariance)
from v2x_perception.obu.ros_conversions import lookup_rigid, rigid_from_pose, set_pose, transform_stamped
from v2x_perception.node_runner import config_from_params, run_node


#: A datum coordinate: a number, or its text (roslaunch passes ``value="nan"`` as a string).
Number = Union[float, str]


def _numbers(config, names):
    """``config``'s fields ``names`` as floats, or a ValueError naming the parameter."""
    for name in names:
        value = getattr(config, name)
        try:
            setattr(config, name, float(value))
        except (TypeError, ValueError):
            raise ValueError("~%s must be a number, got %r" % (name, value))


@dataclasses.dataclass
class GeoNavTransformConfig:
    """The geo_nav_transform_node's private parameters (field = parameter name); a NaN datum
    latitude or longitude: the first valid fix becomes the datum."""

    local_frame: str = "enu"
    base_frame: str = "base_link"
    antenna_offset_m: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    zero_altitude: bool = False
    min_course_speed_mps: float = 1.0
    nav_odom_timeout_s: float = 0.5
    unknown_position_std_m: float = 5.0
    course_heading_std_rad: float = 0.1
    datum_lat_deg: Number = float("nan")
    datum_lon_deg: Number = float("nan")
    datum_alt_m: Number = 0.0

    def __post_init__(self):
        _numbers(self, ("datum_lat_deg", "datum_lon_deg", "datum_alt_m"))
        if not self.local_frame or not self.base_frame:
            raise ValueError("~local_frame and ~base_frame must not be empty")
        if len(self.antenna_offset_m) != 3:
            raise ValueError("~antenna_offset_m must be 3 numbers [m], got %r"
                             % (self.antenna_offset_m,))
        for name in ("min_course_speed_mps", "nav_odom_timeout_s", "unknown_position_std_m",
                     "course_heading_std_rad"):
            if not getattr(self, name) >= 0.0:
                raise ValueError("~%s must be >= 0, got %r" % (name, getattr(self, name)))


@dataclasses.dataclass
class GlobalFrameConfig:
    """The global_frame_node's private parameters (field = parameter name); the global datum is
    required."""

    global_frame: str = "map"
    publish_tf: bool = True
    base_parent_frame: str = ""
    tf_timeout_s: float = 0.1
    global_datum_lat_deg: Number = float("nan")
    global_datum_lon_deg: Number = float("nan")
    global_datum_alt_m: Number = 0.0

    def __post_init__(self):
        _numbers(self, ("global_datum_lat_deg", "global_datum_lon_deg", "global_datum_alt_m"))
        if not (math.isfinite(self.global_datum_lat_deg) and
                math.isfinite(self.global_datum_lon_deg)):
            raise ValueError("global_frame_node needs ~global_datum_lat_deg and "
                             "~global_datum_lon_deg (the datum shared with the RSU)")
        if not self.global_frame:
            raise ValueError("~global_frame must not be empty")
        if not self.tf_timeout_s >= 0.0:
            raise ValueError("~tf_timeout_s must be >= 0, got %r" % self.tf_timeout_s)


class GeoNavTransformNode:
    """NavSatFix (+ optional metric ``nav_odom``) -> ``geo_nav_odom`` in local ENU.

    ``nav_odom`` is an *already metric* odometry (an INS or wheel/visual odometry solution),
    never latitude/longitude stuffed into position x/y as geonav_transform's input is. Only its
    orientation (ENU yaw at the vehicle, REP-103: 0 = east, CCW) and its twist (in its
    child_frame_id, the body) are used; its position is ignored. Without it the heading is the
    course over ground of successive fixes (when faster than ``~min_course_speed_mps``).
    """

    def __init__(self):
        cfg = config_from_params(GeoNavTransformConfig)
        self.local_frame = cfg.local_frame
        self.base_frame = cfg.base_frame
        self.antenna_offset = np.asarray(cfg.antenna_offset_m, dtype=float)
        self.zero_altitude = cfg.zero_altitude
        self.min_course_speed = cfg.min_course_speed_mps
        self.nav_odom_timeout = cfg.nav_odom_timeout_s
        self.unknown_std = cfg.unknown_position_std_m
        self.heading_std = cfg.course_heading_std_rad
        lat, lon, alt = cfg.datum_lat_deg, cfg.datum_lon_deg, cfg.datum_alt_m
        self.lc = None
        self._lock = threading.Lock()
        self._last = None           # (stamp_s, enu antenna position)
        self._yaw = None
        self._nav = None            # (stamp_s, yaw_local, twist, cov)
        self.pub = rospy.Publisher("geo_nav_odom", Odometry, queue_size=10)
        self.datum_pub = rospy.Publisher("geo_nav_datum", NavSatFix, queue_size=1, latch=True)
        if math.isfinite(lat) and math.isfinite(lon):
            self._set_datum(lat, lon, alt if math.isfinite(alt) else 0.0)
        else:
            rospy.loginfo("geo_nav_transform: no ~datum_lat_deg/~datum_lon_deg: the first valid "
                          "fix becomes the datum")
        rospy.Subscriber("nav_odom", Odometry, self._on_nav_odom, queue_size=10)
        rospy.Subscriber("fix", NavSatFix, self._on_fix, queue_size=10)

    def _set_datum(self, lat, lon, alt):
        self.lc = LocalCartesian(lat, lon, alt)
        msg = NavSatFix()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = self.local_frame
        msg.status.status = NavSatStatus.STATUS_FIX
        msg.latitude, msg.longitude, msg.altitude = lat, lon, alt
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        self.datum_pub.publish(msg)
        rospy.loginfo("geo_nav_transform: datum %.9f deg, %.9f deg, %.3f m -> frame %s",
                      lat, lon, alt, self.local_frame)

    def _on_nav_odom(self, msg):
        q = msg.pose.pose.orientation
        if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)) or \
                abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) > 0.1:
            rospy.logwarn_throttle(5.0, "geo_nav_transform: nav_odom orientation is not a unit "
                                   "quaternion: ignored")
            return
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        with self._lock:
            self._nav = (msg.header.stamp.to_sec(), yaw, msg.twist.twist,
                         np.asarray(msg.pose.covariance).reshape(6, 6)[5, 5])

    def _on_fix(self, fix):
        if fix.status.status < NavSatStatus.STATUS_FIX:
            rospy.logwarn_throttle(5.0, "geo_nav_transform: fix without a position (status %d):"
                                   " ignored" % fix.status.status)
            return
        if not is_valid_fix(fix.latitude, fix.longitude, fix.altitude):
            rospy.logwarn_throttle(5.0, "geo_nav_transform: invalid fix (%r, %r, %r): ignored"
                                   % (fix.latitude, fix.longitude, fix.altitude))
            return
        alt = fix.altitude if math.isfinite(fix.altitude) else 0.0
        if self.lc is None:
            self._set_datum(fix.latitude, fix.longitude, alt)
        stamp = fix.header.stamp.to_sec()
        antenna = np.asarray(self.lc.forward(fix.latitude, fix.longitude, alt), dtype=float)
        with self._lock:
            nav = self._nav
            last = self._last
            self._last = (stamp, antenna)
        v_enu = None
        if last is not None and stamp > last[0]:
            v_enu = (antenna - last[1]) / (stamp - last[0])
        twist = None
        yaw_std = self.heading_std
        if nav is not None and abs(stamp - nav[0]) <= self.nav_odom_timeout:
            # INS/odometry heading is relative to true north at the vehicle: rotate it into the
            # datum's ENU axes (the exact "grid convergence", not ignored).
            self._yaw = self.lc.yaw_in_datum(fix.latitude, fix.longitude, nav[1])
            twist = nav[2]
            if nav[3] > 0:
                yaw_std = math.sqrt(nav[3])
        elif v_enu is not None and math.hypot(v_enu[0], v_enu[1]) >= self.min_course_speed:
            self._yaw = math.atan2(v_enu[1], v_enu[0])
        if self._yaw is None:
            rospy.logwarn_throttle(5.0, "geo_nav_transform: no heading yet (no nav_odom and "
                                   "slower than %.1f m/s)" % self.min_course_speed)
            return
        body = RigidTransform.from_yaw(0.0, 0.0, self._yaw)
        base = antenna - body.rotate(self.antenna_offset)
        if self.zero_altitude:
            base[2] = 0.0
        odom = Odometry()
        odom.header.stamp = fix.header.stamp
        odom.header.frame_id = self.local_frame
        odom.child_frame_id = self.base_frame
        set_pose(odom.pose.pose, RigidTransform(body.rotation, base))
        cov = np.zeros((6, 6))
        if fix.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN:
            cov[:3, :3] = np.eye(3) * self.unknown_std ** 2
        else:
            c = np.asarray(fix.position_covariance, dtype=float).reshape(3, 3)
            cov[:3, :3] = rotate_covariance(self.lc.enu_rotation_at(fix.latitude, fix.longitude), c)
        cov[3, 3] = cov[4, 4] = 1e-2
        cov[5, 5] = yaw_std ** 2
        odom.pose.covariance = cov.ravel().tolist()
        if twist is not None:
            odom.twist.twist = twist
        elif v_enu is not None:
            vb = body.inverse().rotate(v_enu)
            odom.twist.twist.linear.x, odom.twist.twist.linear.y = float(vb[0]), float(vb[1])
        self.pub.publish(odom)


class GlobalFrameNode:
    """``geo_nav_odom`` (local ENU) -> ``global_odom`` (shared global ENU) and the tf tree
    ``global_frame -> local_frame -> base_frame``, or, REP 105 on a robot whose driver publishes
    ``odom -> base_link`` (``~base_parent_frame``: odom), ``global_frame -> local_frame -> odom``
    with ``local -> odom = (local -> base, the GPS pose) * (odom -> base)^-1``, as
    robot_localization closes ``map -> odom``: every frame keeps one parent."""

    def __init__(self):
        cfg = config_from_params(GlobalFrameConfig)
        self.global_frame = cfg.global_frame
        self.publish_tf = cfg.publish_tf
        self.base_parent_frame = cfg.base_parent_frame
        self.tf_timeout_s = cfg.tf_timeout_s
        if self.base_parent_frame:
            self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
            self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        alt = cfg.global_datum_alt_m
        self.global_lc = LocalCartesian(cfg.global_datum_lat_deg, cfg.global_datum_lon_deg,
                                        alt if math.isfinite(alt) else 0.0)
        self.t_global_local = None
        self.local_frame = None
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        self.tf = tf2_ros.TransformBroadcaster()
        self.pub = rospy.Publisher("global_odom", Odometry, queue_size=10)
        rospy.Subscriber("geo_nav_datum", NavSatFix, self._on_datum, queue_size=1)
        rospy.Subscriber("geo_nav_odom", Odometry, self._on_odom, queue_size=10)

    def _on_datum(self, msg):
        if not is_valid_fix(msg.latitude, msg.longitude, msg.altitude):
            rospy.logerr_throttle(5.0, "global_frame_node: invalid local datum: ignored")
            return
        local = LocalCartesian(msg.latitude, msg.longitude,
                               msg.altitude if math.isfinite(msg.altitude) else 0.0)
        self.t_global_local = enu_to_enu(local, self.global_lc)
        self.local_frame = msg.header.frame_id or "enu"
        self.static_tf.sendTransform(transform_stamped(
            self.t_global_local, self.global_frame, self.local_frame, msg.header.stamp))
        rospy.loginfo("global_frame_node: %s -> %s: origin at (%.3f, %.3f, %.3f) m, yaw %.6f rad",
                      self.global_frame, self.local_frame, *self.t_global_local.translation,
                      self.t_global_local.yaw)

    def _on_odom(self, msg):
        t = self.t_global_local
        if t is None:
            rospy.logwarn_throttle(5.0, "global_frame_node: no geo_nav_datum yet: odometry "
                                   "dropped")
            return
        if msg.header.frame_id != self.local_frame:
            rospy.logwarn_throttle(5.0, "global_frame_node: geo_nav_odom in frame %r, datum "
                                   "frame is %r" % (msg.header.frame_id, self.local_frame))
        try:
            local_pose = rigid_from_pose(msg.pose.pose)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, "global_frame_node: bad pose: %s" % exc)
            return
        out = Odometry()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.global_frame
        out.child_frame_id = msg.child_frame_id
        set_pose(out.pose.pose, t @ local_pose)
        cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)
        rot6 = np.zeros((6, 6))
        rot6[:3, :3] = rot6[3:, 3:] = t.rotation
        out.pose.covariance = (rot6 @ cov @ rot6.T).ravel().tolist()
        out.twist = msg.twist           # body frame: unchanged
        self.pub.publish(out)
        if not self.publish_tf:
            return
        if not self.base_parent_frame:
            self.tf.sendTransform(transform_stamped(local_pose, self.local_frame,
                                                    msg.child_frame_id, msg.header.stamp))
            return
        parent_base = lookup_rigid(self.tf_buffer, self.base_parent_frame, msg.child_frame_id,
                                   msg.header.stamp, self.tf_timeout_s, "global_frame_node",
                                   "the %s -> %s transform" % (self.local_frame, self.base_parent_frame))
        if parent_base is not None:
            self.tf.sendTransform(transform_stamped(local_pose @ parent_base.inverse(), self.local_frame,
                                                    self.base_parent_frame, msg.header.stamp))


def main_geo_nav_transform():
    run_node("geo_nav_transform", GeoNavTransformNode)


def main_global_frame():
    run_node("global_frame", GlobalFrameNode)

"""The OBU node: merges the radar, camera and lidar sections into one global V2X object list and
sends it at the ETSI CAM/CPM rate (:mod:`~v2x_perception.obu.rate_policy`)."""

import dataclasses
import threading

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import Odometry

from v2x_perception.msg import RadarObjectArray, TrackedObject, TrackedObjectArray, V2XObjectList
from v2x_perception.obu.object_list_builder import (LidarTrack, ObjectListBuilder,
                                                    lidar_to_v2x, lidar_track_problem,
                                                    pedestrian_ids, radar_to_v2x)
from v2x_perception.obu.rate_policy import RatePolicyConfig, SendRatePolicy
from v2x_perception.obu.ros_conversions import (lookup_rigid, radar_msg_to_detections,
                                                rigid_from_pose)
from v2x_perception.v2x.conversions import object_list_from_msg, object_list_to_msg
from v2x_perception.v2x.objects import EgoState, StationType
from v2x_perception.node_runner import config_from_params, run_node


def lidar_tracks_from_msg(msg, include_coasting: bool = False):
    """TrackedObjectArray -> :class:`LidarTrack` list (grid frame): CONFIRMED tracks, and
    COASTING ones if ``include_coasting``; TENTATIVE tracks never. Tracks that only V2X reported
    (``source`` SOURCE_V2X without SOURCE_LIDAR) are not the ego's perception: sending them back
    to the RSU would echo its own objects. ``source`` 0 (bags from before the field) is lidar."""
    states = {TrackedObject.STATE_CONFIRMED}
    if include_coasting:
        states.add(TrackedObject.STATE_COASTING)
    stamp = msg.header.stamp.to_sec()
    out = []
    for m in msg.objects:
        if m.state not in states:
            continue
        if m.source and not m.source & TrackedObject.SOURCE_LIDAR:
            continue
        cells = np.array([(c.x, c.y) for c in m.footprint_cells], dtype=float).reshape(-1, 2)
        out.append(LidarTrack(
            m.id, stamp, (m.position.x, m.position.y),
            np.asarray(m.position_covariance, dtype=float).reshape(2, 2),
            (m.velocity.x, m.velocity.y),
            np.asarray(m.velocity_covariance, dtype=float).reshape(2, 2),
            moving=bool(m.moving), footprint=cells,
            coasting=m.state == TrackedObject.STATE_COASTING))
    return out


@dataclasses.dataclass
class ObuNodeConfig(RatePolicyConfig):
    """The obu_node's private parameters (field = parameter name): the send rules' thresholds
    (:class:`RatePolicyConfig`) and the node's own, checked at start."""

    global_frame: str = "map"
    station_id: int = 1
    tf_timeout_s: float = 0.3
    ego_timeout_s: float = 1.0
    extrapolate_ego: bool = True
    min_existence: float = 0.0
    lidar_include_coasting: bool = False
    vru_max_size_m: float = 2.0
    lidar_centroid_bias_std_m: float = 0.15
    check_period_s: float = 0.02
    check_on_new_data: bool = True
    max_object_age_s: float = 0.5
    fusion_gate_m: float = 1.5

    def __post_init__(self):
        self.validate()
        if not self.global_frame:
            raise ValueError("~global_frame must not be empty")
        if self.station_id < 0:
            raise ValueError("~station_id must be >= 0, got %r" % self.station_id)
        for name in ("check_period_s", "ego_timeout_s", "max_object_age_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError("~%s must be > 0, got %r" % (name, getattr(self, name)))
        for name in ("tf_timeout_s", "vru_max_size_m", "lidar_centroid_bias_std_m",
                     "fusion_gate_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError("~%s must be >= 0, got %r" % (name, getattr(self, name)))


class ObuNode:
    """Subscribes ``global_odom``, ``radar/objects``, ``camera/objects``, ``tracked_objects``;
    publishes ``obu/object_list`` (V2XObjectList in ``~global_frame``)."""

    def __init__(self):
        cfg = config_from_params(ObuNodeConfig)
        self.global_frame = cfg.global_frame
        self.station_id = cfg.station_id
        self.tf_timeout = cfg.tf_timeout_s
        self.ego_timeout = cfg.ego_timeout_s
        self.extrapolate = cfg.extrapolate_ego
        self.min_existence = cfg.min_existence
        self.lidar_include_coasting = cfg.lidar_include_coasting
        self.vru_max_size_m = cfg.vru_max_size_m
        self.lidar_bias_std = cfg.lidar_centroid_bias_std_m
        # The rules also run the moment a section delivers, not only at the next check.
        self.check_on_new_data = cfg.check_on_new_data
        self.policy = SendRatePolicy(cfg)
        if cfg.check_period_s > cfg.min_interval_s:
            rospy.logwarn("obu: ~check_period_s %.3f > ~min_interval_s: ETSI wants T_CheckCamGen"
                          " <= T_GenCamMin", cfg.check_period_s)
        self.builder = ObjectListBuilder(self.station_id, self.global_frame,
                                         cfg.max_object_age_s, cfg.fusion_gate_m)
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()  # one rule check at a time (timer and callbacks)
        self._ego = None       # (stamp_s, position (2,), yaw, velocity global (2,), cov 2x2)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.pub = rospy.Publisher("obu/object_list", V2XObjectList, queue_size=10)
        rospy.Subscriber("global_odom", Odometry, self._on_odom, queue_size=10)
        rospy.Subscriber("radar/objects", RadarObjectArray, self._on_radar, queue_size=5)
        rospy.Subscriber("camera/objects", V2XObjectList, self._on_camera, queue_size=5)
        rospy.Subscriber("tracked_objects", TrackedObjectArray, self._on_tracks, queue_size=5)
        self.timer = rospy.Timer(rospy.Duration(cfg.check_period_s), self._on_timer)

    def _on_odom(self, msg):
        if msg.header.frame_id != self.global_frame:
            rospy.logwarn_throttle(5.0, "obu: global_odom in %r, expected %r: ignored"
                                   % (msg.header.frame_id, self.global_frame))
            return
        try:
            pose = rigid_from_pose(msg.pose.pose)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, "obu: bad global_odom pose: %s" % exc)
            return
        t = msg.twist.twist
        v_global = pose.rotate([t.linear.x, t.linear.y, t.linear.z])[:2]
        cov = np.asarray(msg.pose.covariance).reshape(6, 6)[:2, :2]
        with self._lock:
            self._ego = (msg.header.stamp.to_sec(), pose.translation[:2].copy(), pose.yaw,
                         v_global, cov)

    def _on_radar(self, msg):
        t = lookup_rigid(self.tf_buffer, self.global_frame, msg.header.frame_id, msg.header.stamp,
                         self.tf_timeout, "obu", "radar cycle")
        if t is None:
            return
        objs = [radar_to_v2x(d, t) for d in radar_msg_to_detections(msg)]
        objs = [o for o in objs if o.existence_confidence >= self.min_existence]
        self.builder.update_radar(msg.header.stamp.to_sec(), objs)
        self._on_new_data()

    def _on_camera(self, msg):
        if msg.header.frame_id != self.global_frame:
            rospy.logwarn_throttle(5.0, "obu: camera/objects in %r, expected %r: ignored (set the"
                                   " camera node's ~target_frame)" % (msg.header.frame_id,
                                                                      self.global_frame))
            return
        olist = object_list_from_msg(msg)
        self.builder.update_camera(msg.header.stamp.to_sec(), olist.objects)
        self._on_new_data()

    def _on_tracks(self, msg):
        tracks, bad = [], []
        for tr in lidar_tracks_from_msg(msg, self.lidar_include_coasting):
            problem = lidar_track_problem(tr)
            if problem is None:
                tracks.append(tr)
            else:
                bad.append("track %d: %s" % (tr.track_id, problem))
        if bad:
            rospy.logwarn_throttle(5.0, "obu: %d lidar track(s) dropped: %s"
                                   % (len(bad), "; ".join(bad)))
        t = lookup_rigid(self.tf_buffer, self.global_frame, msg.header.frame_id, msg.header.stamp,
                         self.tf_timeout, "obu", "lidar tracks")
        if t is None:
            return
        self.builder.update_lidar(msg.header.stamp.to_sec(),
                                  [lidar_to_v2x(tr, t, self.lidar_bias_std) for tr in tracks])
        self._on_new_data()

    def _on_new_data(self):
        if self.check_on_new_data:
            self._check()

    def _on_timer(self, event):
        self._check()

    def _check(self):
        with self._send_lock:
            now = rospy.get_time()
            with self._lock:
                ego = self._ego
            if ego is None or abs(now - ego[0]) > self.ego_timeout:
                rospy.logwarn_throttle(5.0, "obu: no global_odom within %.1f s: nothing sent"
                                       % self.ego_timeout)
                return
            stamp, pos, yaw, vel, cov = ego
            if self.extrapolate:
                # GPS arrives at 1..20 Hz, the rules are checked at 1 / check_period_s.
                pos = pos + vel * max(0.0, now - stamp)
            olist = self.builder.build(now, EgoState(pos, yaw, vel, cov))
            olist.station_type = StationType.PASSENGER_CAR
            stamps = {o.object_id: o.stamp_s for o in olist.objects}
            peds = {i: stamps[i] for i in pedestrian_ids(olist, self.vru_max_size_m)}
            decision = self.policy.step(now, pos, vel, peds)
            if not decision.send:
                return
            msg = object_list_to_msg(olist)
            self.pub.publish(msg)
            rospy.logdebug("obu: sent %d objects (%s)", len(olist.objects),
                           ",".join(decision.reasons))


def main():
    run_node("obu", ObuNode)

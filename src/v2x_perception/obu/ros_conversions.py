"""ROS message <-> OBU core conversions (needs the generated messages; no node state)."""

import dataclasses
import math
from typing import List

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Transform, TransformStamped

from v2x_perception.msg import RadarObject, RadarObjectArray
from v2x_perception.obu.ars408 import (EgoMotion, MountPose, ObjClass, RadarCycle,
                                       ground_velocity)
from v2x_perception.obu.geodesy import RigidTransform
from v2x_perception.obu.object_list_builder import RadarDetection


TF_ERRORS = (tf2_ros.LookupException, tf2_ros.ConnectivityException,
             tf2_ros.ExtrapolationException)


def lookup_rigid(tf_buffer, target, source, stamp, timeout_s, who, dropped):
    """``target <- source`` at ``stamp`` as a :class:`RigidTransform`, waiting up to ``timeout_s``.

    Returns None (and warns, throttled, that ``dropped`` is dropped) if no transform arrives;
    None without a warning at shutdown.
    """
    try:
        tf = tf_buffer.lookup_transform(target, source, stamp, rospy.Duration(timeout_s))
    except rospy.ROSInterruptException:
        return None
    except TF_ERRORS as exc:
        rospy.logwarn_throttle(5.0, "%s: no tf %s -> %s at %.3f: %s dropped (%s)"
                               % (who, source, target, stamp.to_sec(), dropped, exc))
        return None
    return rigid_from_transform(tf.transform)


def rigid_from_transform(t: Transform) -> RigidTransform:
    return RigidTransform.from_quaternion(
        (t.translation.x, t.translation.y, t.translation.z),
        (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))


def rigid_from_pose(pose) -> RigidTransform:
    """geometry_msgs/Pose -> RigidTransform (the pose's frame <- body)."""
    return RigidTransform.from_quaternion(
        (pose.position.x, pose.position.y, pose.position.z),
        (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))


#: Rotation from a camera body frame (x forward, y left, z up) to its optical frame (x right,
#: y down, z forward), REP-103's "_optical" convention.
BODY_TO_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def mount_transform(xyz_m, rpy_deg, optical: bool = False) -> RigidTransform:
    """A sensor mount ``T_base_sensor`` from position [m] and roll/pitch/yaw [deg] (body axes);
    ``optical`` appends the body -> optical rotation."""
    from scipy.spatial.transform import Rotation
    xyz = np.asarray(xyz_m, dtype=float).reshape(3)
    rpy = np.radians(np.asarray(rpy_deg, dtype=float).reshape(3))
    rot = Rotation.from_euler("xyz", rpy).as_matrix()
    if optical:
        rot = rot @ BODY_TO_OPTICAL
    return RigidTransform(rot, xyz)


@dataclasses.dataclass
class MountParams:
    """A sensor node's mount parameters: with ``publish_mount_tf`` it publishes the static
    ``base_frame -> sensor`` transform of ``mount_xyz_m`` [m] and ``mount_rpy_deg`` [deg]."""

    publish_mount_tf: bool = False
    base_frame: str = "base_link"
    mount_xyz_m: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    mount_rpy_deg: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def __post_init__(self):
        for name in ("mount_xyz_m", "mount_rpy_deg"):
            values = getattr(self, name)
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise ValueError("~%s must be 3 finite numbers, got %r" % (name, values))
        if not self.base_frame:
            raise ValueError("~base_frame must not be empty")

    def mount(self, optical: bool = False) -> RigidTransform:
        """The mount (:func:`mount_transform`)."""
        return mount_transform(self.mount_xyz_m, self.mount_rpy_deg, optical)


def transform_stamped(rigid: RigidTransform, parent: str, child: str, stamp) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(v) for v in rigid.translation)
    q = rigid.quaternion
    (msg.transform.rotation.x, msg.transform.rotation.y, msg.transform.rotation.z,
     msg.transform.rotation.w) = (float(v) for v in q)
    return msg


def set_pose(pose, rigid: RigidTransform) -> None:
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in rigid.translation)
    q = rigid.quaternion
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (
        float(v) for v in q)


#: RadarReturn covariance sentinel: a diagonal element [0] (x) or [4] (y) of -1 = that axis's rms
#: is unknown (no 0x60C frame: both axes) or invalid (the radar's rms raw 31).
UNKNOWN_VARIANCE = -1.0


def _cov3(cov2) -> list:
    """2x2 radar-frame covariance (NaN on unknown axes, or None) -> the 3x3 row-major message
    field, -1 on each unknown axis' diagonal element and 0 in its row and column."""
    c = np.zeros((3, 3))
    if cov2 is None:
        cov2 = np.full((2, 2), np.nan)
    c[:2, :2] = cov2
    for k in (0, 1):
        if not math.isfinite(c[k, k]):
            c[k, :2] = 0.0
            c[:2, k] = 0.0
            c[k, k] = UNKNOWN_VARIANCE
    c[~np.isfinite(c)] = 0.0
    return c.ravel().tolist()


def _cov2_from_msg(values) -> np.ndarray:
    """The message's 3x3 covariance -> 2x2 with NaN on the axes marked -1 (unknown)."""
    c = np.asarray(values, dtype=float).reshape(3, 3)[:2, :2].copy()
    for k in (0, 1):
        if c[k, k] < 0:
            c[k, :] = np.nan
            c[:, k] = np.nan
    return c


def radar_cycle_to_msg(cycle: RadarCycle, frame_id: str, stamp, ego: EgoMotion = None,
                       mount: MountPose = None) -> RadarObjectArray:
    """A decoded cycle as a RadarObjectArray; ground velocity filled when ego and mount known."""
    msg = RadarObjectArray()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.meas_counter = cycle.meas_counter
    msg.announced_objects = cycle.n_objects
    msg.complete = cycle.complete
    msg.lost_cycles = cycle.lost_cycles
    for obj in cycle.objects:
        m = RadarObject()
        g, q, e = obj.general, obj.quality, obj.extended
        m.id = obj.obj_id
        m.dynamic_property = int(g.dyn_prop)
        ret = m.radar_return
        ret.position.x, ret.position.y = g.dist_long_m, g.dist_lat_m
        ret.doppler_velocity = obj.doppler_velocity_mps
        ret.relative_velocity.x, ret.relative_velocity.y = g.vrel_long_mps, g.vrel_lat_mps
        if ego is not None and mount is not None:
            vx, vy = ground_velocity(obj.position, obj.relative_velocity, ego, mount)
            ret.ground_velocity.x, ret.ground_velocity.y = float(vx), float(vy)
            ret.velocity_compensated = True
        ret.rcs = g.rcs_dbsm
        m.has_quality = q is not None
        m.has_extended = e is not None
        ret.position_covariance = _cov3(obj.position_covariance() if q else None)
        ret.velocity_covariance = _cov3(obj.velocity_covariance() if q else None)
        if q is not None:
            m.measurement_state = int(q.meas_state)
            # Raw 0 "invalid" -> -1 (as "no 0x60C frame", told apart by has_quality); raw 1..7 ->
            # 0, 0.25, ... 0.999: the raw class is recoverable (existence_class_raw).
            m.existence_probability = (q.prob_of_exist if math.isfinite(q.prob_of_exist)
                                       else -1.0)
            m.orientation_std = (math.radians(q.orientation_rms_deg)
                                 if math.isfinite(q.orientation_rms_deg) else -1.0)
        else:
            m.measurement_state = RadarObject.MEAS_UNKNOWN
            m.existence_probability = -1.0
            m.orientation_std = -1.0
        if e is not None:
            m.object_class = int(e.obj_class)
            m.orientation = math.radians(e.orientation_deg)
            m.relative_acceleration.x, m.relative_acceleration.y = e.arel_long_mps2, e.arel_lat_mps2
            m.dimensions.length, m.dimensions.width = e.length_m, e.width_m
        else:
            m.object_class = RadarObject.CLASS_POINT
        m.sensor_range.range = obj.range_m
        m.sensor_range.azimuth = obj.azimuth_rad
        msg.objects.append(m)
    return msg


#: existence_probability (lower bound of the class) -> Obj_ProbOfExist raw 1..7.
_EXISTENCE_CLASSES = {0.0: 1, 0.25: 2, 0.5: 3, 0.75: 4, 0.9: 5, 0.99: 6, 0.999: 7}


def existence_class_raw(m: RadarObject):
    """Obj_ProbOfExist raw class 0..7 of a published RadarObject, None without a 0x60C frame
    (0 = "invalid", published as existence_probability -1 with has_quality true)."""
    if not m.has_quality:
        return None
    if m.existence_probability < 0:
        return 0
    p = float(m.existence_probability)
    return min(_EXISTENCE_CLASSES.items(), key=lambda kv: abs(kv[0] - p))[1]


def radar_msg_to_detections(msg: RadarObjectArray, default_position_std_m: float = None,
                            default_velocity_std_mps: float = None):
    """RadarObjectArray -> :class:`RadarDetection` list (radar frame).

    Unknown stays unknown: a covariance axis marked -1 becomes NaN, an invalid existence (-1 with
    a 0x60C frame) NaN; :func:`radar_to_v2x` decides what the V2X list makes of them. Without a
    0x60C frame (the radar not configured to send it) the existence is a neutral 0.5.
    ``default_*_std`` (None: keep NaN) fill unknown axes, for callers that want a fixed value.
    """
    stamp = msg.header.stamp.to_sec()
    out = []
    for m in msg.objects:
        r = m.radar_return
        pc = _cov2_from_msg(r.position_covariance)
        vc = _cov2_from_msg(r.velocity_covariance)
        for cov, std in ((pc, default_position_std_m), (vc, default_velocity_std_mps)):
            if std is not None:
                for k in (0, 1):
                    if math.isnan(cov[k, k]):
                        cov[k, :], cov[:, k] = 0.0, 0.0
                        cov[k, k] = std * std
        vel = (r.ground_velocity.x, r.ground_velocity.y) if r.velocity_compensated else None
        cls = ObjClass(m.object_class) if m.object_class in ObjClass._value2member_map_ \
            else ObjClass.POINT
        if m.existence_probability >= 0:
            existence = float(m.existence_probability)
        else:
            existence = math.nan if m.has_quality else 0.5
        out.append(RadarDetection(m.id, stamp, (r.position.x, r.position.y, r.position.z), pc,
                                  vel, vc, cls, existence, m.orientation,
                                  (m.dimensions.length, m.dimensions.width, m.dimensions.height)))
    return out


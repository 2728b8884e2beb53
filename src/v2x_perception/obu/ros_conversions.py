"""ROS message <-> OBU core conversions (needs the generated messages; no node state)."""

import math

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


def _cov3(cov2) -> list:
    if cov2 is None:
        return [-1.0] + [0.0] * 8
    c = np.zeros((3, 3))
    c[:2, :2] = cov2
    return c.ravel().tolist()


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
            m.existence_probability = q.prob_of_exist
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


def radar_msg_to_detections(msg: RadarObjectArray, default_position_std_m: float = 1.0,
                            default_velocity_std_mps: float = 1.0):
    """RadarObjectArray -> :class:`RadarDetection` list (radar frame)."""
    stamp = msg.header.stamp.to_sec()
    out = []
    for m in msg.objects:
        r = m.radar_return
        pc = np.asarray(r.position_covariance).reshape(3, 3)[:2, :2]
        if pc[0, 0] < 0:
            pc = np.eye(2) * default_position_std_m ** 2
        vc = np.asarray(r.velocity_covariance).reshape(3, 3)[:2, :2]
        if vc[0, 0] < 0:
            vc = np.eye(2) * default_velocity_std_mps ** 2
        vel = (r.ground_velocity.x, r.ground_velocity.y) if r.velocity_compensated else None
        cls = ObjClass(m.object_class) if m.object_class in ObjClass._value2member_map_ \
            else ObjClass.POINT
        existence = m.existence_probability if m.existence_probability >= 0 else 0.5
        out.append(RadarDetection(m.id, stamp, (r.position.x, r.position.y, r.position.z), pc,
                                  vel, vc, cls, existence, m.orientation,
                                  (m.dimensions.length, m.dimensions.width, m.dimensions.height)))
    return out


def stamp_to_sec(stamp) -> float:
    return stamp.to_sec() if isinstance(stamp, (rospy.Time, rospy.Duration)) else float(stamp)

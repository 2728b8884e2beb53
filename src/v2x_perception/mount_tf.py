"""mount_tf_publisher: one static transform from parameters (Debian's ROS 1 has no
tf2_ros static_transform_publisher executable).

Parameters: ``~parent_frame`` (base_link), ``~child_frame`` (laser), ``~xyz_m`` ([x, y, z], m),
``~rpy_deg`` ([roll, pitch, yaw], deg; rotation Rz(yaw) Ry(pitch) Rx(roll)). Published: latched
``/tf_static``.
"""

import math

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped

from v2x_perception.carla_bridge.conversions import quaternion_from_rpy
from v2x_perception.node_runner import run_node


def _triple(name, default):
    value = rospy.get_param(name, default)
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError("%s must be a list of 3 numbers, got %r" % (name, value))
    if len(out) != 3 or not all(math.isfinite(v) for v in out):
        raise ValueError("%s must be a list of 3 finite numbers, got %r" % (name, value))
    return out


class MountTfPublisher:
    def __init__(self):
        xyz = _triple("~xyz_m", [0.0, 0.0, 0.0])
        roll, pitch, yaw = (math.radians(a) for a in _triple("~rpy_deg", [0.0, 0.0, 0.0]))
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id = rospy.get_param("~parent_frame", "base_link")
        t.child_frame_id = rospy.get_param("~child_frame", "laser")
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = quaternion_from_rpy(roll, pitch, yaw)
        self.broadcaster = tf2_ros.StaticTransformBroadcaster()
        self.broadcaster.sendTransform(t)


def main():
    run_node("mount_tf_publisher", MountTfPublisher)

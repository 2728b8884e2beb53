"""Conversions between :mod:`v2x_perception.v2x.objects` and the generated ROS messages.

The only module of the V2X object model that touches ROS message classes; imported lazily so
the pure model stays testable without a built workspace.
"""

import numpy as np

from v2x_perception.v2x.objects import (EgoState, ObjectClass, ObjectList, Sensor, StationType,
                                        V2XObject, quaternion_to_yaw, yaw_to_quaternion)


def _cov6(cov2: np.ndarray, z_var: float = 0.0, yaw_var: float = 0.0):
    cov = np.zeros((6, 6))
    cov[:2, :2] = cov2
    cov[2, 2] = z_var
    cov[5, 5] = yaw_var
    return cov.ravel().tolist()


def object_to_msg(obj: V2XObject):
    import rospy
    from v2x_perception.msg import V2XObject as V2XObjectMsg

    msg = V2XObjectMsg()
    msg.object_id = int(obj.object_id)
    msg.measurement_time = rospy.Time.from_sec(max(obj.stamp_s, 0.0))
    msg.classification = int(obj.classification)
    msg.classification_confidence = float(obj.classification_confidence)
    msg.pose.pose.position.x, msg.pose.pose.position.y = (float(v) for v in obj.position)
    msg.pose.pose.position.z = float(obj.z)
    q = yaw_to_quaternion(obj.yaw)
    (msg.pose.pose.orientation.x, msg.pose.pose.orientation.y, msg.pose.pose.orientation.z,
     msg.pose.pose.orientation.w) = q
    msg.pose.covariance = _cov6(obj.position_cov)
    msg.velocity.twist.linear.x, msg.velocity.twist.linear.y = (float(v) for v in obj.velocity)
    msg.velocity.covariance = _cov6(obj.velocity_cov)
    msg.dimensions.x, msg.dimensions.y, msg.dimensions.z = (float(v) for v in obj.dimensions)
    msg.source_sensors = int(obj.source_sensors)
    msg.existence_confidence = float(obj.existence_confidence)
    msg.source_ids = list(obj.source_ids)
    return msg


def object_from_msg(msg) -> V2XObject:
    pose_cov = np.asarray(msg.pose.covariance).reshape(6, 6)
    vel_cov = np.asarray(msg.velocity.covariance).reshape(6, 6)
    o = msg.pose.pose.orientation
    return V2XObject(
        object_id=msg.object_id,
        stamp_s=msg.measurement_time.to_sec(),
        classification=ObjectClass(msg.classification),
        classification_confidence=msg.classification_confidence,
        position=(msg.pose.pose.position.x, msg.pose.pose.position.y),
        position_cov=pose_cov[:2, :2],
        z=msg.pose.pose.position.z,
        velocity=(msg.velocity.twist.linear.x, msg.velocity.twist.linear.y),
        velocity_cov=vel_cov[:2, :2],
        yaw=quaternion_to_yaw(o.x, o.y, o.z, o.w),
        dimensions=(msg.dimensions.x, msg.dimensions.y, msg.dimensions.z),
        source_sensors=Sensor(msg.source_sensors),
        existence_confidence=msg.existence_confidence,
        source_ids=list(msg.source_ids),
    )


def object_list_to_msg(olist: ObjectList):
    import rospy
    from v2x_perception.msg import V2XObjectList as V2XObjectListMsg

    msg = V2XObjectListMsg()
    msg.header.stamp = rospy.Time.from_sec(max(olist.stamp_s, 0.0))
    msg.header.frame_id = olist.frame_id
    msg.station_id = int(olist.station_id)
    msg.station_type = int(olist.station_type)
    msg.ego_pose.pose.position.x, msg.ego_pose.pose.position.y = (float(v) for v in olist.ego.position)
    q = yaw_to_quaternion(olist.ego.yaw)
    (msg.ego_pose.pose.orientation.x, msg.ego_pose.pose.orientation.y,
     msg.ego_pose.pose.orientation.z, msg.ego_pose.pose.orientation.w) = q
    msg.ego_pose.covariance = _cov6(olist.ego.position_cov)
    msg.ego_velocity.twist.linear.x, msg.ego_velocity.twist.linear.y = (
        float(v) for v in olist.ego.velocity)
    msg.objects = [object_to_msg(o) for o in olist.objects]
    return msg


def object_list_from_msg(msg) -> ObjectList:
    o = msg.ego_pose.pose.orientation
    ego = EgoState(
        position=(msg.ego_pose.pose.position.x, msg.ego_pose.pose.position.y),
        yaw=quaternion_to_yaw(o.x, o.y, o.z, o.w),
        velocity=(msg.ego_velocity.twist.linear.x, msg.ego_velocity.twist.linear.y),
        position_cov=np.asarray(msg.ego_pose.covariance).reshape(6, 6)[:2, :2],
    )
    return ObjectList(
        station_id=msg.station_id,
        stamp_s=msg.header.stamp.to_sec(),
        frame_id=msg.header.frame_id,
        station_type=StationType(msg.station_type) if msg.station_type in
        StationType._value2member_map_ else StationType.UNKNOWN,
        ego=ego,
        objects=[object_from_msg(m) for m in msg.objects],
    )

"""Conversions between :mod:`v2x_perception.v2x.objects` (and :class:`~.batch.ObjectBatch`)
and the generated ROS messages, and ROS time as arrays.

The only module of the V2X object model that touches ROS message classes; imported lazily so
the pure model stays testable without a built workspace. The ``*_from_msg`` functions only read
a message's fields (any object with them will do).
"""

from typing import Optional

import numpy as np

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.v2x.objects import (EgoState, ObjectClass, ObjectList, Sensor, StationType,
                                        V2XObject, quaternion_to_yaw, yaw_to_quaternion)

_MAX_U32 = 2 ** 32
_MAX_CLASS = max(int(c) for c in ObjectClass)  # classes are 0 .. _MAX_CLASS


def time_from_sec(t) -> (np.ndarray, np.ndarray):
    """(secs, nsecs) of float seconds as ``rospy.Time.from_sec(max(t, 0))`` gives them."""
    t = np.maximum(np.asarray(t, dtype=float), 0.0)
    if not np.all(np.isfinite(t)) or np.any(t >= _MAX_U32):
        raise ValueError('time stamps must be finite and below 2^32 s')
    secs = np.trunc(t)
    nsecs = np.trunc((t - secs) * 1000000000).astype(np.int64)
    secs = secs.astype(np.int64) + nsecs // 1000000000  # genpy's canonical form
    return secs, nsecs % 1000000000


def time_to_sec(secs, nsecs) -> np.ndarray:
    """``Time(secs, nsecs).to_sec()`` (canonicalised as genpy does), vectorised."""
    secs = np.asarray(secs, dtype=np.int64)
    nsecs = np.asarray(nsecs, dtype=np.int64)
    over = nsecs // 1000000000
    return (secs + over).astype(float) + (nsecs - over * 1000000000).astype(float) / 1e9


def checked_uint(values, bits: int, name: str) -> np.ndarray:
    """``values`` as int64, checked to fit a ``uint<bits>`` message field.

    :raises ValueError: if one does not (genpy could not serialise it either).
    """
    values = np.asarray(values, dtype=np.int64)
    if len(values) and (values.min() < 0 or values.max() >= 2 ** bits):
        raise ValueError('%s out of range for uint%d' % (name, bits))
    return values


def new_object_records(dtype: np.dtype, batch: ObjectBatch, count_field: str,
                       counts=None) -> np.ndarray:
    """N zeroed records of ``dtype`` (the fixed part of a V2XObject or V2XCompactObject) with
    the fields both hold alike filled from ``batch``: ``object_id``, ``secs`` / ``nsecs``
    (measurement time), ``cls``, ``cls_conf``, ``sensors``, ``existence``, and ``count_field``
    (the number of source ids) from ``counts`` if given.

    :raises ValueError: on values the messages cannot hold (ids out of range, ...).
    """
    rec = np.zeros(len(batch), dtype=dtype)
    rec['object_id'] = checked_uint(batch.object_id, 32, 'object_id')
    rec['secs'], rec['nsecs'] = time_from_sec(batch.stamp)
    rec['cls'] = checked_uint(batch.cls, 8, 'classification')
    rec['cls_conf'] = batch.cls_conf
    rec['sensors'] = checked_uint(batch.sensors, 8, 'source_sensors')
    rec['existence'] = batch.existence
    if counts is not None:
        rec[count_field] = counts
    return rec


def station_type(value: int) -> StationType:
    """A list's ``station_type``; types this model does not know are UNKNOWN."""
    return StationType(value) if value in StationType._value2member_map_ else StationType.UNKNOWN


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


def ego_from_msg(msg) -> EgoState:
    """The ego state of a V2XObjectList."""
    o = msg.ego_pose.pose.orientation
    return EgoState(
        position=(msg.ego_pose.pose.position.x, msg.ego_pose.pose.position.y),
        yaw=quaternion_to_yaw(o.x, o.y, o.z, o.w),
        velocity=(msg.ego_velocity.twist.linear.x, msg.ego_velocity.twist.linear.y),
        position_cov=np.asarray(msg.ego_pose.covariance).reshape(6, 6)[:2, :2],
    )


def object_list_from_msg(msg) -> ObjectList:
    return ObjectList(
        station_id=msg.station_id,
        stamp_s=msg.header.stamp.to_sec(),
        frame_id=msg.header.frame_id,
        station_type=station_type(msg.station_type),
        ego=ego_from_msg(msg),
        objects=[object_from_msg(m) for m in msg.objects],
    )


def _object_fields(o):
    """The fields of one V2XObject that :func:`batch_from_msg` reads: (ints, floats)."""
    t, p, v, d = o.measurement_time, o.pose, o.velocity, o.dimensions
    pc, vc, q = p.covariance, v.covariance, p.pose.orientation
    return ((o.object_id, t.secs, t.nsecs, o.classification, o.source_sensors),
            (o.classification_confidence, o.existence_confidence, p.pose.position.x,
             p.pose.position.y, p.pose.position.z, pc[0], pc[1], pc[6], pc[7],
             v.twist.linear.x, v.twist.linear.y, vc[0], vc[1], vc[6], vc[7], d.x, d.y, d.z,
             quaternion_to_yaw(q.x, q.y, q.z, q.w)))


def batch_from_msg(msg, station: Optional[int] = None) -> ObjectBatch:
    """The objects of a V2XObjectList as one batch (``station`` fills its station column;
    default: the list's ``station_id``): the values ``ObjectBatch.from_objects`` of
    :func:`object_list_from_msg` gives (of a message as genpy deserialises it: the float32
    confidences rounded to float32; measurement times canonicalised as :func:`time_to_sec`),
    without a ``V2XObject`` per object.

    :raises ValueError: on unknown object classes (as :func:`object_list_from_msg`).
    """
    n = len(msg.objects)
    fields = [_object_fields(o) for o in msg.objects]
    ints = np.array([f[0] for f in fields], dtype=np.int64).reshape(n, 5)
    floats = np.array([f[1] for f in fields], dtype=float).reshape(n, 19)
    cls = ints[:, 3]
    if n and (cls.min() < 0 or cls.max() > _MAX_CLASS):
        raise ValueError('unknown object class %d' % (cls.min() if cls.min() < 0 else cls.max()))
    conf = floats[:, :2].astype(np.float32).astype(float)  # float32 fields
    ids = [list(o.source_ids) for o in msg.objects]
    return ObjectBatch(
        station=np.full(n, msg.station_id if station is None else station, dtype=np.int64),
        object_id=ints[:, 0].copy(), stamp=time_to_sec(ints[:, 1], ints[:, 2]), cls=cls.copy(),
        cls_conf=conf[:, 0].copy(), pos=floats[:, 2:4].copy(),
        pos_cov=floats[:, 5:9].reshape(n, 2, 2).copy(), vel=floats[:, 9:11].copy(),
        vel_cov=floats[:, 11:15].reshape(n, 2, 2).copy(), yaw=floats[:, 18].copy(),
        z=floats[:, 4].copy(), dims=floats[:, 15:18].copy(), sensors=ints[:, 4].copy(),
        existence=conf[:, 1].copy(), source_ids=ids if any(ids) else None)

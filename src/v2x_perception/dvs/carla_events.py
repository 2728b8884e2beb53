"""Carla's DVS event layouts (Carla 0.9.10 - 0.9.15, ``sensor.camera.dvs``).

* Raw: ``carla.DVSEventArray.raw_data`` is an array of packed 13-byte ``DVSEvent`` structs
  (``#pragma pack(1)``): ``uint16 x, uint16 y, int64 t, bool pol``; t in nanoseconds of
  simulation time, pol true for a brightness rise.
* ROS: carla_ros_bridge publishes them as sensor_msgs/PointCloud2 with the fields
  ``x`` (UINT16, offset 0), ``y`` (UINT16, 2), ``t`` (FLOAT64, 4; the nanosecond count as a
  double), ``pol`` (INT8, 12), point_step 13. :func:`events_from_pointcloud2` reads that and
  any other layout with those four field names (e.g. t as a float in seconds, with
  ``t_scale_s`` = 1).
"""

import numpy as np

from v2x_perception.dvs.event_model import Events
from v2x_perception.pointcloud_fields import PointCloudFormatError, structured_from_pointcloud2

#: carla::sensor::data::DVSEvent, packed
CARLA_DVS_EVENT_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("pol", "?")])
#: the ROS bridge's PointCloud2 point (t as FLOAT64, pol as INT8), packed, 13 bytes
CARLA_DVS_POINT_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<f8"), ("pol", "i1")])
NS = 1e-9


def events_from_carla_raw(raw_data) -> Events:
    """``DVSEventArray.raw_data`` (bytes-like) -> Events (t in s)."""
    buf = memoryview(raw_data).cast("B")
    if len(buf) % CARLA_DVS_EVENT_DTYPE.itemsize:
        raise ValueError("DVS buffer of %d bytes is not a whole number of %d-byte events"
                         % (len(buf), CARLA_DVS_EVENT_DTYPE.itemsize))
    ev = np.frombuffer(buf, dtype=CARLA_DVS_EVENT_DTYPE)
    return Events(x=ev["x"].astype(np.uint16), y=ev["y"].astype(np.uint16),
                  t_s=ev["t"].astype(np.float64) * NS, polarity=ev["pol"].astype(bool))


def carla_point_array(events: Events) -> np.ndarray:
    """Events -> the ROS bridge's packed point array (t back in ns, pol 0/1)."""
    out = np.empty(len(events), CARLA_DVS_POINT_DTYPE)
    out["x"], out["y"] = events.x, events.y
    out["t"] = np.round(events.t_s / NS)
    out["pol"] = events.polarity.astype(np.int8)
    return out


def events_from_pointcloud2(msg, t_scale_s: float = NS) -> Events:
    """A PointCloud2 with fields x, y, t, pol -> Events; ``t_scale_s`` converts t to seconds
    (Carla: nanoseconds, 1e-9). Negative or fractional pixel coordinates are rejected."""
    pts = structured_from_pointcloud2(msg, required=("x", "y", "t", "pol"))
    x, y = pts["x"], pts["y"]
    if x.size and (np.min(x) < 0 or np.min(y) < 0 or np.any(x != np.floor(x))
                   or np.any(y != np.floor(y))):
        raise PointCloudFormatError("event pixel coordinates must be non-negative integers")
    return Events(x=x.astype(np.uint16), y=y.astype(np.uint16),
                  t_s=pts["t"].astype(np.float64) * t_scale_s, polarity=pts["pol"] > 0)

"""Helpers for the package's rostests (and any test that drives ``scenario_node``).

* :class:`MessageCollector` -- subscribe, then wait (wall clock, generous timeout) for a
  condition on the received messages, e.g. "a message stamped at or after t has arrived". No
  fixed sleeps: waits return as soon as the condition holds.
* :func:`grid_geometry_from_map_metadata` / :func:`rasterise_ground_truth` -- rasterise a
  ``GroundTruth`` message on the grid under test (``nav_msgs/MapMetaData``-like geometry).
* :func:`occupancy_to_bool`, :func:`compare_grids` -- per-cell hit/miss/false-alarm counts and IoU.
* :func:`laser_pose_in_map`, :func:`scan_points_in_map` -- lidar hits in the map frame via tf.
* :func:`point_cloud2_message` -- a ``sensor_msgs/PointCloud2`` of float32 x, y, z points (the
  3D lidar's or the depth camera's, :mod:`v2x_perception.sim.lidar3d`) for the cloud nodelets.

rospy is imported lazily (only by the functions that need a node), so the pure helpers can be
used from plain unit tests.
"""

import threading
import time

import numpy as np

from v2x_perception.sim.geometry import Pose2D
from v2x_perception.v2x.objects import quaternion_to_yaw
from v2x_perception.sim.lidar import scan_to_points
from v2x_perception.sim.raster import (GridComparison, GridGeometry, compare_grids,
                                       rasterise_circles, rasterise_ellipses, rasterise_world)

__all__ = ["MessageCollector", "stamp_seconds", "grid_geometry_from_map_metadata",
           "rasterise_ground_truth", "occupancy_to_bool", "compare_grids", "GridComparison",
           "laser_pose_in_map", "scan_points_in_map", "ground_truth_primitives",
           "point_cloud2_message"]

#: Default wall-clock timeout of the waits [s]; generous because CI machines are slow.
DEFAULT_TIMEOUT_S = 60.0


def stamp_seconds(msg):
    """``msg.header.stamp`` in seconds."""
    return msg.header.stamp.to_sec()


class MessageCollector:
    """Stores every message received on a topic and lets a test wait for conditions on them.

    :param topic: topic name.
    :param msg_type: message class.
    :param queue_size: subscriber queue (large, so that a fast simulator loses nothing).
    """

    def __init__(self, topic, msg_type, queue_size=1000):
        import rospy
        self.topic = topic
        self.messages = []
        self._condition = threading.Condition()
        self._subscriber = rospy.Subscriber(topic, msg_type, self._callback,
                                            queue_size=queue_size)

    def _callback(self, msg):
        with self._condition:
            self.messages.append(msg)
            self._condition.notify_all()

    def snapshot(self):
        """Copy of the messages received so far."""
        with self._condition:
            return list(self.messages)

    def wait_for(self, predicate, timeout_s=DEFAULT_TIMEOUT_S):
        """Wait until ``predicate(messages)`` is true (wall clock).

        :return: True if it became true, False on timeout or shutdown.
        """
        import rospy
        deadline = time.monotonic() + timeout_s
        with self._condition:
            while not predicate(self.messages):
                remaining = deadline - time.monotonic()
                if remaining <= 0.0 or rospy.is_shutdown():
                    return False
                self._condition.wait(min(remaining, 0.5))
            return True

    def wait_for_count(self, count, timeout_s=DEFAULT_TIMEOUT_S):
        """Wait until at least ``count`` messages have arrived."""
        return self.wait_for(lambda msgs: len(msgs) >= count, timeout_s)

    def collect_window(self, start_s, end_s, timeout_s=DEFAULT_TIMEOUT_S):
        """Messages stamped in ``[start_s, end_s]`` (sim time).

        Returns once a message stamped ``>= end_s`` has arrived.

        :raise AssertionError: if no message reaches ``end_s`` within ``timeout_s`` (wall).
        """
        reached = self.wait_for(
            lambda msgs: bool(msgs) and stamp_seconds(msgs[-1]) >= end_s, timeout_s)
        msgs = self.snapshot()
        if not reached:
            last = stamp_seconds(msgs[-1]) if msgs else None
            raise AssertionError("%s: no message stamped >= %.3f s within %.0f s wall (%d "
                                 "received, last stamp %s)" % (self.topic, end_s, timeout_s,
                                                               len(msgs), last))
        return [m for m in msgs if start_s <= stamp_seconds(m) <= end_s]

    def unregister(self):
        self._subscriber.unregister()


# --- grids ----------------------------------------------------------------------------------

def grid_geometry_from_map_metadata(info):
    """:class:`~v2x_perception.sim.raster.GridGeometry` of a ``nav_msgs/MapMetaData`` (or alike).

    Any object with ``resolution``, ``width``, ``height`` and ``origin.position.{x,y}``,
    ``origin.orientation.{x,y,z,w}`` works; a ``GridGeometry`` is returned unchanged.
    """
    if isinstance(info, GridGeometry):
        return info
    q = info.origin.orientation
    return GridGeometry(float(info.resolution), int(info.width), int(info.height),
                        float(info.origin.position.x), float(info.origin.position.y),
                        quaternion_to_yaw(q.x, q.y, q.z, q.w))


def ground_truth_primitives(gt_msg):
    """``(circles (K, 3), ellipses (E, 5))`` of a ``GroundTruth`` message (map frame)."""
    circles, ellipses = [], []
    for p in gt_msg.pedestrians:
        if p.shape == 0:                      # PedestrianState.SHAPE_CIRCLE
            circles.append((p.position.x, p.position.y, p.radius))
        else:
            ellipses.append((p.position.x, p.position.y, p.semi_axis_x, p.semi_axis_y, p.yaw))
    return (np.array(circles, dtype=float).reshape(-1, 3),
            np.array(ellipses, dtype=float).reshape(-1, 5))


def rasterise_ground_truth(gt_msg, map_metadata, world=None, moving_only=False):
    """Boolean ``(height, width)`` grid of the cells covered by the ground-truth pedestrians.

    Cell-centre test (see :mod:`v2x_perception.sim.raster`); the grid's frame must be the
    ground truth's frame (map).

    :param gt_msg: ``v2x_perception/GroundTruth``.
    :param map_metadata: ``nav_msgs/MapMetaData`` (or a ``GridGeometry``) of the grid under test.
    :param world: optional static :class:`~v2x_perception.sim.scenario.World` to add.
    :param moving_only: only pedestrians with ``moving == True`` (for dynamic-cell tests).
    """
    geometry = grid_geometry_from_map_metadata(map_metadata)
    if moving_only:
        class _Filtered:
            pedestrians = [p for p in gt_msg.pedestrians if p.moving]
        gt_msg = _Filtered
    circles, ellipses = ground_truth_primitives(gt_msg)
    grid = rasterise_circles(geometry, circles)
    grid = rasterise_ellipses(geometry, ellipses, grid)
    if world is not None:
        grid = rasterise_world(geometry, world, grid=grid)
    return grid


def occupancy_to_bool(grid_msg, threshold=50):
    """``(height, width)`` boolean of ``nav_msgs/OccupancyGrid`` cells with value ``>= threshold``.

    Unknown cells (-1) count as free here; pass them as a ``mask`` to :func:`compare_grids` to
    exclude them instead (``np.asarray(data) >= 0``).
    """
    data = np.asarray(grid_msg.data, dtype=np.int16).reshape(grid_msg.info.height,
                                                             grid_msg.info.width)
    return data >= threshold


# --- lidar in map -----------------------------------------------------------------------------

def laser_pose_in_map(tf_buffer, scan_msg, map_frame="map", timeout_s=DEFAULT_TIMEOUT_S):
    """Planar pose of the scan's frame in ``map_frame`` at the scan's stamp, from tf2.

    Waits on the **wall** clock (polling ``can_transform_core``): tf2's own timeout waits in ROS
    time, which stands still once a simulator has finished publishing ``/clock``.

    :param tf_buffer: a ``tf2_ros.Buffer`` (filled by a ``TransformListener``).
    :raise AssertionError: if the transform is not available within ``timeout_s``.
    """
    from v2x_perception.testing.wait import wait_for
    frame, stamp = scan_msg.header.frame_id, scan_msg.header.stamp
    if not wait_for(lambda: tf_buffer.can_transform_core(map_frame, frame, stamp)[0], timeout_s):
        raise AssertionError("no transform %s -> %s at %.3f s within %.0f s wall: %s"
                             % (map_frame, frame, stamp.to_sec(), timeout_s,
                                tf_buffer.can_transform_core(map_frame, frame, stamp)[1]))
    tf = tf_buffer.lookup_transform_core(map_frame, frame, stamp)
    q = tf.transform.rotation
    return Pose2D(tf.transform.translation.x, tf.transform.translation.y,
                  quaternion_to_yaw(q.x, q.y, q.z, q.w))


def scan_points_in_map(scan_msg, laser_pose):
    """``(points (K, 2), beam_index (K,))``: valid returns of ``scan_msg`` in the map frame."""
    pts, index = scan_to_points(scan_msg.ranges, scan_msg.angle_min, scan_msg.angle_increment,
                                scan_msg.range_min, scan_msg.range_max)
    return laser_pose.apply(pts), index


def point_cloud2_message(points, stamp, frame_id):
    """A ``sensor_msgs/PointCloud2`` with float32 x, y, z (dense, little-endian)."""
    from sensor_msgs.msg import PointCloud2, PointField
    msg = PointCloud2()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height = 1
    msg.width = int(points.shape[0])
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate("xyz")]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * msg.width
    msg.is_dense = True
    msg.data = np.ascontiguousarray(points, dtype="<f4").tobytes()
    return msg

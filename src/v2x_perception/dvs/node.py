"""dvs_event_node: camera frames (or Carla's DVS event stream) -> event image and counts.

Subscribed: ``image`` (sensor_msgs/Image: mono8, mono16, bgr8, rgb8, bgra8, rgba8, 32FC1 in
[0, 1]); ``dvs/events_in`` (sensor_msgs/PointCloud2 with fields x, y, t, pol: Carla's ROS bridge
DVS stream, t in ns) if ``~subscribe_carla_events``.
Published: ``dvs/event_image`` (sensor_msgs/Image bgr8, ON blue / OFF red, the events of the
last ``~window_s``), ``dvs/event_counts`` (std_msgs/Int32MultiArray [on, off] in that window),
``dvs/events`` (sensor_msgs/PointCloud2 x, y, t, pol in Carla's layout, t in ns) if
``~publish_events``. cv_bridge is not needed (Debian 12 has no python3-cv-bridge by default):
images are converted from their raw bytes.
"""

import dataclasses
from typing import Optional

import rospy
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Int32MultiArray, MultiArrayDimension

from v2x_perception.dvs.accumulator import EventAccumulator, render_event_image
from v2x_perception.dvs.carla_events import carla_point_array, events_from_pointcloud2
from v2x_perception.dvs.event_model import EventCamera, EventCameraOptions
from v2x_perception.node_runner import config_from_params, run_node
from v2x_perception.obu import camera_model as cm
from v2x_perception.pointcloud_fields import PointCloudFormatError, pointcloud2_fields


def pointcloud2_msg(header, array):
    """A sensor_msgs/PointCloud2 (one row) holding a structured array."""
    fields, step = pointcloud2_fields(array)
    return PointCloud2(header=header, height=1, width=int(array.size),
                       fields=[PointField(name=n, offset=o, datatype=d, count=c)
                               for n, o, d, c in fields],
                       is_bigendian=False, point_step=step, row_step=step * int(array.size),
                       data=array.tobytes(), is_dense=True)


@dataclasses.dataclass
class DvsEventNodeConfig:
    """The node's private parameters (field = parameter name; README table), checked at start;
    ``negative_threshold`` None = ``contrast_threshold``."""

    contrast_threshold: float = 0.3
    negative_threshold: Optional[float] = None
    log_eps: float = 0.001
    refractory_period_s: float = 0.0
    max_events_per_pixel: int = 16
    window_s: float = 0.1
    decay_time_s: float = 0.0
    saturation_events: float = 2.0
    carla_time_scale_s: float = 1e-9
    event_width_px: int = 0
    event_height_px: int = 0
    publish_events: bool = False
    subscribe_carla_events: bool = False

    def __post_init__(self):
        self.options()
        # Checks window_s / decay_time_s as the node's accumulators will.
        EventAccumulator(1, 1, self.window_s, self.decay_time_s)
        if self.saturation_events <= 0.0 or self.carla_time_scale_s <= 0.0:
            raise ValueError("saturation_events and carla_time_scale_s must be > 0")

    def options(self) -> EventCameraOptions:
        """The event model's options (checked)."""
        negative = self.contrast_threshold if self.negative_threshold is None \
            else self.negative_threshold
        return EventCameraOptions(
            positive_threshold=self.contrast_threshold, negative_threshold=negative,
            log_eps=self.log_eps, refractory_period_s=self.refractory_period_s,
            max_events_per_pixel=self.max_events_per_pixel).validated()


class DvsEventNode:
    def __init__(self):
        cfg = config_from_params(DvsEventNodeConfig)
        opts = cfg.options()
        self.window_s = cfg.window_s
        self.decay_time_s = cfg.decay_time_s
        self.saturation = cfg.saturation_events
        self.t_scale_s = cfg.carla_time_scale_s
        self.sensor_size = (cfg.event_width_px, cfg.event_height_px)
        self.camera = EventCamera(opts)
        self.acc = None
        self.pub_image = rospy.Publisher("dvs/event_image", Image, queue_size=2)
        self.pub_counts = rospy.Publisher("dvs/event_counts", Int32MultiArray, queue_size=5)
        self.pub_events = (rospy.Publisher("dvs/events", PointCloud2, queue_size=2)
                           if cfg.publish_events else None)
        rospy.Subscriber("image", Image, self._on_image, queue_size=2, buff_size=1 << 24)
        if cfg.subscribe_carla_events:
            rospy.Subscriber("dvs/events_in", PointCloud2, self._on_events, queue_size=5,
                             buff_size=1 << 24)

    def _accumulator(self, width, height):
        if self.acc is None or (self.acc.width_px, self.acc.height_px) != (width, height):
            if self.acc is not None:
                rospy.logwarn("dvs_event_node: sensor size changed to %dx%d, restarting"
                              % (width, height))
            self.acc = EventAccumulator(width, height, self.window_s, self.decay_time_s)
        return self.acc

    def _on_image(self, msg):
        try:
            frame = cm.image_to_numpy(msg)
            if msg.encoding in ("rgb8", "rgba8"):
                frame = frame[:, :, 2::-1]
            stamp = msg.header.stamp.to_sec()
            if self.camera.shape is not None and stamp <= self.camera.last_stamp_s:
                rospy.logwarn_throttle(5.0, "dvs_event_node: image stamp %.3f not after the "
                                       "previous one: event model restarted" % stamp)
            events = self.camera.process(frame, stamp)
        except (cm.ImageFormatError, ValueError) as exc:
            rospy.logerr_throttle(5.0, "dvs_event_node: image dropped: %s" % exc)
            return
        acc = self._accumulator(msg.width, msg.height)
        acc.add(events, now_s=stamp)
        self._publish(msg.header, acc, events)

    def _on_events(self, msg):
        try:
            events = events_from_pointcloud2(msg, self.t_scale_s)
        except PointCloudFormatError as exc:
            rospy.logerr_throttle(5.0, "dvs_event_node: event cloud dropped: %s" % exc)
            return
        width, height = self.sensor_size
        if width <= 0 or height <= 0:
            if self.acc is None:
                rospy.logerr_throttle(5.0, "dvs_event_node: set ~event_width_px and "
                                      "~event_height_px for an event stream without images")
                return
            width, height = self.acc.width_px, self.acc.height_px
        acc = self._accumulator(width, height)
        acc.add(events, now_s=msg.header.stamp.to_sec())
        if acc.dropped_out_of_bounds:
            rospy.logwarn_throttle(5.0, "dvs_event_node: %d events outside the %dx%d sensor "
                                   "dropped so far" % (acc.dropped_out_of_bounds, width, height))
        self._publish(msg.header, acc, None)

    def _publish(self, header, acc, events):
        on, off = acc.counts()
        if self.pub_image.get_num_connections():
            img = render_event_image(on, off, self.saturation)
            self.pub_image.publish(Image(header=header, **cm.numpy_to_image_fields(img, "bgr8")))
        counts = Int32MultiArray(data=[int(round(on.sum())), int(round(off.sum()))])
        counts.layout.dim = [MultiArrayDimension(label="on_off", size=2, stride=2)]
        self.pub_counts.publish(counts)
        if self.pub_events is not None and events is not None:
            self.pub_events.publish(pointcloud2_msg(header, carla_point_array(events)))


def main():
    run_node("dvs_event_node", DvsEventNode)

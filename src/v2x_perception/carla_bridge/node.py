"""carla_bridge: the paper's scene on a Carla server, published to ROS 1.

Published: ``carla/lidar/points`` (sensor_msgs/PointCloud2 x, y, z, intensity float32 [m], frame
``~lidar_frame``), ``carla/dvs/events`` (sensor_msgs/PointCloud2 x, y, t, pol in carla_ros_bridge's
layout, t in ns, frame ``~dvs_frame``), ``carla/dvs/event_image`` (sensor_msgs/Image bgr8, the
events of one step, ON blue / OFF red), ``/clock`` (simulation time), tf ``~world_frame`` ->
``~ego_frame`` every step and the static mounts ``~ego_frame`` -> ``~lidar_frame`` /
``~dvs_frame`` (x forward, y left, z up; the event image is the camera's view).

Without the ``carla`` module, or without a server at ``~host``:``~port`` within ``~timeout_s``,
it prints one line saying so and exits with status 1.
"""

import dataclasses
import sys

from v2x_perception.carla_bridge.scene import CarlaUnavailable, SceneOptions, import_carla


@dataclasses.dataclass
class CarlaBridgeConfig(SceneOptions):
    """The node's private parameters (field = parameter name): the scene's options and the
    node's own, checked at start."""

    duration_s: float = 0.0             #: 0 = until shutdown [s]
    world_frame: str = "map"
    ego_frame: str = "ego"
    lidar_frame: str = "ego_lidar"
    dvs_frame: str = "ego_dvs"

    def __post_init__(self):
        self.validated()
        if not all((self.world_frame, self.ego_frame, self.lidar_frame, self.dvs_frame)):
            raise ValueError("the frame names must not be empty")


def main():
    try:
        import_carla()      # before rospy: says so even without a ROS master
    except CarlaUnavailable as exc:
        print("carla_bridge: %s" % exc, file=sys.stderr)
        raise SystemExit(1)
    import rospy
    rospy.init_node("carla_bridge")
    try:
        bridge = CarlaBridgeNode()
    except CarlaUnavailable as exc:
        rospy.logfatal("carla_bridge: %s", exc)
        raise SystemExit(1)
    except ValueError as exc:
        rospy.logfatal("carla_bridge: %s", exc)
        raise SystemExit(1)
    try:
        bridge.run()
    finally:
        bridge.close()


class CarlaBridgeNode:
    def __init__(self):
        import rospy
        import tf2_ros
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Image, PointCloud2

        from v2x_perception.carla_bridge.scene import CarlaScene
        from v2x_perception.node_runner import config_from_params

        opts = config_from_params(CarlaBridgeConfig)
        self.opts = opts
        self.scene = CarlaScene(opts)          # connects: CarlaUnavailable without a server
        rospy.loginfo("carla_bridge: connected to %s:%d, map %s", opts.host, opts.port,
                      self.scene.world.get_map().name)
        self.pub_clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.pub_lidar = rospy.Publisher("carla/lidar/points", PointCloud2, queue_size=2)
        self.pub_events = rospy.Publisher("carla/dvs/events", PointCloud2, queue_size=2)
        self.pub_event_image = rospy.Publisher("carla/dvs/event_image", Image, queue_size=2)
        self.tf = tf2_ros.TransformBroadcaster()
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        try:
            self.scene.setup()
        except BaseException:
            self.scene.close()             # nothing spawned stays behind
            raise
        self.static_tf.sendTransform([
            self._transform(opts.ego_frame, opts.lidar_frame, opts.lidar_mount_xyz_m, (0, 0, 0),
                            rospy.Time(0)),
            self._transform(opts.ego_frame, opts.dvs_frame, opts.dvs_mount_xyz_m, (0, 0, 0),
                            rospy.Time(0))])

    def _transform(self, parent, child, carla_xyz, carla_rpy_deg, stamp):
        from geometry_msgs.msg import TransformStamped

        from v2x_perception.carla_bridge.conversions import ros_pose_from_carla
        (x, y, z), (qx, qy, qz, qw) = ros_pose_from_carla(carla_xyz, carla_rpy_deg)
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = qx, qy, qz, qw
        return t

    def run(self):
        import rospy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Image
        from std_msgs.msg import Header

        from v2x_perception.carla_bridge.conversions import lidar_points_from_raw
        from v2x_perception.dvs.accumulator import EventAccumulator, render_event_image
        from v2x_perception.dvs.carla_events import carla_point_array, events_from_carla_raw
        from v2x_perception.dvs.node import pointcloud2_msg
        from v2x_perception.obu.camera_model import numpy_to_image_fields

        acc = EventAccumulator(self.opts.dvs_width_px, self.opts.dvs_height_px,
                               window_s=self.opts.fixed_delta_s)
        start = None
        while not rospy.is_shutdown():
            data = self.scene.tick()
            stamp = rospy.Time.from_sec(data.sim_time_s)
            start = data.sim_time_s if start is None else start
            self.pub_clock.publish(Clock(clock=stamp))
            self.tf.sendTransform(self._transform(self.opts.world_frame, self.opts.ego_frame,
                                                  data.ego_location_m, data.ego_rotation_deg,
                                                  stamp))
            if data.lidar_raw is None or data.dvs_raw is None:
                rospy.logwarn_throttle(5.0, "carla_bridge: frame %d without %s data" % (
                    data.frame, "lidar" if data.lidar_raw is None else "DVS"))
            try:
                pts = None if data.lidar_raw is None else lidar_points_from_raw(data.lidar_raw)
                events = None if data.dvs_raw is None else events_from_carla_raw(data.dvs_raw)
            except ValueError as exc:
                rospy.logerr_throttle(5.0, "carla_bridge: frame %d dropped: %s" % (data.frame, exc))
                continue
            if pts is not None:
                self.pub_lidar.publish(pointcloud2_msg(
                    Header(stamp=stamp, frame_id=self.opts.lidar_frame), pts))
            if events is not None:
                header = Header(stamp=stamp, frame_id=self.opts.dvs_frame)
                self.pub_events.publish(pointcloud2_msg(header, carla_point_array(events)))
                if self.pub_event_image.get_num_connections():
                    acc.add(events, now_s=data.sim_time_s)
                    img = render_event_image(*acc.counts(data.sim_time_s))
                    self.pub_event_image.publish(
                        Image(header=header, **numpy_to_image_fields(img, "bgr8")))
            if self.opts.duration_s > 0 and data.sim_time_s - start >= self.opts.duration_s:
                rospy.loginfo("carla_bridge: %.1f s simulated, stopping", self.opts.duration_s)
                break

    def close(self):
        self.scene.close()

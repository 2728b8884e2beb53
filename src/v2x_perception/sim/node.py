"""rospy glue of the scenario simulator: the ``scenario_node``.

The node is the time source: it publishes ``/clock`` itself (launch files set
``/use_sim_time`` true) and, for each scan of the scenario,

1. advances ``/clock`` through a few intermediate ticks to the scan time,
2. publishes ``map -> odom`` and ``odom -> base_link`` on ``/tf`` stamped at the scan time,
3. publishes the ``sensor_msgs/LaserScan`` on ``scan`` (same stamp),
4. publishes ``v2x_perception/GroundTruth`` on ``ground_truth`` (same stamp).

``base_link -> laser_mount_link -> laser`` go once to ``/tf_static`` (latched). When the
scenario's duration is over the node logs a summary and exits (launch files mark it
``required="true"`` so the launch ends with it).

Parameters (all private; units in the names):

========================= ======== ================== ========================================
Name                      Type     Default            Meaning
========================= ======== ================== ========================================
``~scenario``             str      ``mixed``          shipped scenario name or YAML path
``~real_time_factor``     float    1.0                sim s per wall s; 0 = as fast as possible
``~wait_for_subscribers`` int      0                  before sim time starts, wait (wall clock)
                                                      until each ``~wait_for_topics`` topic has
                                                      this many subscribers
``~wait_for_topics``      str list ``[scan]``         of ``scan``, ``ground_truth``, ``tf``,
                                                      ``clock``; ``name:count`` sets that
                                                      topic's own count
``~wait_timeout_s``       float    30.0               then start anyway, with a warning [s]
``~duration_s``           float    scenario's         simulated duration override [s]
``~seed``                 int      scenario's         noise seed override
``~start_time_s``         float    1.0                ROS time of scenario t = 0 [s] (not 0:
                                                      time 0 means "latest" to tf)
``~clock_ticks_per_scan`` int      4                  extra ``/clock`` ticks between scans
``~progress_period_s``    float    5.0                sim time between progress logs [s]
``~linger_s``             float    1.0                wall time to stay up after the last scan
                                                      so queued messages get out [s]
``~ego_pose``             float[3] scenario's         ``[x_m, y_m, yaw_deg]``: the ego stands there
                                                      instead (one scene, several vehicles)
``~wall_epoch_s``         float    0                  > 0: scenario t = 0 at this wall time
                                                      (epoch seconds) and ROS time = wall time
                                                      (``~start_time_s`` = the epoch): stations on
                                                      other masters share one clock; no waiting
``~publish_global_odom``  bool     false              also publish ``global_odom``
                                                      (nav_msgs/Odometry of base_link in map,
                                                      velocity in base_link), what an OBU takes
                                                      from its GNSS chain
``~map_frame``            str      ``map``
``~odom_frame``           str      ``odom``
``~base_frame``           str      ``base_link``
``~laser_mount_frame``    str      ``laser_mount_link``
``~laser_frame``          str      ``laser``
``~laser_mount_x_m``      float    0.16               base_link -> laser_mount_link x [m]
``~laser_mount_y_m``      float    0.0                ... y [m]
``~laser_mount_z_m``      float    0.25               ... z [m]
``~laser_mount_yaw_deg``  float    0.0                ... yaw [deg]
``~laser_z_m``            float    0.07               laser_mount_link -> laser z [m]
========================= ======== ================== ========================================
"""

import dataclasses
import math
import time
from typing import List, Optional

from .geometry import Pose2D
from ..v2x.objects import yaw_to_quaternion
from .scenario import load_scenario, with_ego_pose, with_overrides
from .simulator import LaserMount, Simulator

#: Outputs that ``~wait_for_topics`` may name.
WAITABLE_TOPICS = ("scan", "ground_truth", "tf", "clock")


def stamp_from_seconds(seconds):
    """``rospy.Time`` of ``seconds`` [s] (exact integer nanoseconds)."""
    import rospy
    return rospy.Time(nsecs=int(round(seconds * 1e9)))


def transform_message(parent, child, pose, stamp, z_m=0.0):
    """``geometry_msgs/TransformStamped`` of a planar :class:`~.geometry.Pose2D` (+ height)."""
    from geometry_msgs.msg import TransformStamped
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x = pose.x_m
    msg.transform.translation.y = pose.y_m
    msg.transform.translation.z = z_m
    (msg.transform.rotation.x, msg.transform.rotation.y, msg.transform.rotation.z,
     msg.transform.rotation.w) = yaw_to_quaternion(pose.yaw_rad)
    return msg


def scan_message(frame, lidar, stamp, frame_id):
    """``sensor_msgs/LaserScan`` of a :class:`~.simulator.Frame`."""
    from sensor_msgs.msg import LaserScan
    msg = LaserScan()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.angle_min = lidar.angle_min_rad
    msg.angle_max = lidar.angle_max_rad
    msg.angle_increment = lidar.angle_increment_rad
    msg.time_increment = lidar.time_increment_s
    msg.scan_time = lidar.scan_period_s
    msg.range_min = lidar.range_min_m
    msg.range_max = lidar.range_max_m
    msg.ranges = frame.ranges_m.tolist()
    return msg


def ground_truth_message(states, stamp, frame_id):
    """``v2x_perception/GroundTruth`` of a list of :class:`~.scenario.PedestrianState`."""
    from v2x_perception.msg import GroundTruth, PedestrianState
    msg = GroundTruth()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    for s in states:
        p = PedestrianState()
        p.id = s.id
        p.group = s.group
        p.position.x, p.position.y = float(s.position[0]), float(s.position[1])
        p.velocity.x, p.velocity.y = float(s.velocity[0]), float(s.velocity[1])
        p.moving = s.moving
        p.shape = PedestrianState.SHAPE_CIRCLE if s.shape.kind == "circle" \
            else PedestrianState.SHAPE_ELLIPSE
        p.radius = s.shape.radius_m
        p.semi_axis_x = s.shape.semi_axis_x_m
        p.semi_axis_y = s.shape.semi_axis_y_m
        p.yaw = s.yaw_rad
        msg.pedestrians.append(p)
    return msg


def odometry_message(pose, velocity_map, stamp, frame_id, child_frame_id):
    """``nav_msgs/Odometry`` of the ego: pose in ``frame_id``, twist in ``child_frame_id`` (REP
    105), with a small fixed covariance (a simulated GNSS/INS: 0.1 m, 0.02 rad, 0.1 m/s)."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = pose.x_m, pose.y_m
    (msg.pose.pose.orientation.x, msg.pose.pose.orientation.y, msg.pose.pose.orientation.z,
     msg.pose.pose.orientation.w) = yaw_to_quaternion(pose.yaw_rad)
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    vx, vy = float(velocity_map[0]), float(velocity_map[1])
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = c * vx + s * vy, -s * vx + c * vy
    pc, tc = [0.0] * 36, [0.0] * 36
    for i, v in ((0, 0.01), (7, 0.01), (14, 0.01), (21, 4e-4), (28, 4e-4), (35, 4e-4)):
        pc[i] = v
    for i in (0, 7, 14, 21, 28, 35):
        tc[i] = 0.01
    msg.pose.covariance, msg.twist.covariance = pc, tc
    return msg


@dataclasses.dataclass
class ScenarioNodeConfig:
    """The node's private parameters (the table above; field = parameter name); ``None`` = the
    scenario's own value. Checked at start."""

    scenario: str = "mixed"
    ego_pose: Optional[List[float]] = None
    duration_s: Optional[float] = None
    seed: Optional[int] = None
    real_time_factor: float = 1.0
    wait_for_subscribers: int = 0
    wait_for_topics: List[str] = dataclasses.field(default_factory=lambda: ["scan"])
    wait_timeout_s: float = 30.0
    start_time_s: float = 1.0
    wall_epoch_s: float = 0.0
    publish_global_odom: bool = False
    clock_ticks_per_scan: int = 4
    progress_period_s: float = 5.0
    linger_s: float = 1.0
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    laser_mount_frame: str = "laser_mount_link"
    laser_frame: str = "laser"
    laser_mount_x_m: float = LaserMount.x_m
    laser_mount_y_m: float = LaserMount.y_m
    laser_mount_z_m: float = LaserMount.z_m
    laser_mount_yaw_deg: float = 0.0
    laser_z_m: float = LaserMount.laser_z_m

    def __post_init__(self):
        if self.real_time_factor < 0.0:
            raise ValueError("~real_time_factor must be >= 0, got %r" % self.real_time_factor)
        self.topic_waits()

    def topic_waits(self):
        """``{topic: subscribers to wait for}`` from ``wait_for_topics``: entries are topic names
        (``wait_for_subscribers`` each) or ``topic:count``."""
        waits = {}
        for entry in self.wait_for_topics:
            name, _, count = entry.partition(":")
            try:
                waits[name] = int(count) if count else self.wait_for_subscribers
            except ValueError:
                raise ValueError("~wait_for_topics: %r is not topic:count" % entry)
        unknown = [t for t in waits if t not in WAITABLE_TOPICS]
        if unknown:
            raise ValueError("~wait_for_topics: unknown %s (allowed: %s)"
                             % (unknown, ", ".join(WAITABLE_TOPICS)))
        return waits


class ScenarioNode:
    """Reads the parameters, publishes the scenario against simulated time, then returns."""

    def __init__(self):
        import rospy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from tf2_msgs.msg import TFMessage
        from v2x_perception.msg import GroundTruth

        from v2x_perception.node_runner import config_from_params

        self.rospy = rospy
        cfg = config_from_params(ScenarioNodeConfig)
        scenario = load_scenario(cfg.scenario)
        if cfg.ego_pose is not None:
            scenario = with_ego_pose(scenario, cfg.ego_pose)
        self.scenario = with_overrides(scenario, cfg.duration_s, cfg.seed)
        self.real_time_factor = cfg.real_time_factor
        self.wait_for_subscribers = cfg.wait_for_subscribers
        self.wait_for_topics = cfg.topic_waits()
        self.wait_timeout_s = cfg.wait_timeout_s
        self.start_time_s = cfg.start_time_s
        self.wall_epoch_s = cfg.wall_epoch_s
        if self.wall_epoch_s > 0.0:
            self.start_time_s = self.wall_epoch_s
            self.wait_for_subscribers = 0
        self.publish_global_odom = cfg.publish_global_odom
        self.clock_ticks_per_scan = max(0, cfg.clock_ticks_per_scan)
        self.progress_period_s = cfg.progress_period_s
        self.linger_s = cfg.linger_s
        self.map_frame = cfg.map_frame
        self.odom_frame = cfg.odom_frame
        self.base_frame = cfg.base_frame
        self.laser_mount_frame = cfg.laser_mount_frame
        self.laser_frame = cfg.laser_frame
        self.mount = LaserMount(x_m=cfg.laser_mount_x_m, y_m=cfg.laser_mount_y_m,
                                z_m=cfg.laser_mount_z_m,
                                yaw_rad=math.radians(cfg.laser_mount_yaw_deg),
                                laser_z_m=cfg.laser_z_m)
        if not rospy.get_param("/use_sim_time", False):
            rospy.logwarn("/use_sim_time is not true: other nodes will not follow this node's "
                          "/clock (set it in the launch file)")

        self.simulator = Simulator(self.scenario, self.mount)
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=100)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        self.tf_static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=100)
        self.ground_truth_pub = rospy.Publisher("ground_truth", GroundTruth, queue_size=100)
        if self.publish_global_odom:
            from nav_msgs.msg import Odometry
            self.odom_pub = rospy.Publisher("global_odom", Odometry, queue_size=10)
        self._clock_msg = Clock()
        self._tf_message_type = TFMessage

    # -- helpers ----------------------------------------------------------------------------

    def _publish_clock(self, sim_s):
        self._clock_msg.clock = stamp_from_seconds(self.start_time_s + sim_s)
        self.clock_pub.publish(self._clock_msg)

    def _pace(self, wall_start, sim_s):
        """Sleep (wall clock) until ``sim_s`` is due at the configured real-time factor (or, with
        ``~wall_epoch_s``, at that epoch + sim_s)."""
        if self.wall_epoch_s > 0.0:
            delay = self.wall_epoch_s + sim_s - time.time()
            if delay > 0.0:
                time.sleep(delay)
        elif self.real_time_factor > 0.0:
            delay = wall_start + sim_s / self.real_time_factor - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)

    def _publish_static_tf(self):
        stamp = stamp_from_seconds(self.start_time_s)
        mount = self.mount
        msg = self._tf_message_type()
        msg.transforms = [
            transform_message(self.base_frame, self.laser_mount_frame,
                              Pose2D(mount.x_m, mount.y_m, mount.yaw_rad), stamp, mount.z_m),
            transform_message(self.laser_mount_frame, self.laser_frame, Pose2D(), stamp,
                              mount.laser_z_m)]
        self.tf_static_pub.publish(msg)

    def _wait_for_subscribers(self):
        publishers = {"scan": self.scan_pub, "ground_truth": self.ground_truth_pub,
                      "tf": self.tf_pub, "clock": self.clock_pub}
        wanted = [(publishers[t], n) for t, n in self.wait_for_topics.items() if n > 0]
        if not wanted:
            return
        self.rospy.loginfo("waiting up to %.0f s (wall) for subscribers: %s", self.wait_timeout_s,
                           ", ".join("%d on %s" % (n, p.resolved_name) for p, n in wanted))
        deadline = time.monotonic() + self.wait_timeout_s
        while not self.rospy.is_shutdown():
            if all(p.get_num_connections() >= n for p, n in wanted):
                return
            if time.monotonic() > deadline:
                self.rospy.logwarn("subscribers still missing after %.0f s; starting anyway",
                                   self.wait_timeout_s)
                return
            self._publish_clock(0.0)      # keep waiting subscribers' time at t = 0
            time.sleep(0.02)              # wall-clock poll, not a sim-time wait

    # -- main loop --------------------------------------------------------------------------

    def run(self):
        """Publish the whole scenario; returns the number of scans published."""
        rospy = self.rospy
        sim = self.simulator
        lidar = self.scenario.lidar
        self._publish_clock(0.0)
        self._publish_static_tf()
        self._wait_for_subscribers()
        rospy.loginfo("scenario '%s' (%s): %.1f s sim, %d scans of %d beams at %.1f Hz, "
                      "%d pedestrians, real_time_factor %s",
                      self.scenario.name, self.scenario.source, self.scenario.duration_s,
                      sim.num_scans, lidar.num_beams, lidar.rate_hz, len(self.scenario.pedestrians),
                      self.real_time_factor or "as fast as possible")
        map_to_odom = self.scenario.ego.map_to_odom
        odom_from_map = map_to_odom.inverse()
        wall_start = time.monotonic()
        next_progress_s = self.progress_period_s
        previous_s = 0.0
        published = 0
        for index in range(sim.num_scans):
            if rospy.is_shutdown():
                break
            t_s = sim.scan_time(index)
            frame = sim.frame(t_s)
            # Intermediate ticks let tf waits and timers in subscribers progress between scans.
            for tick in range(1, self.clock_ticks_per_scan + 1):
                tick_s = previous_s + (t_s - previous_s) * tick / (self.clock_ticks_per_scan + 1)
                if index and tick_s > previous_s:
                    self._pace(wall_start, tick_s)
                    self._publish_clock(tick_s)
            self._pace(wall_start, t_s)
            stamp = stamp_from_seconds(self.start_time_s + t_s)
            self._publish_clock(t_s)
            tf = self._tf_message_type()
            tf.transforms = [
                transform_message(self.map_frame, self.odom_frame, map_to_odom, stamp),
                transform_message(self.odom_frame, self.base_frame,
                                  odom_from_map.compose(frame.ego_pose), stamp)]
            self.tf_pub.publish(tf)
            self.scan_pub.publish(scan_message(frame, lidar, stamp, self.laser_frame))
            self.ground_truth_pub.publish(ground_truth_message(frame.pedestrians, stamp,
                                                               self.map_frame))
            if self.publish_global_odom:
                self.odom_pub.publish(odometry_message(
                    frame.ego_pose, self.scenario.ego.velocity(t_s), stamp, self.map_frame,
                    self.base_frame))
            published += 1
            previous_s = t_s
            if t_s >= next_progress_s:
                elapsed = time.monotonic() - wall_start
                rospy.loginfo("sim t = %.1f / %.1f s (%d scans, %.1fx real time)", t_s,
                              self.scenario.duration_s, published, t_s / max(elapsed, 1e-9))
                next_progress_s += self.progress_period_s
        elapsed = time.monotonic() - wall_start
        rospy.loginfo("scenario '%s' done: %d scans over %.2f s sim in %.2f s wall (%.1fx real "
                      "time)", self.scenario.name, published, previous_s, elapsed,
                      previous_s / max(elapsed, 1e-9))
        return published


def main(argv=None):
    """Entry point of ``scripts/scenario_node``."""
    import rospy
    rospy.init_node("scenario_node", argv=argv)
    try:
        node = ScenarioNode()
    except (ValueError, OSError) as err:     # ScenarioError is a ValueError
        rospy.logfatal("scenario_node: %s", err)
        return 1
    node.run()
    time.sleep(max(0.0, node.linger_s))      # wall clock: let the publisher queues drain
    rospy.signal_shutdown("scenario finished")
    return 0

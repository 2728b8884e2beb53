"""Radar section node: ARS408-21 object list from a python-can bus or a recorded log."""

import dataclasses
import threading
import time
import traceback

import rospy
import tf2_ros
from nav_msgs.msg import Odometry

from v2x_perception.msg import RadarObjectArray
from v2x_perception.obu import can_io
from v2x_perception.obu.ars408 import (RESET_JUMP_CYCLES, CycleAssembler, EgoMotion,
                                       MountPose)
from v2x_perception.node_runner import config_from_params, run_node
from v2x_perception.obu.ros_conversions import (MountParams, radar_cycle_to_msg,
                                                rigid_from_transform, transform_stamped)


@dataclasses.dataclass
class RadarNodeConfig(MountParams):
    """The ars408_radar_node's private parameters (field = parameter name), checked at start."""

    frame_id: str = "radar"
    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 500000
    log_file: str = ""
    replay_rate: float = 1.0
    replay_start_time_s: float = 0.0
    cycle_timeout_s: float = 0.2
    ego_timeout_s: float = 0.5
    restart_backoff_s: float = 1.0
    expect_quality: bool = True
    expect_extended: bool = True
    sensor_id: int = 0
    meas_counter_reset_jump: int = RESET_JUMP_CYCLES

    def __post_init__(self):
        super().__post_init__()
        if not self.frame_id:
            raise ValueError("~frame_id must not be empty")
        for name in ("bitrate", "replay_rate", "ego_timeout_s"):
            if not getattr(self, name) >= 0:
                raise ValueError("~%s must be >= 0, got %r" % (name, getattr(self, name)))
        if not self.cycle_timeout_s > 0.0:
            raise ValueError("~cycle_timeout_s must be > 0, got %r" % self.cycle_timeout_s)
        # ~sensor_id and ~meas_counter_reset_jump: CycleAssembler checks them.


class RadarNode:
    """Publishes ``radar/objects`` (RadarObjectArray, radar frame) per cycle.

    Live: ``~interface``/``~channel``/``~bitrate``. Replay: ``~log_file`` (any python-can log
    format), paced on the ROS clock (simulated time works) at ``~replay_rate``. An unexpected
    exception in the reader restarts it after ``~restart_backoff_s`` (counted in
    ``reader_restarts``, logged throttled with the exception); a replay resumes where it stopped.
    """

    def __init__(self):
        cfg = config_from_params(RadarNodeConfig)
        self.frame_id = cfg.frame_id
        self.base_frame = cfg.base_frame
        self.interface = cfg.interface
        self.channel = cfg.channel
        self.bitrate = cfg.bitrate
        self.log_file = cfg.log_file
        self.replay_rate = cfg.replay_rate
        self.replay_start = cfg.replay_start_time_s
        self.cycle_timeout = cfg.cycle_timeout_s
        self.ego_timeout = cfg.ego_timeout_s
        self.restart_backoff = max(cfg.restart_backoff_s, 0.05)
        self.reader_restarts = 0
        self.assembler = CycleAssembler(
            expect_quality=cfg.expect_quality, expect_extended=cfg.expect_extended,
            sensor_id=cfg.sensor_id, on_problem=self._on_problem,
            reset_jump_cycles=cfg.meas_counter_reset_jump)
        self.reader = can_io.RadarCanReader(self.assembler, self._on_cycle, self._on_problem)
        self.pub = rospy.Publisher("radar/objects", RadarObjectArray, queue_size=10)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self._mount = None
        if cfg.publish_mount_tf:
            # No static_transform_publisher in Debian's ROS: the node publishes its own mount.
            rigid = cfg.mount()
            self._static_tf = tf2_ros.StaticTransformBroadcaster()
            self._static_tf.sendTransform(transform_stamped(rigid, self.base_frame, self.frame_id,
                                                            rospy.Time(0)))
            self._mount = MountPose(rigid.translation[0], rigid.translation[1], rigid.yaw)
        self._ego = None            # (stamp_s, EgoMotion)
        self._stop = threading.Event()
        self._bus = None
        self._frames = None         # the replay's frame iterator (kept across restarts)
        self._last_log = {}         # problem kind -> wall time of its last log line
        rospy.Subscriber("odom", Odometry, self._on_odom, queue_size=10)
        rospy.on_shutdown(self._shutdown)
        self._thread = threading.Thread(target=self._run, name="ars408_reader", daemon=True)
        self._thread.start()

    # --- input ---

    def _run(self):
        try:
            can_io.run_supervised(self._replay if self.log_file else self._live, self._stop,
                                  self._on_reader_crash, self.restart_backoff,
                                  fatal=(rospy.ROSInterruptException,))
        except rospy.ROSInterruptException:
            pass

    def _on_reader_crash(self, exc, restarts):
        self.reader_restarts = restarts
        rospy.logdebug("ars408_radar: reader crash:\n%s", traceback.format_exc())
        now = time.monotonic()
        if now - self._last_log.get("reader_crash", -1e9) >= 5.0:
            self._last_log["reader_crash"] = now
            rospy.logerr("ars408_radar: reader failed (%d restart(s) so far): %s: %s; restarting "
                         "in %.2f s", restarts, type(exc).__name__, exc, self.restart_backoff)

    def _close_bus(self):
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:
                pass

    def _live(self):
        self._close_bus()          # a restart reopens the bus
        while not self._stop.is_set():
            try:
                self._bus = can_io.open_bus(self.interface, self.channel, self.bitrate)
                break
            except Exception as exc:     # python-can raises many types for a missing device
                rospy.logerr_throttle(10.0, "ars408_radar: cannot open %s %s: %s (retrying)"
                                      % (self.interface, self.channel, exc))
                self._stop.wait(2.0)
        if self._bus is None:
            return
        rospy.loginfo("ars408_radar: reading %s %s", self.interface, self.channel)
        self.reader.run_bus(self._bus, self._stop, rospy.get_time,
                            cycle_timeout_s=self.cycle_timeout)

    def _replay(self):
        if self._frames is not None:            # restarted after a crash: resume
            n = self.reader.run_replay(self._frames)
            rospy.loginfo("ars408_radar: replay resumed and finished, %d more frames, stats %s",
                          n, self.assembler.stats)
            return
        # Wait for a valid ROS clock (simulated time is 0 until /clock arrives); whoever drives
        # the clock may also be the one writing the log.
        while not self._stop.is_set() and rospy.get_time() <= 0.0:
            self._stop.wait(0.01)
        try:
            messages = can_io.read_log(self.log_file)
        except Exception as exc:
            rospy.logerr("ars408_radar: cannot read log %s: %s", self.log_file, exc)
            return
        start = self.replay_start if self.replay_start > 0.0 else None
        rospy.loginfo("ars408_radar: replaying %s at %s speed", self.log_file,
                      "%gx" % self.replay_rate if self.replay_rate > 0 else "full")
        self._frames = can_io.paced(messages, self.replay_rate, rospy.get_time, rospy.sleep,
                                    start, self._stop)
        n = self.reader.run_replay(self._frames)
        rospy.loginfo("ars408_radar: replay finished, %d frames, stats %s", n,
                      self.assembler.stats)

    def _shutdown(self):
        self._stop.set()
        self._close_bus()

    # --- ego motion and mount ---

    def _on_odom(self, msg):
        t = msg.twist.twist
        self._ego = (msg.header.stamp.to_sec(),
                     EgoMotion((t.linear.x, t.linear.y), t.angular.z))

    def _mount_pose(self):
        if self._mount is None:
            try:
                tf = self.tf_buffer.lookup_transform(self.base_frame, self.frame_id, rospy.Time(0))
                rigid = rigid_from_transform(tf.transform)
                self._mount = MountPose(rigid.translation[0], rigid.translation[1], rigid.yaw)
                rospy.loginfo("ars408_radar: mount %s in %s: x %.3f m, y %.3f m, yaw %.4f rad",
                              self.frame_id, self.base_frame, self._mount.x_m, self._mount.y_m,
                              self._mount.yaw_rad)
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException,
                    tf2_ros.ExtrapolationException, ValueError) as exc:
                rospy.logwarn_throttle(5.0, "ars408_radar: no tf %s -> %s yet (%s): velocities "
                                       "not ego-compensated" % (self.base_frame, self.frame_id,
                                                                exc))
        return self._mount

    # --- output ---

    def _on_problem(self, kind, detail):
        if kind in ("expecting", "not_expecting"):
            rospy.loginfo("ars408_radar: %s", detail)
            return
        # Throttled per kind (rospy's throttle is per call site: one kind would hide the others).
        now = time.monotonic()
        if now - self._last_log.get(kind, -1e9) >= 5.0:
            self._last_log[kind] = now
            rospy.logwarn("ars408_radar: %s: %s (stats %s)", kind, detail, self.assembler.stats)

    def _on_cycle(self, cycle):
        ego = None
        if self._ego is not None and abs(cycle.stamp_s - self._ego[0]) <= self.ego_timeout:
            ego = self._ego[1]
        else:
            rospy.logwarn_throttle(5.0, "ars408_radar: no ego odometry within %.2f s: velocities"
                                   " not ego-compensated" % self.ego_timeout)
        msg = radar_cycle_to_msg(cycle, self.frame_id, rospy.Time.from_sec(cycle.stamp_s), ego,
                                 self._mount_pose())
        self.pub.publish(msg)


def main():
    run_node("ars408_radar", RadarNode)

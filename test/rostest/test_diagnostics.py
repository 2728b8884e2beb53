#!/usr/bin/python3
"""/diagnostics of the DynamicGridNodelet (diagnostics.test): OK while scans and their tf flow,
WARN while tf is starved (scans dropped), OK again once it is back, ERROR once scans stop.

The test node is the clock: each step advances sim time by one scan period (25 Hz), sends the
laser's transform for that stamp (unless starved) and the scan, and the status is awaited as a
condition over the /diagnostics messages received since the phase began."""
import math
import threading
import unittest

import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from v2x_perception.testing.wait import wait_for
from v2x_perception.testing import rostest_runner

STATUS = "dynamic_grid: scan input"
PERIOD = 0.04
N_BEAMS = 541


class TestDiagnostics(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.statuses = []  # (sim time of the report, DiagnosticStatus)
        self.diag_sub = rospy.Subscriber("/diagnostics", DiagnosticArray, self._on_diagnostics, queue_size=100)
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster()
        self.t = 10.0
        self._tick()
        self.assertTrue(wait_for(lambda: self.scan_pub.get_num_connections() > 0 and
                                 self.diag_sub.get_num_connections() > 0, timeout_s=60), "nodelet not connected")

    def _on_diagnostics(self, msg):
        with self.lock:
            self.statuses += [(msg.header.stamp.to_sec(), s) for s in msg.status if s.name == STATUS]

    def _tick(self):
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))

    def _step(self, with_tf=True, with_scan=True):
        self.t += PERIOD
        self._tick()
        stamp = rospy.Time.from_sec(self.t)
        if with_tf:
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, "map", "laser"
            t.transform.rotation.w = 1.0
            self.tf.sendTransform(t)
        if with_scan:
            msg = LaserScan()
            msg.header.stamp, msg.header.frame_id = stamp, "laser"
            msg.angle_min, msg.angle_increment = -3 * math.pi / 4, math.radians(0.5)
            msg.angle_max = msg.angle_min + msg.angle_increment * (N_BEAMS - 1)
            msg.range_min, msg.range_max = 0.05, 20.0
            msg.ranges = [4.0] * N_BEAMS  # a circle of wall around the laser
            self.scan_pub.publish(msg)

    def _step_until(self, level, since, contains=None, with_tf=True, with_scan=True, max_steps=1000):
        """Steps until a report after `since` (sim time) has `level`; returns that status."""
        found = []

        def seen():
            with self.lock:
                for stamp, s in self.statuses:
                    if stamp > since and s.level == level and (contains is None or contains in s.message):
                        found.append(s)
                        return True
            return False
        for _ in range(max_steps):
            self._step(with_tf, with_scan)
            if wait_for(seen, timeout_s=0.05):  # the pace of the clock; the report comes on its own
                return found[0]
        self.fail("no level-%d status (%s) after %d steps; last: %s" % (
            level, contains, max_steps, [(s.level, s.message) for _, s in self.statuses[-3:]]))

    @staticmethod
    def _values(status):
        return {kv.key: kv.value for kv in status.values}

    def test_tf_starved_warns_then_recovers_and_no_scans_is_an_error(self):
        ok = self._step_until(DiagnosticStatus.OK, since=self.t + 1.0)
        v = self._values(ok)
        self.assertAlmostEqual(float(v["input rate [Hz]"]), 25.0, delta=5.0)
        self.assertEqual(v["dropped for tf"], "0")
        self.assertGreater(int(v["published"]), 0)
        p50, p99, top = (float(v["total processing %s [ms]" % q]) for q in ("p50", "p99", "max"))
        self.assertTrue(0.0 < p50 <= p99 <= top, (p50, p99, top))  # the run's percentiles, in order
        self.assertLessEqual(float(v["processing p99 [ms]"]), float(v["processing max [ms]"]))

        starved_from = self.t
        warn = self._step_until(DiagnosticStatus.WARN, since=starved_from, contains="dropped for tf",
                                with_tf=False)
        self.assertGreater(int(self._values(warn)["dropped for tf"]), 0)

        back_from = self.t
        ok = self._step_until(DiagnosticStatus.OK, since=back_from + 1.0)  # a whole period with tf
        self.assertGreater(int(self._values(ok)["total dropped for tf"]), 0)

        silent_from = self.t
        error = self._step_until(DiagnosticStatus.ERROR, since=silent_from, contains="no scan", with_scan=False)
        self.assertEqual(self._values(error)["received"], "0")


if __name__ == "__main__":
    rospy.init_node("test_diagnostics")
    rostest_runner.rosrun("v2x_perception", "test_diagnostics", TestDiagnostics)

#!/usr/bin/python3
"""dvs_event_node: frames -> event image (ON blue at the leading edge, OFF red at the trailing
edge), counts over the window, events in Carla's PointCloud2 layout; bad input is dropped and the
node keeps running; Carla's event stream is rendered too."""
import unittest

import numpy as np
import rospy
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import Int32MultiArray

from v2x_perception.dvs.carla_events import carla_point_array, events_from_pointcloud2
from v2x_perception.dvs.event_model import Events
from v2x_perception.dvs.node import pointcloud2_msg
from v2x_perception.obu.camera_model import image_to_numpy, numpy_to_image_fields
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.harness import MessageCollector
from v2x_perception.testing.wait import wait_for

W, H = 80, 40


def frame(left_px):
    img = np.full((H, W), 40, np.uint8)
    img[:, left_px:left_px + 10] = 200
    return img


class TestDvsEventNode(unittest.TestCase):
    def setUp(self):
        self.images = MessageCollector("dvs/event_image", Image)
        self.counts = MessageCollector("dvs/event_counts", Int32MultiArray)
        self.events = MessageCollector("dvs/events", PointCloud2)
        self.pub = rospy.Publisher("image", Image, queue_size=20)
        self.pub_carla = rospy.Publisher("dvs/events_in", PointCloud2, queue_size=5)
        self.assertTrue(wait_for(lambda: self.pub.get_num_connections() > 0
                                 and self.pub_carla.get_num_connections() > 0
                                 and all(c._subscriber.get_num_connections() > 0 for c in
                                         (self.images, self.counts, self.events)),
                                 timeout_s=60), "dvs_event_node did not connect")

    def publish(self, img, stamp_s, encoding="mono8"):
        msg = Image(**numpy_to_image_fields(img, encoding))
        msg.header.stamp = rospy.Time.from_sec(stamp_s)
        msg.header.frame_id = "camera"
        self.pub.publish(msg)

    def test_moving_bar_then_bad_input_then_carla_stream(self):
        # 1) first frame sets the references: an empty window. A node's publisher may count a new
        # subscriber a moment after the subscriber counts it (the first outputs lost, seen on a
        # loaded machine): the same frame goes out again until each output topic has delivered,
        # and later outputs are indexed from there (base).
        collectors = (self.images, self.counts, self.events)
        for k in range(40):
            self.publish(frame(10), 100.0 + 0.001 * k)
            if wait_for(lambda: all(c.snapshot() for c in collectors), timeout_s=1.5):
                break
        self.assertTrue(all(c.snapshot() for c in collectors), "no output for the first frames")
        base = {c.topic: len(c.snapshot()) for c in collectors}
        self.assertEqual(list(self.counts.snapshot()[-1].data), [0, 0])

        def nth(collector, k):
            """The k-th output (0-based) after the first frames."""
            return collector.snapshot()[base[collector.topic] + k]

        def wait_nth(collector, k):
            return collector.wait_for_count(base[collector.topic] + k + 1, 60)

        # 2) the bar moves 3 px right: ON at columns 20-22, OFF at 10-12
        self.publish(frame(13), 100.1)
        # three topics, each in its own connection: wait for all three
        for collector in collectors:
            self.assertTrue(wait_nth(collector, 0), collector.topic)
        img = image_to_numpy(nth(self.images, 0))
        self.assertEqual(nth(self.images, 0).encoding, "bgr8")
        blue = np.nonzero(img[:, :, 0].max(axis=0) > 0)[0].tolist()
        red = np.nonzero(img[:, :, 2].max(axis=0) > 0)[0].tolist()
        self.assertEqual(blue, [20, 21, 22])
        self.assertEqual(red, [10, 11, 12])
        on, off = nth(self.counts, 0).data
        self.assertEqual((on, off), (3 * H * 5, 3 * H * 5))   # 5 thresholds of 0.3 per pixel
        ev = events_from_pointcloud2(nth(self.events, 0))
        self.assertEqual(len(ev), on + off)
        # 3) a bad encoding is dropped (throttled error), the node keeps going
        bad = Image(height=2, width=2, encoding="yuv422", step=4, data=bytes(8))
        self.pub.publish(bad)
        # 4) the scene stands still: after the window (0.25 s) the counts fall back to zero
        self.publish(frame(13), 100.2)
        self.assertTrue(wait_nth(self.counts, 1))
        self.publish(frame(13), 100.5)
        self.assertTrue(wait_nth(self.counts, 2))
        self.assertEqual(list(nth(self.counts, 2).data), [0, 0])
        # 5) Carla's event stream (PointCloud2 x, y, t [ns], pol) into the same image
        carla = Events(np.array([5, 6, 7], np.uint16), np.array([1, 1, 2], np.uint16),
                       np.array([100.55, 100.56, 100.57]), np.array([True, False, True]))
        msg = pointcloud2_msg(None, carla_point_array(carla))
        msg.header.stamp = rospy.Time.from_sec(100.6)
        self.pub_carla.publish(msg)
        self.assertTrue(wait_nth(self.counts, 3))
        self.assertEqual(list(nth(self.counts, 3).data), [2, 1])


if __name__ == "__main__":
    rospy.init_node("test_dvs_event_node")
    rostest_runner.rosrun("v2x_perception", "test_dvs_event_node", TestDvsEventNode)

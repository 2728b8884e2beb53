#!/usr/bin/python3
"""V2X objects in OccupancyPredictionNodelet's tracks, prediction and v2x_grid (issue 15).

A pedestrian walks at 1 m/s in +Y of the map. Phases, one grid every 0.2 s of stamps:
1. only the RSU reports it (rsu/objects in base_link, which is rotated 90 deg and shifted in map):
   a V2X track at the transformed position, velocity and covariance, with its class and source
   ids; v2x_grid and the horizon-0 layer hold it at band >= 70, the 2 s layer 2 m further on;
2. the ego's lidar sees it too (a disc of dynamic cells in dynamic_grid): one track, lidar + V2X,
   never two tracks for the one pedestrian;
3. the RSU stops: after v2x_max_age_s the track is lidar only again;
4. a list between two grids updates the occupancy outputs at once (``update_on_v2x``), stamped at
   the list; a list that repeats what is held (same measurement time) does not;
plus bad input: a list in an unknown frame and an object with a NaN position are dropped, the
rest of the list is used and the nodelet keeps running.
"""
import math
import threading
import unittest

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid

from v2x_perception.msg import (PredictedOccupancy, TrackedObject, TrackedObjectArray, V2XObject,
                                V2XObjectList)
from v2x_perception.testing import rostest_runner
from v2x_perception.testing.wait import wait_for

RES, SIZE, ORIGIN = 0.05, 200, (-5.0, -5.0)   # 10 m x 10 m grid in map
BASE_IN_MAP = (1.0, 2.0, math.pi / 2)         # base_link pose in map: x, y, yaw
T0, DT = 100.0, 0.2
SPEED = 1.0                                   # m/s in map +Y
START = (1.0, -3.0)                           # pedestrian in map at T0
LOCAL_STD = (0.2, 0.1)                        # position std [m] along base_link x, y
RSU_STATION = 100
SOURCE_IDS = ["2:5", "3:9"]


def truth(t):
    return START[0], START[1] + SPEED * (t - T0)


def map_to_base(x, y):
    bx, by, yaw = BASE_IN_MAP
    dx, dy = x - bx, y - by
    c, s = math.cos(yaw), math.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy


def grid_msg(stamp, disc_at=None):
    g = OccupancyGrid()
    g.header.stamp = rospy.Time.from_sec(stamp)
    g.header.frame_id = "map"
    g.info.resolution = RES
    g.info.width = g.info.height = SIZE
    g.info.origin.position.x, g.info.origin.position.y = ORIGIN
    g.info.origin.orientation.w = 1.0
    data = np.zeros((SIZE, SIZE), np.int8)
    if disc_at is not None:
        xs = ORIGIN[0] + (np.arange(SIZE) + 0.5) * RES
        ys = ORIGIN[1] + (np.arange(SIZE) + 0.5) * RES
        X, Y = np.meshgrid(xs, ys)
        data[(X - disc_at[0]) ** 2 + (Y - disc_at[1]) ** 2 <= 0.25 ** 2] = 100
    g.data = data.ravel().tolist()
    return g


def v2x_object(object_id, stamp, x_map, y_map):
    o = V2XObject()
    o.object_id = object_id
    o.measurement_time = rospy.Time.from_sec(stamp)
    o.classification = V2XObject.CLASS_PEDESTRIAN
    o.classification_confidence = 0.9
    o.pose.pose.position.x, o.pose.pose.position.y = map_to_base(x_map, y_map)
    o.pose.pose.orientation.w = 1.0
    cov = [0.0] * 36
    cov[0], cov[7], cov[14] = LOCAL_STD[0] ** 2, LOCAL_STD[1] ** 2, 1.0
    o.pose.covariance = cov
    # 1 m/s in map +Y is 1 m/s in base_link +X (base_link is turned by +90 deg).
    o.velocity.twist.linear.x = SPEED
    vcov = [0.0] * 36
    vcov[0], vcov[7] = 0.01, 0.01
    o.velocity.covariance = vcov
    o.source_sensors = V2XObject.SENSOR_V2X | V2XObject.SENSOR_LIDAR
    o.existence_confidence = 1.0
    o.source_ids = list(SOURCE_IDS)
    return o


def v2x_list(stamp, objects, frame="base_link"):
    msg = V2XObjectList()
    msg.header.stamp = rospy.Time.from_sec(stamp)
    msg.header.frame_id = frame
    msg.station_id = RSU_STATION
    msg.station_type = V2XObjectList.STATION_ROADSIDE_UNIT
    msg.objects = objects
    return msg


def layer(msg, horizon_s):
    k = int(np.argmin(np.abs(np.asarray(msg.horizons_s) - horizon_s)))
    n = msg.info.width * msg.info.height
    data = np.frombuffer(msg.data, np.int8) if isinstance(msg.data, bytes) else np.asarray(msg.data, np.int8)
    return data[k * n:(k + 1) * n].reshape(msg.info.height, msg.info.width)


def max_band_near(grid, x, y, radius_m=0.3):
    xs = ORIGIN[0] + (np.arange(SIZE) + 0.5) * RES
    ys = ORIGIN[1] + (np.arange(SIZE) + 0.5) * RES
    X, Y = np.meshgrid(xs, ys)
    near = (X - x) ** 2 + (Y - y) ** 2 <= radius_m ** 2
    return int(grid[near].max())


class TestV2XPrediction(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.tracks, cls.predictions, cls.v2x_grids = {}, {}, {}
        cls.prediction_count = {}

        def keep(store):
            def cb(msg):
                key = round(msg.header.stamp.to_sec(), 3)
                with cls.lock:
                    store[key] = msg
                    if store is cls.predictions:
                        cls.prediction_count[key] = cls.prediction_count.get(key, 0) + 1
            return cb

        cls.subs = [rospy.Subscriber("tracked_objects", TrackedObjectArray, keep(cls.tracks), queue_size=50),
                    rospy.Subscriber("predicted_occupancy", PredictedOccupancy, keep(cls.predictions),
                                     queue_size=50),
                    rospy.Subscriber("v2x_grid", OccupancyGrid, keep(cls.v2x_grids), queue_size=50)]
        cls.grid_pub = rospy.Publisher("dynamic_grid", OccupancyGrid, queue_size=5)
        cls.v2x_pub = rospy.Publisher("rsu/objects", V2XObjectList, queue_size=5)
        tf = TransformStamped()
        tf.header.frame_id, tf.child_frame_id = "map", "base_link"
        tf.transform.translation.x, tf.transform.translation.y = BASE_IN_MAP[:2]
        tf.transform.rotation.z = math.sin(BASE_IN_MAP[2] / 2)
        tf.transform.rotation.w = math.cos(BASE_IN_MAP[2] / 2)
        cls.tf_pub = tf2_ros.StaticTransformBroadcaster()
        cls.tf_pub.sendTransform(tf)
        ok = wait_for(lambda: all(s.get_num_connections() > 0 for s in cls.subs) and
                      cls.grid_pub.get_num_connections() > 0 and cls.v2x_pub.get_num_connections() > 0,
                      timeout_s=30)
        assert ok, "the nodelet did not connect"
        cls.phase = {}
        k = 0
        # The first grid tells the nodelet its frame; V2X lists before it are dropped.
        cls._step(k, v2x=False, lidar=False)
        k += 1
        for name, n, v2x, lidar in (("v2x_only", 10, True, False), ("both", 10, True, True),
                                    ("lidar_only", 8, False, True)):
            for _ in range(n):
                cls.phase.setdefault(name, []).append(T0 + k * DT)
                cls._step(k, v2x, lidar)
                k += 1
        # Bad input: a list in an unknown frame, then one with a NaN object next to a good one.
        t = T0 + k * DT
        cls.v2x_pub.publish(v2x_list(t, [v2x_object(77, t, 3.0, 3.0)], frame="nowhere"))
        bad = v2x_object(78, t, 0.0, 0.0)
        bad.pose.pose.position.x = float("nan")
        cls.v2x_pub.publish(v2x_list(t, [bad, v2x_object(79, t, -3.0, 3.0)]))
        cls.bad_input_stamp = t
        # Wait until the good object of the mixed list is in the tracks (lists and grids travel on
        # different connections: send the grid again until it is).
        for _ in range(20):
            cls._step(k, v2x=False, lidar=True)
            with cls.lock:
                msg = cls.tracks[round(T0 + k * DT, 3)]
            if any(o.source == TrackedObject.SOURCE_V2X for o in msg.objects):
                break
            k += 1
        cls.last_stamp = T0 + k * DT
        # Phase 4, no grid: news, a repeat of it, news again (one connection: in order).
        t_v = cls.last_stamp + DT / 2
        cls.v2x_pub.publish(v2x_list(t_v, [v2x_object(90, t_v, 2.0, -2.0)]))
        cls.v2x_pub.publish(v2x_list(t_v + 0.02, [v2x_object(90, t_v, 2.0, -2.0)]))
        cls.v2x_pub.publish(v2x_list(t_v + 0.04, [v2x_object(90, t_v + 0.04, 2.0, -1.96)]))
        cls.v2x_stamps = (t_v, t_v + 0.02, t_v + 0.04)
        key = round(t_v + 0.04, 3)
        assert wait_for(lambda: key in cls.predictions and key in cls.v2x_grids, timeout_s=30), \
            "no update on the V2X list at %.2f s" % (t_v + 0.04)

    @classmethod
    def _step(cls, k, v2x, lidar):
        t = T0 + k * DT
        key = round(t, 3)

        def count():
            with cls.lock:
                return cls.prediction_count.get(key, 0)
        if v2x:
            # The list first (its own update at its stamp, update_on_v2x), then the grid: lists
            # and grids travel on different connections.
            before = count()
            cls.v2x_pub.publish(v2x_list(t, [v2x_object(17, t, *truth(t))]))
            assert wait_for(lambda: count() > before, timeout_s=30), "no update on the list at %.1f s" % t
        before = count()
        cls.grid_pub.publish(grid_msg(t, truth(t) if lidar else None))
        ok = wait_for(lambda: key in cls.tracks and count() > before and key in cls.v2x_grids, timeout_s=30)
        assert ok, "no update for the grid at %.1f s" % t

    def objects(self, stamp):
        with self.lock:
            return self.tracks[round(stamp, 3)].objects

    def test_v2x_only_pedestrian_is_a_track_with_its_state_class_and_sources(self):
        for t in self.phase["v2x_only"][1:]:   # the first list may still be on its way
            objs = self.objects(t)
            self.assertEqual(len(objs), 1, "frame %.1f: %s" % (t, objs))
            o = objs[0]
            x, y = truth(t)
            self.assertEqual(o.source, TrackedObject.SOURCE_V2X)
            self.assertEqual(o.state, TrackedObject.STATE_CONFIRMED)
            self.assertEqual(list(o.v2x_source_ids), SOURCE_IDS)
            self.assertEqual(o.classification, V2XObject.CLASS_PEDESTRIAN)
            self.assertAlmostEqual(o.position.x, x, delta=1e-6)
            self.assertAlmostEqual(o.position.y, y, delta=1e-6)
            self.assertAlmostEqual(o.velocity.x, 0.0, delta=1e-6)
            self.assertAlmostEqual(o.velocity.y, SPEED, delta=1e-6)
            # base_link x (std 0.2) is map y, base_link y (std 0.1) is map x.
            cov = np.asarray(o.position_covariance).reshape(2, 2)
            self.assertAlmostEqual(cov[0, 0], LOCAL_STD[1] ** 2, delta=1e-9)
            self.assertAlmostEqual(cov[1, 1], LOCAL_STD[0] ** 2, delta=1e-9)
            self.assertTrue(o.moving)
            self.assertAlmostEqual(o.dimensions.x, 0.5, delta=1e-9)   # the pedestrian size prior

    def test_v2x_only_pedestrian_is_in_v2x_grid_and_the_prediction(self):
        for t in self.phase["v2x_only"][1:]:
            x, y = truth(t)
            with self.lock:
                v2x_grid = np.asarray(self.v2x_grids[round(t, 3)].data, np.int8).reshape(SIZE, SIZE)
                pred = self.predictions[round(t, 3)]
            self.assertGreaterEqual(max_band_near(v2x_grid, x, y), 70, "v2x_grid at %.1f s" % t)
            self.assertEqual(max_band_near(v2x_grid, x + 2.0, y), 0)   # nothing where nothing is
            self.assertGreaterEqual(max_band_near(layer(pred, 0.0), x, y), 70, "h = 0 at %.1f s" % t)
            # 2 s later it is 2 m further on (+Y), and no longer where it was.
            two = layer(pred, 2.0)
            self.assertGreaterEqual(max_band_near(two, x, y + 2.0, radius_m=0.5), 20)
            self.assertLess(max_band_near(two, x, y, radius_m=0.2), 20)   # -1: no static layer here

    def test_lidar_and_v2x_give_one_track_never_two(self):
        fused = 0
        for t in self.phase["both"]:
            x, y = truth(t)
            near = [o for o in self.objects(t) if math.hypot(o.position.x - x, o.position.y - y) < 1.0]
            self.assertEqual(len(near), 1, "frame %.1f: %d tracks for one pedestrian: %s" % (t, len(near), near))
            o = near[0]
            if o.source == TrackedObject.SOURCE_LIDAR | TrackedObject.SOURCE_V2X:
                fused += 1
                self.assertEqual(list(o.v2x_source_ids), SOURCE_IDS)
                self.assertLess(math.hypot(o.position.x - x, o.position.y - y), 0.15)
        # Every frame but possibly the first (the lidar track is born in it) is fused.
        self.assertGreaterEqual(fused, len(self.phase["both"]) - 1)

    def test_without_the_rsu_the_track_is_lidar_only_again(self):
        late = [t for t in self.phase["lidar_only"] if t - self.phase["lidar_only"][0] > 0.5 + DT]
        self.assertTrue(late)
        for t in late:
            objs = self.objects(t)
            self.assertEqual(len(objs), 1, "frame %.1f: %s" % (t, objs))
            self.assertEqual(objs[0].source, TrackedObject.SOURCE_LIDAR)
            self.assertEqual(list(objs[0].v2x_source_ids), [])

    def test_a_v2x_list_with_news_updates_the_occupancy_at_once(self):
        news, repeat, news_again = self.v2x_stamps
        with self.lock:
            preds, grids, tracks = dict(self.predictions), dict(self.v2x_grids), dict(self.tracks)
        for t, y in ((news, -2.0), (news_again, -1.96)):
            self.assertIn(round(t, 3), preds, "no prediction at the list's stamp %.2f" % t)
            pred = preds[round(t, 3)]
            self.assertEqual(pred.header.stamp, rospy.Time.from_sec(t))
            self.assertGreaterEqual(max_band_near(layer(pred, 0.0), 2.0, y), 70)
            v2x_grid = np.asarray(grids[round(t, 3)].data, np.int8).reshape(SIZE, SIZE)
            self.assertGreaterEqual(max_band_near(v2x_grid, 2.0, y), 70)
            # The tracks stay at the grid updates (each a measurement).
            self.assertNotIn(round(t, 3), tracks)
        self.assertNotIn(round(repeat, 3), preds, "a repeated report is no news")

    def test_bad_lists_and_objects_are_dropped_the_rest_used(self):
        objs = self.objects(self.last_stamp)
        v2x = [o for o in objs if o.source == TrackedObject.SOURCE_V2X]
        self.assertEqual(len(v2x), 1, objs)
        self.assertAlmostEqual(v2x[0].position.x, -3.0, delta=1e-6)   # object 79, not 77 or 78
        self.assertAlmostEqual(v2x[0].position.y, 3.0, delta=1e-6)
        self.assertEqual(list(v2x[0].v2x_source_ids), SOURCE_IDS)


if __name__ == "__main__":
    rospy.init_node("test_v2x_prediction")
    rostest_runner.rosrun("v2x_perception", "test_v2x_prediction", TestV2XPrediction)

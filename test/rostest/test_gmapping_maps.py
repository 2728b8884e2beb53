#!/usr/bin/python3
"""The conversion nodelet on real Gmapping maps (4000 x 4000 at 0.05 m) of the Intel lab bag.

Maps go out as raw serialized bytes and come back through rospy.AnyMsg, parsed with numpy: a
16 MB OccupancyGrid through genpy's int8[] code would take seconds per map.
"""
import os
import threading
import unittest

import numpy as np
import rospy
from nav_msgs.msg import OccupancyGrid
from scipy import ndimage

from v2x_perception.testing import rostest_runner
from v2x_perception.testing.raw_grid import parse_grid, raw_occupancy_grid_class, shared_data_dir
from v2x_perception.testing.wait import wait_for

RawOccupancyGrid = raw_occupancy_grid_class()




DATA = shared_data_dir()
FINAL = os.path.join(DATA, "intel_gmapping_map.bag")
UPDATES = os.path.join(DATA, "intel_gmapping_updates.bag")





class TestGmappingMaps(unittest.TestCase):
    def connect(self, ns):
        self.lock = threading.Lock()
        self.outputs = {}
        self.sub = rospy.Subscriber(ns + "/prob_map", rospy.AnyMsg, self._on_map, queue_size=5)
        self.pub = rospy.Publisher(ns + "/map", OccupancyGrid, queue_size=2)
        self.assertTrue(wait_for(lambda: self.pub.get_num_connections() > 0 and self.sub.get_num_connections() > 0,
                                 timeout_s=60), "nodelet not connected")

    def _on_map(self, msg):
        stamp = parse_grid(msg._buff).stamp_ns
        with self.lock:
            self.outputs[stamp] = msg._buff

    def convert(self, raw):
        stamp = parse_grid(raw).stamp_ns
        self.pub.publish(RawOccupancyGrid(raw))
        self.assertTrue(wait_for(lambda: stamp in self.outputs, timeout_s=60), "no prob_map for a map")
        with self.lock:
            return parse_grid(self.outputs.pop(stamp))

    @unittest.skipUnless(os.path.exists(FINAL), "real data absent: %s (see README, Test data)" % FINAL)
    def test_final_map(self):
        import rosbag
        self.connect("final")
        with rosbag.Bag(FINAL) as bag:
            raw = next(m[1] for _, m, _ in bag.read_messages(raw=True))
        g, o = parse_grid(raw), self.convert(raw)
        self.assertEqual((o.width, o.height, o.origin), (g.width, g.height, g.origin))
        inp, out = g.data, o.data
        walls = inp == 100
        self.assertGreater(np.count_nonzero(walls), 10000)
        self.assertTrue(np.all(out[walls] == 100), "walls not at band 100")
        near = ndimage.binary_dilation(walls, iterations=3)
        self.assertTrue(np.all(out[(inp == 0) & ~near] == 0), "free space not 0")
        self.assertTrue(np.all(out[(inp == -1) & ~near] == -1), "unknown not -1")
        # Rings: the free 4-neighbours of walls carry the spatial uncertainty.
        ring = ndimage.binary_dilation(walls) & ~walls
        self.assertGreater(np.mean(out[ring] >= 40), 0.95)
        self.assertTrue(set(np.unique(out)).issubset({-1, 0, 20, 40, 70, 100}))

    @unittest.skipUnless(os.path.exists(UPDATES), "real data absent: %s (see README, Test data)" % UPDATES)
    def test_map_updates_keep_evidence(self):
        import rosbag
        self.connect("updates")
        first_walls, known_before = None, 0
        with rosbag.Bag(UPDATES) as bag:
            t0, t1 = bag.get_start_time(), bag.get_end_time()
            # 12 maps spread over the exploration (5 GB decompressed in all: read a subset).
            for k in range(12):
                start = rospy.Time.from_sec(t0 + k * (t1 - t0) / 12.0)
                raw = next((m[1] for _, m, _ in bag.read_messages(start_time=start, raw=True)), None)
                if raw is None:
                    break
                g, o = parse_grid(raw), self.convert(raw)
                self.assertEqual((o.width, o.height, o.origin), (g.width, g.height, g.origin))
                inp, out = g.data, o.data
                walls = inp == 100
                if first_walls is None:
                    first_walls = walls.copy()
                # Walls seen in the first map and not seen free since stay occupied.
                kept = first_walls & (inp != 0)
                self.assertGreater(np.mean(out[kept] >= 70), 0.99, "evidence lost in map %d" % k)
                known = np.count_nonzero(out >= 0)
                self.assertGreaterEqual(known, known_before, "known area shrank in map %d" % k)
                known_before = known
                # Newly explored walls (never known before) are occupied at once; walls Gmapping
                # moved onto cells it held free take a few maps (temporal filter).
                if k > 0:
                    fresh = walls & ~ever_known
                    self.assertGreater(np.count_nonzero(fresh), 0)
                    self.assertTrue(np.all(out[fresh] == 100), "new walls not 100 in map %d" % k)
                    ever_known |= inp != -1
                else:
                    ever_known = inp != -1


if __name__ == "__main__":
    rospy.init_node("test_gmapping_maps")
    rostest_runner.rosrun("v2x_perception", "test_gmapping_maps", TestGmappingMaps)

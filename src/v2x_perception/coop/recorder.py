"""``v2x_scene_recorder``: what one vehicle of the cooperative scene perceives, for the report.

A rospy node on the vehicle's own master. Per update of the occupancy prediction it keeps the
highest band of ``predicted_grid`` (the prediction nodelet's ``~display_horizon_s`` set to 0:
horizon 0) within ``~radius_m`` of every ground-truth pedestrian (interpolated between two scans
for an update on a V2X list), the wall time at which the
update's ``predicted_occupancy`` arrived, and the tracks (id, source, position, V2X source ids);
it also keeps every
``rsu/objects`` and ``obu/object_list`` (stamps, arrival, objects), and at scenario time
``~snapshot_t_s`` the whole prediction, ``prob_grid`` and ``v2x_grid`` for the picture. When the
ground truth reaches ``~end_time_s`` (ROS time) it writes ``<~output_prefix>.json`` and
``<~output_prefix>.npz`` and exits. With ``~record_perception`` false (vehicle B) it keeps only
``obu/object_list``: its prediction is not in the measured chain, and unsubscribed it costs the
vehicle nothing.

Grids are read with ``deserialize_numpy`` (no per-cell Python objects); of the large
PredictedOccupancy only the stamp is read, but for the snapshot: a recorder that decoded 4 MB
per update would take the CPU the measured nodes need.
"""

import bisect
import dataclasses
import json
import os
import struct
import threading
import time

import numpy as np
import rospy

from v2x_perception.node_runner import config_from_params, run_node



def _bands_near(layer, info, x, y, radius_m):
    """Highest value of ``layer`` (H, W int8) over the cells within ``radius_m`` of (x, y)."""
    res = info.resolution
    ox, oy = info.origin.position.x, info.origin.position.y
    c0 = max(int((x - radius_m - ox) / res), 0)
    c1 = min(int((x + radius_m - ox) / res) + 1, info.width)
    r0 = max(int((y - radius_m - oy) / res), 0)
    r1 = min(int((y + radius_m - oy) / res) + 1, info.height)
    if c0 >= c1 or r0 >= r1:
        return -2       # outside the grid
    xs = ox + (np.arange(c0, c1) + 0.5) * res
    ys = oy + (np.arange(r0, r1) + 0.5) * res
    near = (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= radius_m ** 2
    window = layer[r0:r1, c0:c1]
    return int(window[near].max()) if near.any() else -2


def _info_dict(info):
    return {"resolution": info.resolution, "width": info.width, "height": info.height,
            "origin": [info.origin.position.x, info.origin.position.y]}


@dataclasses.dataclass
class SceneRecorderConfig:
    """The recorder's private parameters (field = parameter name): ``output_prefix`` and
    ``end_time_s`` [s ROS time] are required; ``snapshot_t_s`` < 0: no snapshot."""

    output_prefix: str
    end_time_s: float
    epoch_s: float = 0.0
    snapshot_t_s: float = -1.0
    radius_m: float = 0.5
    track_radius_m: float = 1.0
    record_perception: bool = True

    def __post_init__(self):
        if not self.output_prefix:
            raise ValueError("~output_prefix must not be empty")
        for name in ("radius_m", "track_radius_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError("~%s must be > 0, got %r" % (name, getattr(self, name)))


class SceneRecorder:
    def __init__(self):
        from nav_msgs.msg import OccupancyGrid
        from v2x_perception.msg import (GroundTruth, PredictedOccupancy, TrackedObjectArray,
                                        V2XObjectList)
        cfg = config_from_params(SceneRecorderConfig)
        self.output_prefix = cfg.output_prefix
        self.end_time_s = cfg.end_time_s
        self.epoch_s = cfg.epoch_s
        self.snapshot_t_s = cfg.snapshot_t_s
        self.radius_m = cfg.radius_m
        self.track_radius_m = cfg.track_radius_m
        self._types = {"prediction": PredictedOccupancy, "grid": OccupancyGrid}
        self.lock = threading.Lock()
        self.truth = {}          # stamp ns -> [(id, x, y)]
        self.truth_stamps = []   # its keys, sorted
        self.pending = []        # predictions waiting for their ground truth
        self.rec = {"predictions": [], "tracks": [], "rsu_objects": [], "obu_lists": []}
        self.snapshot = {}
        self.done = False
        rospy.Subscriber("ground_truth", GroundTruth, self._on_truth, queue_size=100)
        self.occupancy_arrival = {}   # stamp ns -> wall time predicted_occupancy arrived
        rospy.Subscriber("obu/object_list", V2XObjectList, self._on_list("obu_lists"),
                         queue_size=50)
        if not cfg.record_perception:
            return  # only what this vehicle sends (vehicle B): its prediction costs nothing then
        rospy.Subscriber("predicted_grid", rospy.AnyMsg, self._on_prediction, queue_size=20,
                         buff_size=2 ** 24)
        rospy.Subscriber("predicted_occupancy", rospy.AnyMsg, self._on_occupancy, queue_size=20,
                         buff_size=2 ** 26)
        rospy.Subscriber("tracked_objects", TrackedObjectArray, self._on_tracks, queue_size=50)
        rospy.Subscriber("rsu/objects", V2XObjectList, self._on_list("rsu_objects"), queue_size=50)
        for topic in ("prob_grid", "v2x_grid"):
            rospy.Subscriber(topic, rospy.AnyMsg, self._on_grid(topic), queue_size=5,
                             buff_size=2 ** 24)

    def _t(self, stamp):
        return stamp.to_sec() - self.epoch_s

    def _snapshot_due(self, key, t):
        if self.snapshot_t_s < 0.0:
            return False
        best = self.snapshot.get(key)
        return best is None or abs(t - self.snapshot_t_s) < abs(best[0] - self.snapshot_t_s)

    def _on_truth(self, msg):
        peds = [(p.id, p.position.x, p.position.y) for p in msg.pedestrians]
        with self.lock:
            stamp = msg.header.stamp.to_nsec()
            if stamp not in self.truth:
                bisect.insort(self.truth_stamps, stamp)
            self.truth[stamp] = peds
            self._flush()
        if msg.header.stamp.to_sec() >= self.end_time_s and not self.done:
            self.done = True
            threading.Thread(target=self._finish, daemon=True).start()

    def _on_prediction(self, raw):
        msg = self._types["grid"]()
        msg.deserialize_numpy(raw._buff, np)
        layer0 = np.asarray(msg.data, np.int8).reshape(msg.info.height, msg.info.width)
        with self.lock:
            self.pending.append((msg.header.stamp.to_nsec(), msg.info, layer0))
            self._flush()

    def _on_occupancy(self, raw):
        wall = time.time()
        _, secs, nsecs = struct.unpack_from("<III", raw._buff, 0)   # header.stamp
        stamp_ns = secs * 1_000_000_000 + nsecs
        t = stamp_ns * 1e-9 - self.epoch_s
        with self.lock:
            self.occupancy_arrival[stamp_ns] = wall
            due = self._snapshot_due("prediction", t)
        if due:
            msg = self._types["prediction"]()
            msg.deserialize_numpy(raw._buff, np)
            data = np.asarray(msg.data, np.int8).reshape(len(msg.horizons_s), msg.info.height,
                                                         msg.info.width)
            with self.lock:
                self.snapshot["prediction"] = (t, data, [float(h) for h in msg.horizons_s],
                                               _info_dict(msg.info))

    def _truth_at(self, stamp):
        """Pedestrians at ``stamp`` [ns]: the scan's ground truth, or between two scans (an
        update on a V2X list) interpolated linearly; None until the truth after it arrived."""
        peds = self.truth.get(stamp)
        if peds is not None:
            return peds
        k = bisect.bisect(self.truth_stamps, stamp)
        if k == 0 or k == len(self.truth_stamps):
            return None
        t0, t1 = self.truth_stamps[k - 1], self.truth_stamps[k]
        w = (stamp - t0) / (t1 - t0)
        after = {pid: (x, y) for pid, x, y in self.truth[t1]}
        return [(pid, x + w * (after[pid][0] - x), y + w * (after[pid][1] - y))
                for pid, x, y in self.truth[t0] if pid in after]

    def _flush(self):
        """Scores the predictions whose ground truth has arrived."""
        keep = []
        for stamp, info, layer0 in self.pending:
            peds = self._truth_at(stamp)
            if peds is None:
                keep.append((stamp, info, layer0))
                continue
            self.rec["predictions"].append({
                "t": stamp * 1e-9 - self.epoch_s, "stamp_ns": stamp,
                "band_near": {str(pid): _bands_near(layer0, info, x, y, self.radius_m)
                              for pid, x, y in peds}})
        self.pending = keep

    def _on_tracks(self, msg):
        wall = time.time()
        objs = [{"id": o.id, "source": o.source, "state": o.state, "x": o.position.x,
                 "y": o.position.y, "v2x": list(o.v2x_source_ids)} for o in msg.objects]
        with self.lock:
            self.rec["tracks"].append({"t": self._t(msg.header.stamp), "wall": wall,
                                       "stamp_ns": msg.header.stamp.to_nsec(), "objects": objs})

    def _on_list(self, key):
        def cb(msg):
            wall = time.time()
            objs = [{"id": o.object_id, "t_meas": o.measurement_time.to_sec() - self.epoch_s,
                     "x": o.pose.pose.position.x, "y": o.pose.pose.position.y,
                     "cls": o.classification, "src": list(o.source_ids)} for o in msg.objects]
            with self.lock:
                self.rec[key].append({"t": self._t(msg.header.stamp), "wall": wall,
                                      "frame": msg.header.frame_id, "station": msg.station_id,
                                      "objects": objs})
        return cb

    def _on_grid(self, topic):
        def cb(raw):
            msg = self._types["grid"]()
            msg.deserialize_numpy(raw._buff, np)
            t = self._t(msg.header.stamp)
            with self.lock:
                if self._snapshot_due(topic, t):
                    data = np.asarray(msg.data, np.int8).reshape(msg.info.height, msg.info.width)
                    self.snapshot[topic] = (t, data, None, _info_dict(msg.info))
        return cb

    def _finish(self):
        # Let the last prediction and tracks of the final scan arrive (wall clock, bounded).
        deadline = time.time() + 3.0
        while time.time() < deadline:
            with self.lock:
                if not self.pending:
                    break
            time.sleep(0.05)
        with self.lock:
            for p in self.rec["predictions"]:   # None: no predicted_occupancy for that update
                p["wall"] = self.occupancy_arrival.get(p["stamp_ns"])
            rec = dict(self.rec, epoch_s=self.epoch_s, snapshot={
                k: {"t": v[0], "horizons_s": v[2], "info": v[3]} for k, v in self.snapshot.items()})
            arrays = {k: v[1] for k, v in self.snapshot.items()}
        # The JSON last and by rename: its presence means the recording is complete.
        np.savez_compressed(self.output_prefix + ".npz", **arrays)
        with open(self.output_prefix + ".json.part", "w") as f:
            json.dump(rec, f)
        os.replace(self.output_prefix + ".json.part", self.output_prefix + ".json")
        rospy.loginfo("scene recorder: %d predictions, %d track updates written to %s.json",
                      len(rec["predictions"]), len(rec["tracks"]), self.output_prefix)
        rospy.signal_shutdown("scene recorded")


def main():
    run_node("scene_recorder", SceneRecorder)

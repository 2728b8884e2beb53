"""Bytes per second of ROS topics as a subscriber receives them (the serialised messages, what
TCPROS carries to an rviz over Wi-Fi), per second of ROS time (sim time in the demo).

Parameters (private): ``~topics`` (list of names), ``~output`` (JSON file, rewritten every
``~write_period_s`` s of ROS time and at shutdown). The JSON holds per topic the messages, bytes,
and bytes per second over the time from the first to the last message of any topic.
"""
import dataclasses
import json
import threading
from typing import List

import rospy

from v2x_perception.node_runner import config_from_params, run_node


@dataclasses.dataclass
class TopicBandwidthConfig:
    """The node's private parameters (field = parameter name), checked at start."""

    topics: List[str] = dataclasses.field(default_factory=list)
    output: str = ""
    write_period_s: float = 1.0

    def __post_init__(self):
        if not self.topics:
            raise ValueError("~topics must be a non-empty list of topic names")
        if not self.output:
            raise ValueError("~output (a JSON file name) is required")
        if not self.write_period_s > 0.0:
            raise ValueError("~write_period_s must be > 0, got %r" % self.write_period_s)


class TopicBandwidth:
    def __init__(self):
        cfg = config_from_params(TopicBandwidthConfig)
        topics = cfg.topics
        self.output = cfg.output
        self.lock = threading.Lock()
        self.counts = {t: [0, 0] for t in topics}  # messages, bytes
        self.first = self.last = None
        # AnyMsg: the serialised bytes as received, nothing is deserialised.
        self.subs = [rospy.Subscriber(t, rospy.AnyMsg, self._on_message, callback_args=t, queue_size=100)
                     for t in topics]
        rospy.Timer(rospy.Duration(cfg.write_period_s), lambda _e: self.write())
        rospy.on_shutdown(self.write)

    def _on_message(self, msg, topic):
        now = rospy.Time.now().to_sec()
        with self.lock:
            c = self.counts[topic]
            c[0] += 1
            c[1] += len(msg._buff)
            self.first = now if self.first is None else self.first
            self.last = now

    def report(self):
        with self.lock:
            span = (self.last - self.first) if self.first is not None else 0.0
            topics = {t: {"messages": n, "bytes": b, "bytes_per_s": b / span if span > 0 else None}
                      for t, (n, b) in self.counts.items()}
        total = sum(t["bytes"] for t in topics.values())
        return {"duration_s": span, "topics": topics, "total_bytes": total,
                "total_bytes_per_s": total / span if span > 0 else None}

    def write(self):
        with open(self.output, "w") as f:
            json.dump(self.report(), f, indent=1, sort_keys=True)


def main():
    run_node("topic_bandwidth", TopicBandwidth)

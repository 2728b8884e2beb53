"""Bytes per second of ROS topics as a subscriber receives them (the serialised messages, what
TCPROS carries to an rviz over Wi-Fi), per second of ROS time (sim time in the demo).

Parameters (private): ``~topics`` (list of names), ``~output`` (JSON file, rewritten every
``~write_period_s`` s of ROS time and at shutdown). The JSON holds per topic the messages, bytes,
and bytes per second over the time from the first to the last message of any topic.
"""
import json
import threading

import rospy


class TopicBandwidth:
    def __init__(self):
        topics = rospy.get_param("~topics", None)
        if not isinstance(topics, list) or not topics:
            raise ValueError("~topics must be a non-empty list of topic names")
        self.output = rospy.get_param("~output", "")
        if not self.output:
            raise ValueError("~output (a JSON file name) is required")
        self.lock = threading.Lock()
        self.counts = {t: [0, 0] for t in topics}  # messages, bytes
        self.first = self.last = None
        # AnyMsg: the serialised bytes as received, nothing is deserialised.
        self.subs = [rospy.Subscriber(t, rospy.AnyMsg, self._on_message, callback_args=t, queue_size=100)
                     for t in topics]
        rospy.Timer(rospy.Duration(rospy.get_param("~write_period_s", 1.0)), lambda _e: self.write())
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
    from v2x_perception.node_runner import run_node
    run_node("topic_bandwidth", TopicBandwidth)

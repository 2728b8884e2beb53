"""Probe node for tests and the demo: prints one JSON line per received message.

Usage: ``python3 -c 'from v2x_perception.testing.probe_node import main; main()' __name:=probe
topic=Type ...`` with Type one of V2XObjectList, Advisory, SignalState, DiagnosticArray.
"""

import json
import sys
import time

import rospy


def _summary(topic, msg):
    rec = {'topic': topic, 't': time.time()}
    if hasattr(msg, 'header'):
        rec['stamp'] = msg.header.stamp.to_sec()
    kind = type(msg).__name__
    rec['type'] = kind
    if kind == 'V2XObjectList':
        rec['station_id'] = msg.station_id
        rec['frame_id'] = msg.header.frame_id
        rec['objects'] = [{'id': o.object_id, 'cls': o.classification,
                           'x': o.pose.pose.position.x, 'y': o.pose.pose.position.y,
                           'src': list(o.source_ids)} for o in msg.objects]
    elif kind == 'Advisory':
        rec.update(station_id=msg.station_id, action=msg.action, speed=msg.target_speed,
                   reason=msg.reason)
    elif kind == 'SignalState':
        rec.update(phase=msg.phase, reason=msg.reason, on=msg.pedestrians_on_crossing,
                   approaching=msg.pedestrians_approaching)
    elif kind == 'DiagnosticArray':
        rec['status'] = [{'name': s.name, 'level': ord(s.level) if isinstance(s.level, bytes)
                          else s.level, 'message': s.message,
                          'values': {kv.key: kv.value for kv in s.values}} for s in msg.status]
    return rec


def main():
    rospy.init_node('probe', anonymous=False)
    from diagnostic_msgs.msg import DiagnosticArray
    from v2x_perception.msg import Advisory, SignalState, V2XObjectList

    types = {'V2XObjectList': V2XObjectList, 'Advisory': Advisory, 'SignalState': SignalState,
             'DiagnosticArray': DiagnosticArray}
    subs = []
    for arg in rospy.myargv()[1:]:
        topic, _, kind = arg.partition('=')

        def cb(msg, topic=topic):
            sys.stdout.write(json.dumps(_summary(topic, msg)) + '\n')
            sys.stdout.flush()

        subs.append(rospy.Subscriber(topic, types[kind], cb, queue_size=50))
    rospy.spin()

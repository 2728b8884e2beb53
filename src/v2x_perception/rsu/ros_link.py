"""rospy side of the OBU<->RSU link shared by both bridge nodes: payload (de)serialisation,
segmentation of object lists, the receive thread, parameters and diagnostics.

Payloads are plain ROS 1 serialisations (genpy ``serialize``/``deserialize``, or the same bytes
from :mod:`.list_codec` where the RSU handles object lists as arrays); each envelope
carries the first 4 bytes of the message type's md5sum so a peer built with a different
message definition is rejected as ``bad_payload`` instead of being misread.
"""

import io
import math
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from v2x_perception.rsu import security
from v2x_perception.rsu.envelope import MsgType, Reason, SecurityPolicy
from v2x_perception.rsu.transport import SecureLink, UdpEndpoint


def message_classes():
    """ROS message class per :class:`MsgType` (imported late: needs the built workspace)."""
    from v2x_perception.msg import Advisory, SignalState, V2XObjectList

    return {MsgType.OBJECT_LIST_UP: V2XObjectList, MsgType.OBJECT_LIST_DOWN: V2XObjectList,
            MsgType.ADVISORY: Advisory, MsgType.SIGNAL_STATE: SignalState}


def type_hash(msg_class) -> int:
    return int(msg_class._md5sum[:8], 16)


def serialize(msg) -> bytes:
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


def deserialize(msg_class, data: bytes):
    msg = msg_class()
    msg.deserialize(data)
    return msg


def split_object_list(msg, max_payload_bytes: int):
    """Serialise a V2XObjectList into as few payloads as fit ``max_payload_bytes`` each.

    Every segment is a complete V2XObjectList (same header, ego and station) holding a share
    of the objects, so a receiver can use each one alone (CPM segmentation does the same).
    """
    whole = serialize(msg)
    if len(whole) <= max_payload_bytes:
        return [whole]
    objects = list(msg.objects)
    count = max(2, int(math.ceil(len(whole) / float(max_payload_bytes))))
    while count <= min(255, max(len(objects), 1)):
        size = int(math.ceil(len(objects) / float(count)))
        parts = []
        for k in range(0, len(objects), size):
            part = type(msg)(header=msg.header, station_id=msg.station_id,
                             station_type=msg.station_type, ego_pose=msg.ego_pose,
                             ego_velocity=msg.ego_velocity, objects=objects[k:k + size])
            parts.append(serialize(part))
        if all(len(p) <= max_payload_bytes for p in parts):
            return parts
        count += 1
    raise ValueError('object list of %d bytes cannot be split into 255 segments of %d bytes'
                     % (len(whole), max_payload_bytes))


def merge_object_lists(msgs):
    """The segments of one list as one V2XObjectList."""
    out = msgs[0]
    for m in msgs[1:]:
        out.objects.extend(m.objects)
    return out


def _param(name, default, kind):
    value = rospy.get_param(name, default)
    try:
        return kind(value)
    except (TypeError, ValueError):
        raise ValueError('parameter %s: expected %s, got %r' % (rospy.resolve_name(name),
                                                                 kind.__name__, value))


class LinkNode:
    """The secure UDP link of a bridge node: parameters, receive thread, diagnostics.

    Private parameters (see README): ``station_id``, ``bind_address``, ``port``,
    ``private_key``, ``trust_store``, ``require_signature``, ``max_age_s``, ``max_future_s``,
    ``replay_window``, ``max_datagram_bytes``, ``diagnostics_period_s``.

    :param name: diagnostics status name.
    :param handler: called as ``handler(msg_type, [decoded payloads], envelopes, addr)`` for
        every complete, authenticated, decoded list (from the receive thread).
    :param decoders: ``{MsgType: decode([segment payloads])}`` for types not to be deserialised
        into genpy messages (e.g. :func:`.list_codec.decode_lists`): the handler then gets
        ``[decode(payloads)]``; a decoder raises ValueError on bad payloads.
    """

    def __init__(self, name: str, handler, default_port: int = 0, decoders=None):
        self.name = name
        self.handler = handler
        self.decoders = dict(decoders or {})
        self.station_id = _param('~station_id', 0, int)
        if not 0 < self.station_id < 2 ** 32:
            raise ValueError('~station_id must be set to a station id in 1..2^32-1')
        bind = _param('~bind_address', '127.0.0.1', str)
        port = _param('~port', default_port, int)
        max_bytes = _param('~max_datagram_bytes', 65000, int)
        key_path = _param('~private_key', '', str)
        trust_path = _param('~trust_store', '', str)
        require = _param('~require_signature', True, bool)
        signer = security.Signer.from_file(key_path) if key_path else None
        if signer is None:
            rospy.logwarn('%s: no ~private_key: sending UNSIGNED datagrams (receivers that '
                          'require signatures will drop them)', name)
        trust = security.TrustStore.load(trust_path) if trust_path else security.TrustStore()
        if not len(trust) and require:
            rospy.logwarn('%s: empty trust store (~trust_store=%r): every datagram will be '
                          'rejected', name, trust_path)
        self.policy = SecurityPolicy(trust, own_station_id=self.station_id,
                                     require_signature=require,
                                     max_age_s=_param('~max_age_s', 2.0, float),
                                     max_future_s=_param('~max_future_s', 0.5, float),
                                     replay_window=_param('~replay_window', 256, int))
        self.endpoint = UdpEndpoint(bind, port, max_bytes)
        self.link = SecureLink(self.endpoint, self.station_id, signer, self.policy, max_bytes)
        self.classes = message_classes()
        self.hashes = {t: type_hash(c) for t, c in self.classes.items()}
        self.extra_counters = {}
        self._lock = threading.Lock()
        self._last_counters = {}
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=5)
        period = _param('~diagnostics_period_s', 1.0, float)
        self._diag_timer = rospy.Timer(rospy.Duration(period), self._publish_diagnostics)
        self._thread = threading.Thread(target=self._receive_loop, name='v2x-link-rx',
                                        daemon=True)
        rospy.loginfo('%s: station %d listening on %s:%d (udp), %d trusted station(s)', name,
                      self.station_id, *self.endpoint.address, len(trust))

    def start(self):
        self._thread.start()

    def count(self, key: str, n: int = 1):
        with self._lock:
            self.extra_counters[key] = self.extra_counters.get(key, 0) + n

    def send(self, msg_type: MsgType, msg, addr, destination_id: int = 0) -> bool:
        """Serialise (segmenting object lists) and send one ROS message; never raises."""
        try:
            if msg_type in (MsgType.OBJECT_LIST_UP, MsgType.OBJECT_LIST_DOWN):
                payloads = split_object_list(msg, self.link.max_payload_bytes)
            else:
                payloads = [serialize(msg)]
        except Exception as e:  # a bad message must not kill the node
            self.send_failed(msg_type, addr, e)
            return False
        return self.send_payloads(msg_type, payloads, addr, destination_id)

    def send_payloads(self, msg_type: MsgType, payloads, addr, destination_id: int = 0) -> bool:
        """Send already serialised payloads (the segments of one message); never raises."""
        try:
            if len(payloads) > 1:
                self.count('segmented_lists')
            return self.link.send(msg_type, payloads, addr, destination_id, self.hashes[msg_type])
        except Exception as e:  # a socket error must not kill the node
            self.send_failed(msg_type, addr, e)
            return False

    def broadcast(self, msg_type: MsgType, msg, addrs) -> int:
        """Send one message to every address as one signed datagram (destination 0); never
        raises; returns the number of successful sends."""
        try:
            return self.link.broadcast(msg_type, serialize(msg), addrs, self.hashes[msg_type])
        except Exception as e:
            self.send_failed(msg_type, addrs, e)
            return 0

    def send_failed(self, msg_type, addr, e):
        """Count (``send_failures``) and log a message that could not be sent."""
        self.count('send_failures')
        rospy.logwarn_throttle(5.0, '%s: cannot send %s to %s: %s' % (
            self.name, MsgType(msg_type).name, addr, e))

    def _on_reject(self, reason: Reason, detail: str, addr):
        rospy.logwarn_throttle(5.0, '%s: rejected datagram from %s:%d: %s %s' % (
            self.name, addr[0], addr[1], reason.value, detail))

    def _receive_loop(self):
        while not rospy.is_shutdown():
            try:
                for envelopes, addr in self.link.poll(0.1, self._on_reject):
                    self._dispatch(envelopes, addr)
            except Exception as e:  # never let the receive thread die
                self.count('receive_errors')
                rospy.logerr_throttle(5.0, '%s: receive error: %s' % (self.name, e))
                time.sleep(0.01)

    def _dispatch(self, envelopes, addr):
        msg_type = envelopes[0].msg_type
        cls = self.classes[msg_type]
        try:
            if any(e.type_hash not in (0, self.hashes[msg_type]) for e in envelopes):
                raise ValueError('message definition differs (type hash %08x, expected %08x)' % (
                    envelopes[0].type_hash, self.hashes[msg_type]))
            decode = self.decoders.get(msg_type)
            msgs = [decode([e.payload for e in envelopes])] if decode else [
                deserialize(cls, e.payload) for e in envelopes]
        except Exception as e:
            self.policy.count(Reason.BAD_PAYLOAD)
            rospy.logwarn_throttle(5.0, '%s: bad %s payload from station %d: %s' % (
                self.name, msg_type.name, envelopes[0].station_id, e))
            return
        self.handler(msg_type, msgs, envelopes, addr)

    def counters(self):
        c = self.policy.snapshot()
        with self._lock:
            c.update(self.extra_counters)
        c['sent_datagrams'] = self.link.sent_datagrams
        c['sent_bytes'] = self.link.sent_bytes
        c['send_errors'] = self.link.send_errors
        c['incomplete_lists'] = self.link.assembler.incomplete
        return c

    def _publish_diagnostics(self, _event=None, extra=None):
        counters = self.counters()
        rejected = {k: v for k, v in counters.items() if k in Reason._value2member_map_ and
                    k != Reason.ACCEPTED.value and v}
        new = {k: v - self._last_counters.get(k, 0) for k, v in rejected.items()
               if v - self._last_counters.get(k, 0) > 0}
        self._last_counters = dict(rejected)
        status = DiagnosticStatus(name='%s: v2x link' % self.name,
                                  hardware_id='station_%d' % self.station_id)
        status.level = DiagnosticStatus.WARN if new else DiagnosticStatus.OK
        status.message = ('rejected since last report: ' + ', '.join(
            '%s %d' % kv for kv in sorted(new.items()))) if new else 'ok'
        values = dict(counters)
        values.update(self.status_values())
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in sorted(values.items())]
        arr = DiagnosticArray()
        arr.header.stamp = rospy.Time.now()
        arr.status = [status]
        try:
            self.diag_pub.publish(arr)
        except rospy.ROSException:
            pass

    def status_values(self):
        """Node-specific diagnostics values (overridden by the nodes)."""
        return {}

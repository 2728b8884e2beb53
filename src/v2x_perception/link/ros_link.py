"""rospy side of the OBU<->RSU link shared by both bridge nodes: payload (de)serialisation,
the receive thread, parameters and diagnostics.

Payloads are ROS 1 serialisations: object lists as V2XCompactObjectList
(:mod:`.compact_codec`, converted from and to the V2XObjectList of the ROS topics), advisories
and signal states by genpy. Each envelope carries the first 4 bytes of the payload type's
md5sum so a peer built with a different message definition is rejected as ``bad_payload``
instead of being misread.
"""

import dataclasses
import io
import threading
import time
from typing import List, Optional

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from v2x_perception.link import compact_codec, mqtt, security, tiles
from v2x_perception.link.envelope import MsgType, Reason, SecurityPolicy
from v2x_perception.link.link_process import LinkProcess
from v2x_perception.link.transport import SecureLink, UdpEndpoint, format_address
from v2x_perception.node_runner import config_from_dict


def message_classes():
    """ROS message class per :class:`MsgType` (imported late: needs the built workspace)."""
    from v2x_perception.msg import Advisory, SignalState, V2XCompactObjectList

    if V2XCompactObjectList._md5sum != compact_codec.MD5SUM:
        raise ValueError('msg/V2XCompactObjectList.msg (md5sum %s) differs from the layout '
                         'compact_codec implements (%s): update compact_codec' % (
                             V2XCompactObjectList._md5sum, compact_codec.MD5SUM))
    return {MsgType.OBJECT_LIST_UP: V2XCompactObjectList,
            MsgType.OBJECT_LIST_DOWN: V2XCompactObjectList, MsgType.ADVISORY: Advisory,
            MsgType.SIGNAL_STATE: SignalState}


#: Message types whose payloads are object lists (compact_codec; several segments possible).
LIST_TYPES = (MsgType.OBJECT_LIST_UP, MsgType.OBJECT_LIST_DOWN)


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


def preserialised(payload: bytes):
    """A serialised message for ``Publisher.publish`` (rospy sends the bytes as they are;
    header.seq stays as serialised)."""
    msg = rospy.AnyMsg()
    msg._buff = payload
    return msg


@dataclasses.dataclass
class LinkConfig:
    """The link's private parameters of a bridge node (field = parameter name; README), checked
    at start. ``port`` None: the node's default port."""

    station_id: int = 0
    bind_address: str = '127.0.0.1'
    port: Optional[int] = None
    max_datagram_bytes: int = 65000
    private_key: str = ''
    trust_store: str = ''
    require_signature: bool = True
    max_age_s: float = 2.0
    max_future_s: float = 0.5
    replay_window: int = 256
    diagnostics_period_s: float = 1.0
    # ERROR after this long without an accepted datagram (as the nodelets' "no input"); 0 = never.
    diagnostics_no_input_error_s: float = 0.0
    # 'udp' (direct, bind_address/port) or 'mqtt' (through the broker below; issue 22).
    transport: str = 'udp'
    broker_host: str = '127.0.0.1'
    broker_port: int = mqtt.DEFAULT_BROKER_PORT
    broker_username: str = ''
    broker_password_file: str = ''
    broker_tls_ca_file: str = ''
    broker_tls_cert_file: str = ''
    broker_tls_key_file: str = ''
    broker_keepalive_s: int = 10
    topic_prefix: str = 'v2x'
    # The areas this station works with: an RSU receives the vehicles' lists of these, a
    # vehicle sends to and receives from these (with tiles: an RSU's own tiles; a vehicle's areas
    # until its first list places it).
    areas: List[str] = dataclasses.field(default_factory=lambda: ['default'])
    # > 0: the areas are the tiles of this size of the global frame (link/tiles.py): an RSU owns
    # ~areas and serves the vehicles in them, a vehicle is served by the RSU of its home tile
    # and sends to every tile within share_radius_m [m].
    tile_size_m: float = 0.0
    tile_origin_m: List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    share_radius_m: float = 100.0

    def __post_init__(self):
        if not 0 < self.station_id < 2 ** 32:
            raise ValueError('~station_id must be set to a station id in 1..2^32-1')
        if self.port is not None and not 0 <= self.port < 65536:
            raise ValueError('~port must be in 0..65535, got %r' % self.port)
        if not 0 < self.max_datagram_bytes <= 65507:
            raise ValueError('~max_datagram_bytes must be in 1..65507, got %r' % self.max_datagram_bytes)
        if not (self.max_age_s > 0.0 and self.max_future_s >= 0.0 and self.replay_window > 0):
            raise ValueError('~max_age_s must be > 0, ~max_future_s >= 0, ~replay_window > 0')
        if not self.diagnostics_period_s > 0.0 or self.diagnostics_no_input_error_s < 0.0:
            raise ValueError('~diagnostics_period_s must be > 0, ~diagnostics_no_input_error_s >= 0')
        if self.transport not in ('udp', 'mqtt'):
            raise ValueError("~transport must be 'udp' or 'mqtt', got %r" % self.transport)
        p = self.topic_prefix
        if not p or any(c in p for c in '+#') or p.startswith('/') or p.endswith('/'):
            raise ValueError("~topic_prefix must be MQTT topic levels without '+', '#' or a "
                             "leading/trailing '/', got %r" % p)
        if not self.areas or any(not a or any(c in a for c in '+#/') for a in self.areas):
            raise ValueError("~areas must be one or more topic levels without '+', '#' or '/', got %r"
                             % self.areas)
        if self.transport == 'mqtt':
            self.broker()  # its checks (port, keepalive, files)
        if self.tile_size_m:
            if self.transport != 'mqtt':
                raise ValueError('~tile_size_m needs ~transport mqtt')
            if len(self.tile_origin_m) != 2:
                raise ValueError('~tile_origin_m must be [x, y], got %r' % self.tile_origin_m)
            self.tiles()
            if not 0.0 <= self.share_radius_m <= 50.0 * self.tile_size_m:
                raise ValueError('~share_radius_m must be in [0, 50 ~tile_size_m], got %r' % self.share_radius_m)

    def tiles(self):
        """The tile grid, or None without tiles."""
        return tiles.TileGrid(self.tile_size_m, *self.tile_origin_m) if self.tile_size_m else None

    def broker(self) -> mqtt.BrokerConfig:
        return mqtt.BrokerConfig(
            host=self.broker_host, port=self.broker_port, username=self.broker_username,
            password_file=self.broker_password_file, tls_ca_file=self.broker_tls_ca_file,
            tls_cert_file=self.broker_tls_cert_file, tls_key_file=self.broker_tls_key_file,
            keepalive_s=self.broker_keepalive_s)

    def subscriptions(self, role: str, areas=None) -> List[str]:
        """The topics a station receives on: an RSU the vehicles' lists of its areas, a vehicle
        what the RSUs send it."""
        areas = self.areas if areas is None else areas
        if role == 'rsu':
            return [mqtt.up_topic(self.topic_prefix, a, '+') for a in areas]
        return [mqtt.down_topic(self.topic_prefix, a, self.station_id) for a in areas]


class _InProcessBackend:
    """Sends from this process; a receive thread delivers what arrives (the OBU's link)."""

    def __init__(self, link: SecureLink, receive_loop):
        self.link = link
        self.thread = threading.Thread(target=receive_loop, name='v2x-link-rx', daemon=True)

    def start(self):
        self.thread.start()

    def send(self, msg_type, payloads, addr, destination_id, type_hash) -> bool:
        return self.link.send(msg_type, payloads, addr, destination_id, type_hash)

    def send_lists(self, msg_type, head, records, sources, max_payload, receivers, type_hash,
                   send_payloads, failed) -> int:
        sent = 0
        for addr, destination, (a, b) in receivers:
            try:
                payloads = compact_codec.encode_segments(head, records, sources, max_payload, range(a, b))
            except ValueError as e:
                failed(addr, e)
                continue
            sent += send_payloads(msg_type, payloads, addr, destination)  # counts and never raises
        return sent

    def broadcast(self, msg_type, payload, addrs, type_hash) -> int:
        return self.link.broadcast(msg_type, payload, addrs, type_hash)


class _ChildProcessBackend:
    """The link process (:mod:`.link_process`) receives, verifies, signs and sends; the owner
    collects with :meth:`LinkNode.drain` (the RSU's link)."""

    def __init__(self, process: LinkProcess):
        self.process = process

    def start(self):
        pass  # the child runs from its construction

    def _handed(self, ok: bool):
        if not ok:
            raise OSError('link process down')

    def send(self, msg_type, payloads, addr, destination_id, type_hash) -> bool:
        self._handed(self.process.send(msg_type, payloads, addr, destination_id, type_hash))
        return True

    def send_lists(self, msg_type, head, records, sources, max_payload, receivers, type_hash,
                   send_payloads, failed) -> int:
        # The child encodes, signs and sends them, and counts its own failures.
        self._handed(self.process.send_lists(msg_type, head, records, sources, max_payload, receivers,
                                             type_hash))
        return len(receivers)

    def broadcast(self, msg_type, payload, addrs, type_hash) -> int:
        self._handed(self.process.broadcast(msg_type, payload, addrs, type_hash))
        return len(addrs)


class LinkNode:
    """The secure UDP link of a bridge node: parameters, receive thread (or the link process),
    diagnostics.

    Private parameters: :class:`LinkConfig` (README).

    :param name: diagnostics status name.
    :param handler: called as ``handler(msg_type, msg, envelopes, addr)`` for every complete,
        authenticated, decoded message: object lists (all segments) as one
        :class:`~.compact_codec.DecodedList`, the other types as genpy messages. Called from the
        receive thread, or with ``link_process`` from :meth:`drain`.
    :param link_process: receive, authenticate and sign and send in a child process
        (:mod:`.link_process`) instead of a thread; the owner calls :meth:`drain`.
    :param role: 'rsu' or 'obu': with ``~transport`` mqtt, what the station subscribes
        (:meth:`LinkConfig.subscriptions`).
    """

    def __init__(self, name: str, handler, default_port: int = 0,
                 link_process: bool = False, role: str = 'obu'):
        self.name = name
        self.handler = handler
        # The owning node warns about unknown names (its reader knows LinkConfig's): not twice.
        cfg, _ = config_from_dict(LinkConfig, rospy.get_param('~', {}), rospy.get_name())
        self.config = cfg
        self.role = role
        self.station_id = cfg.station_id
        port = default_port if cfg.port is None else cfg.port
        max_bytes, key_path, trust_path = cfg.max_datagram_bytes, cfg.private_key, cfg.trust_store
        require = cfg.require_signature
        signer = security.Signer.from_file(key_path) if key_path else None
        if signer is None:
            rospy.logwarn('%s: no ~private_key: sending UNSIGNED datagrams (receivers that '
                          'require signatures will drop them)', name)
        trust = security.TrustStore.load(trust_path) if trust_path else security.TrustStore()
        if not len(trust) and require:
            rospy.logwarn('%s: empty trust store (~trust_store=%r): every datagram will be '
                          'rejected', name, trust_path)
        policy = dict(own_station_id=self.station_id, require_signature=require, max_age_s=cfg.max_age_s,
                      max_future_s=cfg.max_future_s, replay_window=cfg.replay_window)
        self.policy = SecurityPolicy(trust, **policy)
        self.mqtt = cfg.transport == 'mqtt'
        child_mqtt = None
        if not self.mqtt:
            self.endpoint = UdpEndpoint(cfg.bind_address, port, max_bytes)
        elif link_process:  # the child holds the broker connection
            self.endpoint = None
            child_mqtt = {'broker': dataclasses.asdict(cfg.broker()),
                          'subscriptions': cfg.subscriptions(role)}
        else:
            self.endpoint = mqtt.MqttEndpoint(cfg.broker(), cfg.subscriptions(role), max_bytes)
            rospy.on_shutdown(self.endpoint.close)
        self.link = SecureLink(self.endpoint, self.station_id, signer, self.policy, max_bytes)
        self.classes = message_classes()
        self.hashes = {t: type_hash(c) for t, c in self.classes.items()}
        self.process = None
        self._remote_counters = {}
        if link_process:
            self.process = LinkProcess(self.endpoint, trust_path, policy, max_bytes,
                                       {t: self.hashes[t] for t in LIST_TYPES},
                                       self.station_id, key_path, mqtt=child_mqtt)
            rospy.on_shutdown(self.process.close)
        self.extra_counters = {}
        self._lock = threading.Lock()
        self._last_counters = {}
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=5)
        period = cfg.diagnostics_period_s
        self.no_input_error_s = cfg.diagnostics_no_input_error_s
        self._last_accepted = (0, time.monotonic())
        self._diag_timer = rospy.Timer(rospy.Duration(period), self._publish_diagnostics)
        # One interface, two backends: in this process (a receive thread) or in the link process.
        self.backend = (_ChildProcessBackend(self.process) if self.process is not None else
                        _InProcessBackend(self.link, self._receive_loop))
        if self.mqtt:
            rospy.loginfo('%s: station %d on the MQTT broker %s:%d, topics %s, %d trusted station(s)',
                          name, self.station_id, cfg.broker_host, cfg.broker_port,
                          cfg.subscriptions(role), len(trust))
        else:
            rospy.loginfo('%s: station %d listening on %s:%d (udp), %d trusted station(s)', name,
                          self.station_id, *self.endpoint.address, len(trust))

    def uplink_addresses(self, udp_address, areas=None):
        """Where a vehicle sends its lists: the RSU's UDP address, or with MQTT its up topic
        of each area (``areas``, default ``~areas``)."""
        if not self.mqtt:
            return [udp_address]
        cfg = self.config
        return [mqtt.address(mqtt.up_topic(cfg.topic_prefix, a, self.station_id))
                for a in (cfg.areas if areas is None else areas)]

    def set_areas(self, areas):
        """With MQTT, in this process: receive the messages of ``areas`` from now on."""
        if self.mqtt and self.endpoint is not None:
            self.endpoint.set_subscriptions(self.config.subscriptions(self.role, areas))

    def start(self):
        self.backend.start()

    def drain(self):
        """With ``link_process``: deliver everything received up to now."""
        try:
            # Each answer is delivered as it is read: the older ones (asked for during the
            # last cycle) while the child still builds the newest.
            for items, columns, counters, rejects in self.process.answers():
                self._remote_counters = counters
                for reason, detail, addr in rejects:
                    if reason == 'send_failure':
                        rospy.logwarn_throttle(5.0, '%s: cannot send to %s: %s' % (
                            self.name, addr, detail))
                    elif reason not in Reason._value2member_map_:  # receive_error
                        rospy.logerr_throttle(5.0, '%s: %s from %s: %s' % (
                            self.name, reason, addr, detail))
                    else:
                        self._on_reject(Reason(reason), detail, addr)
                lists = [(e, p) for e, _, p in items if p is not None]
                try:  # the station column is the authenticated sender of each list
                    decoded = iter(compact_codec.decode_columns(
                        [p for _, p in lists], columns, [e[0].station_id for e, _ in lists]))
                except ValueError as e:
                    self.count('receive_errors')
                    rospy.logerr_throttle(5.0, '%s: %s' % (self.name, e))
                    continue
                for envelopes, addr, p in items:
                    if p is None:
                        self._dispatch(envelopes, addr)
                    else:
                        self._deliver(envelopes[0].msg_type, next(decoded), envelopes, addr)
        except RuntimeError as e:
            if self.process.closed:  # shutting down
                return
            self.count('receive_errors')
            rospy.logerr_throttle(5.0, '%s: %s' % (self.name, e))

    def prefetch(self):
        """With ``link_process``: have the lists received up to now ready for the next
        :meth:`drain` (the child prepares them meanwhile)."""
        self.process.request()

    def wait_for_arrival(self, timeout_s: float) -> bool:
        """With ``link_process``: wait up to ``timeout_s`` until a message has been received
        (the next :meth:`drain` delivers it); False on timeout."""
        self.process.request_arrival()
        return self.process.answer_ready(timeout_s)

    def count(self, key: str, n: int = 1):
        with self._lock:
            self.extra_counters[key] = self.extra_counters.get(key, 0) + n

    def send(self, msg_type: MsgType, msg, addr, destination_id: int = 0) -> bool:
        """Serialise and send one ROS message (object lists: a V2XObjectList, sent compact and
        segmented where needed); never raises."""
        try:
            if msg_type in LIST_TYPES:
                payloads, bad_ids = compact_codec.from_msg(msg, self.link.max_payload_bytes)
                if bad_ids:
                    self.count('source_ids_left_out', bad_ids)
                    rospy.logwarn_throttle(10.0, '%s: %d source_ids are not "station:object" '
                                           'and were left out' % (self.name, bad_ids))
            else:
                payloads = [serialize(msg)]
        except Exception as e:  # a bad message must not kill the node
            self.send_failed(msg_type, addr, e)
            return False
        return self.send_payloads(msg_type, payloads, addr, destination_id)

    def send_payloads(self, msg_type: MsgType, payloads, addr, destination_id: int = 0) -> bool:
        """Send already serialised payloads (the segments of one message); never raises.
        With ``link_process`` True means handed to the child (which counts its failures)."""
        try:
            if len(payloads) > 1:
                self.count('segmented_lists')
            return self.backend.send(msg_type, payloads, addr, destination_id, self.hashes[msg_type])
        except Exception as e:  # a socket error must not kill the node
            self.send_failed(msg_type, addr, e)
            return False

    def send_lists(self, msg_type: MsgType, head: bytes, records, sources, receivers) -> int:
        """The compact object lists of several receivers at once: receiver ``(addr,
        destination_id, (a, b))`` gets ``records[a:b]`` (:func:`~.compact_codec.encode_segments`
        after ``head``). With ``link_process`` the child encodes, signs and sends them and
        counts its failures. Returns the number of lists sent or handed over; never raises."""
        try:
            return self.backend.send_lists(msg_type, head, records, sources, self.link.max_payload_bytes,
                                           receivers, self.hashes[msg_type], self.send_payloads,
                                           lambda addr, e: self.send_failed(msg_type, addr, e))
        except Exception as e:
            self.send_failed(msg_type, [r[0] for r in receivers], e)
            return 0

    def broadcast(self, msg_type: MsgType, msg, addrs) -> int:
        """Send one message to every address as one signed datagram (destination 0); never
        raises; returns the number of successful sends."""
        try:
            return self.backend.broadcast(msg_type, serialize(msg), addrs, self.hashes[msg_type])
        except Exception as e:
            self.send_failed(msg_type, addrs, e)
            return 0

    def send_failed(self, msg_type, addr, e):
        """Count (``send_failures``) and log a message that could not be sent."""
        self.count('send_failures')
        rospy.logwarn_throttle(5.0, '%s: cannot send %s to %s: %s' % (
            self.name, MsgType(msg_type).name, addr, e))

    def _on_reject(self, reason: Reason, detail: str, addr):
        rospy.logwarn_throttle(5.0, '%s: rejected datagram from %s: %s %s' % (
            self.name, format_address(addr), reason.value, detail))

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
            if msg_type in LIST_TYPES:
                msg = compact_codec.decode_lists([e.payload for e in envelopes],
                                                 envelopes[0].station_id)
            elif len(envelopes) != 1:
                raise ValueError('%d segments' % len(envelopes))
            else:
                msg = deserialize(cls, envelopes[0].payload)
        except Exception as e:
            self.policy.count(Reason.BAD_PAYLOAD)
            rospy.logwarn_throttle(5.0, '%s: bad %s payload from station %d: %s' % (
                self.name, msg_type.name, envelopes[0].station_id, e))
            return
        self._deliver(msg_type, msg, envelopes, addr)

    def _deliver(self, msg_type, msg, envelopes, addr):
        if msg_type in LIST_TYPES and msg.dropped:
            self.count('non_finite_objects', msg.dropped)
            rospy.logwarn_throttle(5.0, '%s: station %d sent %d objects with a non-finite '
                                   'state; left out' % (self.name, envelopes[0].station_id,
                                                         msg.dropped))
        self.handler(msg_type, msg, envelopes, addr)

    def counters(self):
        c = self.policy.snapshot()
        c.update(incomplete_lists=self.link.assembler.incomplete,
                 expired_lists=self.link.assembler.expired,
                 over_budget_lists=self.link.assembler.over_budget,
                 receive_errors=self.link.receive_errors,
                 sent_datagrams=self.link.sent_datagrams, sent_bytes=self.link.sent_bytes,
                 send_errors=self.link.send_errors)
        if self.mqtt and self.endpoint is not None:
            c.update(self.endpoint.snapshot())
        with self._lock:
            extra = dict(self.extra_counters)
        for counts in (self._remote_counters, extra):  # the link process's, this process's
            for k, v in counts.items():
                c[k] = c.get(k, 0) + v
        return c

    def _publish_diagnostics(self, _event=None, extra=None):
        counters = self.counters()
        rejected = {k: v for k, v in counters.items() if k in Reason._value2member_map_ and
                    k != Reason.ACCEPTED.value and v}
        new = {k: v - self._last_counters.get(k, 0) for k, v in rejected.items()
               if v - self._last_counters.get(k, 0) > 0}
        self._last_counters = dict(rejected)
        status = DiagnosticStatus(name='%s: v2x link' % self.name.lstrip('/'),  # as diagnostic_updater names it
                                  hardware_id='station_%d' % self.station_id)
        problems = ['rejected since last report: ' + ', '.join('%s %d' % kv for kv in sorted(new.items()))] \
            if new else []
        status.level = DiagnosticStatus.WARN if new else DiagnosticStatus.OK
        accepted, since = counters.get(Reason.ACCEPTED.value, 0), time.monotonic()
        if accepted != self._last_accepted[0]:
            self._last_accepted = (accepted, since)
        silent_s = since - self._last_accepted[1]
        if self.mqtt and not counters.get('broker_connected', 0):
            status.level = max(status.level, DiagnosticStatus.WARN)
            problems.insert(0, 'not connected to the broker %s:%d' % (
                self.config.broker_host, self.config.broker_port))
        if self.no_input_error_s > 0.0 and silent_s >= self.no_input_error_s:
            status.level = DiagnosticStatus.ERROR
            problems.insert(0, 'no datagram accepted for %.0f s' % silent_s)
        status.message = '; '.join(problems) or 'ok'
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

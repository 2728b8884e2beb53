"""rospy roadside unit: receives every OBU's object list over the secure UDP link, fuses them,
sends each vehicle the objects in its range in its local frame plus an advisory, and drives
the crossing's signal. See the README section "rsu_node" for topics and parameters.
"""

import dataclasses
import gc
import math
import os
import threading
import time
from typing import Dict, List, Optional, Tuple

# Before numpy loads: idle BLAS threads spinning on the second core slow the fusion down.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import numpy as np  # noqa: E402
import rospy

from v2x_perception.link import compact_codec, mqtt
from v2x_perception.link.envelope import MsgType
from v2x_perception.rsu.fusion import Fuser, FusionConfig, StationStore
from v2x_perception.rsu.cycle import RsuCycle
from v2x_perception.rsu.polar_filter import RangeModel
from v2x_perception.rsu.recommender import (AdvisoryRepetition, Recommender,
                                            RecommenderConfig)
from v2x_perception.link.ros_link import LinkConfig, LinkNode, preserialised
from v2x_perception.link.transport import DEFAULT_PORT, parse_address
from v2x_perception.rsu.traffic_optimizer import SignalConfig, TrafficOptimizer
from v2x_perception.v2x import list_writer
from v2x_perception.v2x.objects import StationType
from v2x_perception.node_runner import config_from_params, run_node


@dataclasses.dataclass
class RsuNodeConfig:
    """The rsu_node's own private parameters (field = parameter name; the fusion/, signal/ and
    recommender/ sections have their configs, the link's parameters are LinkNode's), checked at
    start. ``range``: ``{default: {radius_m, fov_deg}, vehicles: {id: {...}}}``."""

    frame_id: str = 'map'
    vehicle_frame_id: str = 'base_link'
    include_ego_objects: bool = True
    exclude_self: bool = True
    send_signal_state: bool = True
    advisory_refresh_s: float = 1.0
    expiry_s: float = 1.0
    range: Dict[str, Optional[dict]] = dataclasses.field(default_factory=dict)
    obu_addresses: Dict[str, str] = dataclasses.field(default_factory=dict)
    crossing_polygon: List[Tuple[float, float]] = dataclasses.field(
        default_factory=lambda: list(SignalConfig.crossing_polygon))
    cycle_hz: float = 10.0
    cycle_on_arrival: bool = True
    min_cycle_interval_s: float = 0.02

    def __post_init__(self):
        if not self.cycle_hz > 0.0:
            raise ValueError('~cycle_hz must be > 0, got %r' % self.cycle_hz)
        if not 0.0 <= self.min_cycle_interval_s <= 1.0 / self.cycle_hz:
            raise ValueError('~min_cycle_interval_s must be in [0, 1 / ~cycle_hz]')
        if not self.frame_id or not self.vehicle_frame_id:
            raise ValueError('~frame_id and ~vehicle_frame_id must not be empty')


class RsuNode:
    def __init__(self):
        cfg = config_from_params(RsuNodeConfig, also_read_by=(LinkConfig,))
        self.frame_id = cfg.frame_id
        self.vehicle_frame_id = cfg.vehicle_frame_id
        self.include_ego = cfg.include_ego_objects
        exclude_self = cfg.exclude_self
        self.send_signal = cfg.send_signal_state
        self.advisories_due = AdvisoryRepetition(cfg.advisory_refresh_s)
        self.store = StationStore(cfg.expiry_s)
        fuser = Fuser(config_from_params(FusionConfig, '~fusion'))
        default = cfg.range.get('default') or {}
        self.default_range = RangeModel.from_degrees(default.get('radius_m', 50.0),
                                                     default.get('fov_deg', 360.0))
        self.ranges = {}
        for sid, r in (cfg.range.get('vehicles') or {}).items():
            self.ranges[int(sid)] = RangeModel.from_degrees(
                r.get('radius_m', self.default_range.radius_m),
                r.get('fov_deg', math.degrees(self.default_range.fov_rad)))
        self.static_addresses = {int(k): parse_address(v) for k, v in
                                 cfg.obu_addresses.items()}
        polygon = [tuple(p) for p in cfg.crossing_polygon]
        self.optimizer = TrafficOptimizer(config_from_params(
            SignalConfig, '~signal', crossing_polygon=polygon), start_s=rospy.Time.now().to_sec())
        recommender = Recommender(polygon, config_from_params(RecommenderConfig, '~recommender'))
        self.cycle = RsuCycle(fuser, self.optimizer, recommender, self._range, self.include_ego, exclude_self,
                              self.store.expiry_s)
        from v2x_perception.msg import Advisory, SignalState, V2XObjectList

        if V2XObjectList._md5sum != list_writer.MD5SUM:
            raise ValueError('msg/V2XObjectList.msg (md5sum %s) differs from the layout '
                             'list_writer implements (%s): update list_writer' % (
                                 V2XObjectList._md5sum, list_writer.MD5SUM))
        self.Advisory, self.SignalState = Advisory, SignalState
        self.fused_pub = rospy.Publisher('rsu/fused_objects', V2XObjectList, queue_size=2)
        self.signal_pub = rospy.Publisher('rsu/signal_state', SignalState, queue_size=2,
                                          latch=True)
        self.advisory_pub = rospy.Publisher('rsu/advisories', Advisory, queue_size=20)
        self._lock = threading.Lock()
        self.cycles = 0
        self.sent_lists = 0
        self.last_cycle_ms = 0.0
        self.missed_cycles = 0
        self.not_home = 0  # lists fused of vehicles another RSU serves (tiles)
        self.period_s = 1.0 / cfg.cycle_hz
        # A cycle as soon as a list arrives (not sooner than min_cycle_interval_s, nor than
        # twice the last cycle's duration, after the last one), and at least every period.
        self.on_arrival = cfg.cycle_on_arrival
        self.min_interval_s = cfg.min_cycle_interval_s
        self.source_ids = list_writer.SourceIdTails()
        # Receiving, verifying, signing and sending a hundred lists per cycle each way needs
        # a core of its own: the link runs in a child process.
        self.link = LinkNode(rospy.get_name(), self._on_receive, DEFAULT_PORT, link_process=True,
                             role='rsu')
        # With tiles: this RSU serves the vehicles whose home tile is one of its ~areas.
        self.tiles = self.link.config.tiles()
        self.own_tiles = set(self.link.config.areas)
        self.link.status_values = self._status_values
        self.link.start()
        self._loop_thread = threading.Thread(target=self._loop, name='rsu-cycle', daemon=True)
        self._loop_thread.start()
        # The modules and messages loaded so far live as long as the node: kept out of the
        # collector, a full collection scans only what the cycles allocate (up to 30 ms -> 5 ms).
        gc.freeze()

    def _on_receive(self, msg_type, olist, envelopes, addr):
        if msg_type != MsgType.OBJECT_LIST_UP:
            self.link.count('unexpected_type')
            rospy.logwarn_throttle(5.0, 'rsu: ignoring %s from station %d' % (
                msg_type.name, envelopes[0].station_id))
            return
        sid = envelopes[0].station_id
        if olist.station_id != sid:
            # The envelope's authenticated id wins; a mismatch hints at misconfiguration.
            self.link.count('station_id_mismatch')
            rospy.logwarn_throttle(5.0, 'rsu: list claims station %d inside an envelope signed '
                                   'by %d; using %d' % (olist.station_id, sid, sid))
        with self._lock:  # the objects' station column is already the envelope's id
            self.store.update(sid, olist.stamp_s, olist.ego, olist.objects,
                              rospy.Time.now().to_sec(), addr,
                              max(e.sequence for e in envelopes))

    def _range(self, sid):
        return self.ranges.get(sid, self.default_range)

    def _loop(self):
        """The cycles, on wall time (the RSU's clock is GNSS time, never a simulated one)."""
        period = self.period_s
        next_due = time.monotonic() + period
        last_start = -math.inf
        while not rospy.is_shutdown():
            if self.on_arrival:
                if self.link.wait_for_arrival(next_due - time.monotonic()):
                    gap = min(period, max(self.min_interval_s, 2e-3 * self.last_cycle_ms))
                    time.sleep(max(0.0, last_start + gap - time.monotonic()))
            else:
                time.sleep(max(0.0, next_due - time.monotonic()))
            if rospy.is_shutdown():
                break
            start = time.monotonic()
            try:
                self._run_cycle()
            except Exception as e:  # one bad cycle must not stop the RSU
                rospy.logerr_throttle(5.0, 'rsu: cycle failed: %s' % e)
            last_start, end = start, time.monotonic()
            if self.on_arrival:
                next_due = start + period
                self.missed_cycles += int((end - start) / period)
            else:
                next_due += period
                while next_due <= end:  # ticks skipped because the cycle overran
                    next_due += period
                    self.missed_cycles += 1

    def _run_cycle(self):
        wall = rospy.get_time()
        self.link.drain()
        now = rospy.Time.now()
        t = now.to_sec()
        with self._lock:
            self.store.expire(t)
            entries = [self.store.entries[s] for s in sorted(self.store.entries)]
            objects = self.store.all_objects(include_ego=self.include_ego)
        fused = self.cycle.fuse(objects, t)
        # Ask the receiver now and at the end of the cycle: each answer is prepared while this
        # cycle still works, so the next drain only waits for the last few ms (on arrival the
        # next cycle's wait asks instead).
        if not self.on_arrival:
            self.link.prefetch()
        signal = self.optimizer.step(t, fused.batch)
        signal_msg = self._signal_msg(now, signal)
        self.signal_pub.publish(signal_msg)
        # rsu/fused_objects is serialised straight from the arrays (list_writer).
        if self.fused_pub.get_num_connections():
            tails = self.source_ids.tails(fused.station, fused.object_id, fused.order,
                                          fused.starts)
            head = list_writer.write_head(now.secs, now.nsecs, self.frame_id,
                                          self.link.station_id, int(StationType.ROADSIDE_UNIT))
            self.fused_pub.publish(preserialised(list_writer.write(
                head, list_writer.fixed_records(fused.batch, tails.count), tails)))
        plan = self.cycle.plan(t, entries, fused, signal)
        head = compact_codec.encode_head(now.secs, now.nsecs, self.vehicle_frame_id,
                                         self.link.station_id, int(StationType.ROADSIDE_UNIT))
        receivers = []  # (address, station id, rows of its list in records)
        offsets, advice = plan.offsets, plan.advice
        for k, e in enumerate(entries):
            addr = (self._home_address(e) if self.tiles is not None else
                    self.static_addresses.get(e.station_id, e.address))
            if addr is None:
                continue
            receivers.append((addr, e.station_id, (offsets[k], offsets[k + 1])))
            if self.advisories_due.due(e.station_id, advice[k], t):
                adv = self._advisory_msg(now, e.station_id, advice[k], plan.vehicles[k][0],
                                         e.ego.yaw)
                self.advisory_pub.publish(adv)
                self.link.send(MsgType.ADVISORY, adv, addr, e.station_id)
        # One job for the link process, which segments, signs and sends every vehicle's list.
        self.sent_lists += self.link.send_lists(MsgType.OBJECT_LIST_DOWN, head, plan.records,
                                                plan.sources, receivers)
        self.advisories_due.forget_all_but([e.station_id for e in entries])
        if self.send_signal and receivers:
            # The same state for everyone: one signed datagram (destination 0) sent to all.
            self.link.broadcast(MsgType.SIGNAL_STATE, signal_msg, [r[0] for r in receivers])
        if not self.on_arrival:
            self.link.prefetch()
        self.cycles += 1
        self.last_cycle_ms = (rospy.get_time() - wall) * 1e3

    def _home_address(self, e):
        """The down topic of the vehicle's home tile if that is one of ours, else None (its home
        RSU serves it: one list per vehicle, whatever the tiles it sends to)."""
        try:
            home = self.tiles.tile_of(float(e.ego.position[0]), float(e.ego.position[1]))
        except ValueError:
            home = None
        if home not in self.own_tiles:
            self.not_home += 1
            return None
        cfg = self.link.config
        return mqtt.address(mqtt.down_topic(cfg.topic_prefix, home, e.station_id))

    def _signal_msg(self, stamp, s):
        msg = self.SignalState(phase=int(s.phase), remaining=s.remaining_s,
                               max_remaining=s.max_remaining_s, vehicle_red_in=s.vehicle_red_in_s,
                               vehicle_green_in=s.vehicle_green_in_s, elapsed=s.elapsed_s,
                               pedestrians_on_crossing=s.pedestrians_on_crossing,
                               pedestrians_approaching=s.pedestrians_approaching,
                               reason=s.reason)
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame_id
        return msg

    def _advisory_msg(self, stamp, sid, a, ego_pos, ego_yaw):
        msg = self.Advisory(station_id=sid, action=int(a.action),
                            target_speed=a.target_speed_mps,
                            distance_to_stop_line=a.distance_to_stop_line_m,
                            time_to_arrival=a.time_to_arrival_s, reason=a.reason)
        d = np.asarray(a.stop_point) - ego_pos
        c, s = math.cos(ego_yaw), math.sin(ego_yaw)
        if a.distance_to_stop_line_m >= 0:
            msg.stop_point.x, msg.stop_point.y = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        msg.header.stamp = stamp
        msg.header.frame_id = self.vehicle_frame_id
        return msg

    def _status_values(self):
        with self._lock:
            stations = sorted(self.store.entries)
            expired, ooo = self.store.expired, self.store.out_of_order
            kept = self.store.address_kept
        return {'stations': ' '.join(str(s) for s in stations) or '-',
                'station_count': len(stations), 'expired_stations': expired,
                'out_of_order_lists': ooo, 'address_kept': kept, 'cycles': self.cycles,
                'sent_object_lists': self.sent_lists, 'missed_cycles': self.missed_cycles,
                'last_cycle_ms': '%.1f' % self.last_cycle_ms, 'not_home_lists': self.not_home}


def main():
    run_node('rsu', RsuNode)

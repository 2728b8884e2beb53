"""Per-vehicle navigation advisories: PROCEED, SLOW_DOWN to a speed, or STOP before the line.

Model: the vehicle drives straight along its heading. The ray from the vehicle meets the
crossing polygon at distance ``s_in`` (entry) and ``s_out`` (exit); the stop line is
``stop_line_offset_m`` before the entry. At the current speed the vehicle occupies the
crossing during ``[s_in / v, (s_out + vehicle_length_m) / v]``, widened by ``time_margin_s``.

A pedestrian conflicts when its constant-velocity prediction is inside the crossing and
within ``corridor_half_width_m`` of the vehicle's path during that window (sampled every
``step_s`` up to ``horizon_s``). Decisions, most restrictive first:

1. Pedestrian conflict: SLOW_DOWN to ``s_in / t_clear`` (arrive after the crossing is clear)
   if that speed is at least ``min_advisory_speed_mps``, else STOP before the stop line.
2. Vehicle red at arrival (from the signal's ``vehicle_red_in_s`` / ``vehicle_green_in_s``):
   SLOW_DOWN to arrive at green, else STOP; on yellow a vehicle that cannot stop with
   ``comfortable_decel_mps2`` proceeds (dilemma zone).
3. Otherwise PROCEED.

Every advisory carries a human-readable reason, e.g. "pedestrian predicted on the crossing at
arrival in 3.2 s".
"""

import dataclasses
import enum
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.rsu.traffic_optimizer import Phase, SignalOutput, points_in_polygon
from v2x_perception.v2x.objects import ObjectClass


class Action(enum.IntEnum):
    """Advisory action (``Advisory.ACTION_*``)."""

    PROCEED = 0
    SLOW_DOWN = 1
    STOP = 2


@dataclasses.dataclass
class RecommenderConfig:
    stop_line_offset_m: float = 2.0  #: stop line before the crossing's entry edge [m]
    vehicle_length_m: float = 4.5  #: added to the exit distance [m]
    corridor_half_width_m: float = 2.5  #: lateral half width of the vehicle's path [m]
    time_margin_s: float = 1.0  #: widens the occupancy window on both sides [s]
    horizon_s: float = 10.0  #: pedestrian prediction horizon [s]
    step_s: float = 0.1  #: prediction sampling [s]
    min_advisory_speed_mps: float = 2.0  #: below this a SLOW_DOWN becomes a STOP [m/s]
    comfortable_decel_mps2: float = 2.5  #: for the yellow dilemma zone [m/s^2]
    standstill_speed_mps: float = 0.3  #: slower counts as standing [m/s]


@dataclasses.dataclass
class Advice:
    """One advisory (mirrors ``Advisory.msg``)."""

    action: Action
    target_speed_mps: float
    distance_to_stop_line_m: float  #: -1 if no crossing ahead
    time_to_arrival_s: float  #: at the current speed, -1 if none / standing
    reason: str
    stop_point: Tuple[float, float] = (0.0, 0.0)  #: stop line on the path, global frame [m]


def ray_polygon_intervals(origins, headings, polygon: np.ndarray):
    """(s_in, s_out) per ray: the least and greatest distance along ray ``k`` (from
    ``origins[k]``, direction ``headings[k]``) where it crosses ``polygon``'s edges; NaN where
    it crosses none. All rays at once."""
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    h = np.asarray(headings, dtype=float).reshape(-1).tolist()
    d = np.array([[math.cos(a) for a in h], [math.sin(a) for a in h]]).reshape(2, -1, 1)
    p1 = np.asarray(polygon, dtype=float)
    e = np.concatenate((p1[1:], p1[:1])) - p1  # edge k: vertex k -> vertex k + 1
    denom = d[0] * e[:, 1] - d[1] * e[:, 0]  # (rays, edges)
    wx, wy = p1[:, 0] - o[:, :1], p1[:, 1] - o[:, 1:]
    with np.errstate(divide='ignore', invalid='ignore'):
        s = (wx * e[:, 1] - wy * e[:, 0]) / denom  # along the ray
        u = (wx * d[1] - wy * d[0]) / denom  # along the edge
    hit = (np.abs(denom) > 1e-12) & (u >= 0) & (u <= 1)
    s_in = np.where(hit, s, np.inf).min(axis=1)
    s_out = np.where(hit, s, -np.inf).max(axis=1)
    none = ~hit.any(axis=1)
    s_in[none] = s_out[none] = np.nan
    return s_in, s_out


def ray_polygon_interval(origin, heading: float, polygon: np.ndarray
                         ) -> Optional[Tuple[float, float]]:
    """(s_in, s_out) distances along the ray where it crosses ``polygon``'s edges, or None."""
    s_in, s_out = ray_polygon_intervals([origin], [heading], polygon)
    return None if np.isnan(s_in[0]) else (float(s_in[0]), float(s_out[0]))


class Recommender:
    """Computes :class:`Advice` for one vehicle at a time (pure, deterministic)."""

    def __init__(self, crossing_polygon: Sequence[Tuple[float, float]],
                 config: Optional[RecommenderConfig] = None):
        self.polygon = np.asarray(crossing_polygon, dtype=float).reshape(-1, 2)
        self.config = config or RecommenderConfig()
        self._on_crossing = None  # (objects, times, points) of the last objects seen

    def _predicted_on_crossing(self, objects: ObjectBatch):
        """(t, position) of every predicted pedestrian position on the crossing; the same for
        every vehicle of a cycle, so computed once per ``objects`` batch."""
        cached = self._on_crossing
        if cached is not None and cached[0] is objects:
            return cached[1], cached[2]
        cfg = self.config
        t = np.arange(0.0, cfg.horizon_s + 1e-9, cfg.step_s)
        ped = np.flatnonzero(objects.cls == int(ObjectClass.PEDESTRIAN))
        # Only pedestrians that can reach the crossing's bounding box within the horizon.
        lo, hi = self.polygon.min(axis=0), self.polygon.max(axis=0)
        p, v = objects.pos[ped], objects.vel[ped]
        gap = np.hypot(*np.maximum(np.maximum(lo - p, p - hi), 0.0).T)
        ped = ped[gap <= np.hypot(v[:, 0], v[:, 1]) * t[-1] + 1e-9]
        pos = objects.pos[ped][None] + objects.vel[ped][None] * t[:, None, None]
        flat = pos.reshape(-1, 2)
        inside = points_in_polygon(flat, self.polygon)
        times = np.repeat(t, len(ped))[inside]
        self._on_crossing = (objects, times, flat[inside])
        return times, flat[inside]

    def _conflict_times(self, origin, heading, pedestrians: ObjectBatch) -> np.ndarray:
        """Times [s] at which some pedestrian is predicted on the crossing in the path."""
        times, points = self._predicted_on_crossing(pedestrians)
        rel = points - np.asarray(origin, dtype=float)
        lateral = np.abs(-math.sin(heading) * rel[:, 0] + math.cos(heading) * rel[:, 1])
        return np.unique(times[lateral <= self.config.corridor_half_width_m])

    def advise(self, ego_pos, ego_yaw: float, ego_speed: float, signal: Optional[SignalOutput],
               objects: ObjectBatch) -> Advice:
        return self._advise(ego_pos, ego_yaw, ego_speed, signal, objects,
                            ray_polygon_interval(ego_pos, ego_yaw, self.polygon))

    def advise_many(self, ego_positions, ego_yaws, ego_speeds, signal: Optional[SignalOutput],
                    objects: ObjectBatch) -> List[Advice]:
        """:meth:`advise` for many vehicles (the rays to the crossing computed at once)."""
        if not len(ego_yaws):
            return []
        s_in, s_out = ray_polygon_intervals(ego_positions, ego_yaws, self.polygon)
        return [self._advise(p, y, v, signal, objects, None if math.isnan(a) else (a, b))
                for p, y, v, a, b in zip(ego_positions, ego_yaws, ego_speeds, s_in.tolist(),
                                         s_out.tolist())]

    def _advise(self, ego_pos, ego_yaw, ego_speed, signal, objects, interval) -> Advice:
        cfg = self.config
        if interval is None or interval[1] < 0.0:
            # (A vehicle on the crossing always has an edge ahead: interval is not None.)
            return Advice(Action.PROCEED, ego_speed, -1.0, -1.0, 'crossing not ahead')
        if points_in_polygon(np.asarray(ego_pos).reshape(1, 2), self.polygon)[0]:
            # Stopping on the crossing helps nobody: clear it.
            return Advice(Action.PROCEED, ego_speed, -1.0, 0.0, 'on the crossing: clear it')
        s_in, s_out = max(interval[0], 0.0), interval[1]
        d_stop = s_in - cfg.stop_line_offset_m
        heading = np.array([math.cos(ego_yaw), math.sin(ego_yaw)])
        stop_point = tuple(float(v) for v in np.asarray(ego_pos) + heading * max(d_stop, 0.0))
        moving = ego_speed > cfg.standstill_speed_mps
        # A standing vehicle is judged as if it pulled away at the minimum advisory speed.
        v = ego_speed if moving else cfg.min_advisory_speed_mps
        t_arr = s_in / v
        t_exit = (s_out + cfg.vehicle_length_m) / v
        tta = t_arr if moving else -1.0

        conflicts = self._conflict_times(ego_pos, ego_yaw, objects)
        window = conflicts[(conflicts >= t_arr - cfg.time_margin_s) &
                           (conflicts <= t_exit + cfg.time_margin_s)]
        if len(window):
            # Clear once no conflict remains; never within the horizon -> no speed helps.
            clears = float(conflicts.max()) < cfg.horizon_s - cfg.step_s
            t_clear = float(conflicts.max()) + cfg.step_s + cfg.time_margin_s
            v_slow = s_in / t_clear if clears else 0.0
            when = 'pedestrian predicted on the crossing at arrival in %.1f s' % t_arr
            if moving and clears and cfg.min_advisory_speed_mps <= v_slow < ego_speed and \
                    d_stop > 0.0:
                return Advice(Action.SLOW_DOWN, v_slow, d_stop, tta,
                              '%s; slow to %.1f m/s to arrive after it has crossed (%.1f s)'
                              % (when, v_slow, t_clear), stop_point)
            return Advice(Action.STOP, 0.0, d_stop, tta, '%s; stop before the stop line' % when,
                          stop_point)
        if signal is not None and d_stop > -1.0:
            advice = self._signal_advice(signal, ego_speed, moving, v, d_stop, t_arr, tta,
                                         stop_point)
            if advice is not None:
                return advice
        return Advice(Action.PROCEED, ego_speed, d_stop, tta,
                      'no pedestrian predicted on the crossing at arrival%s; signal %s' % (
                          ' in %.1f s' % t_arr if moving else '',
                          signal.phase.name.lower() if signal else 'unknown'), stop_point)

    def _signal_advice(self, signal: SignalOutput, ego_speed, moving, v, d_stop, t_arr, tta,
                       stop_point) -> Optional[Advice]:
        cfg = self.config
        green_in = signal.vehicle_green_in_s
        red_in = signal.vehicle_red_in_s
        red_at_arrival = green_in > t_arr or (red_in <= t_arr and
                                              signal.phase != Phase.VEHICLE_GREEN)
        if signal.phase == Phase.VEHICLE_YELLOW and moving:
            stopping = ego_speed ** 2 / (2.0 * cfg.comfortable_decel_mps2)
            if stopping > d_stop:
                return Advice(Action.PROCEED, ego_speed, d_stop, tta,
                              'yellow: %.1f m to the stop line, cannot stop comfortably' % d_stop,
                              stop_point)
        if not red_at_arrival:
            return None
        if moving and green_in > 0.0:
            v_green = d_stop / green_in if d_stop > 0 else 0.0
            if cfg.min_advisory_speed_mps <= v_green < ego_speed:
                return Advice(Action.SLOW_DOWN, v_green, d_stop, tta,
                              'signal %s, vehicle green in %.1f s: slow to %.1f m/s to arrive '
                              'at green' % (signal.phase.name.lower(), green_in, v_green),
                              stop_point)
        return Advice(Action.STOP, 0.0, d_stop, tta,
                      'signal %s, vehicle green in %.1f s at the earliest: stop before the stop '
                      'line' % (signal.phase.name.lower(), green_in), stop_point)


class AdvisoryRepetition:
    """Which advisories to send this cycle: SLOW_DOWN and STOP every cycle (a lost one must not
    wait for its repetition); PROCEED when a vehicle's action or target speed (to 0.1 m/s)
    changed, and repeated every ``refresh_s`` (as event-driven V2X messages are), since 100
    vehicles x 10 Hz would otherwise be 1000 signed datagrams per second of the same advice.

    :param refresh_s: repetition period of an unchanged PROCEED [s]; 0 = every cycle.
    """

    def __init__(self, refresh_s: float = 1.0):
        self.refresh_s = refresh_s
        self._last: Dict[int, Tuple[Tuple[int, int], float]] = {}

    def due(self, station_id: int, advisory: Advice, now_s: float) -> bool:
        """True if ``advisory`` is to be sent to ``station_id`` now (and records it)."""
        key = (int(advisory.action), int(round(advisory.target_speed_mps * 10.0)))
        last = self._last.get(station_id)
        if advisory.action != Action.PROCEED or last is None or last[0] != key or \
                now_s - last[1] >= self.refresh_s:
            self._last[station_id] = (key, now_s)
            return True
        return False

    def forget_all_but(self, station_ids):
        """Drop the memory of vehicles not in ``station_ids`` (fell silent)."""
        if len(self._last) > len(station_ids):
            live = set(station_ids)
            self._last = {k: v for k, v in self._last.items() if k in live}

"""Pedestrian-phase control of the crossing's signal from the RSU's fused objects.

Phases (values equal ``msg/SignalState.msg``'s ``PHASE_*``)::

    VEHICLE_GREEN --(pedestrian demand, vehicle min green served)--> VEHICLE_YELLOW
    VEHICLE_YELLOW --(yellow_s)--> PEDESTRIAN_WALK
    PEDESTRIAN_WALK --(min green served and no pedestrian on/about to enter, or max green)-->
        PEDESTRIAN_CLEARANCE
    PEDESTRIAN_CLEARANCE --(clearance_s and nobody on the crossing, or max_clearance_s)-->
        VEHICLE_GREEN

"On the crossing": a pedestrian's fused position is inside the crossing polygon. "About to
enter": its constant-velocity prediction is inside the polygon within ``lookahead_s`` (sampled
every ``lookahead_step_s``). The walk phase is held while either holds (up to
``ped_max_green_s``), so a pedestrian seen by any vehicle keeps the crossing protected.
Without pedestrian demand vehicle green lasts indefinitely (``max_remaining_s`` = -1).
"""

import dataclasses
import enum
from typing import Optional, Sequence, Tuple

import numpy as np

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.v2x.objects import ObjectClass


class Phase(enum.IntEnum):
    """Signal phase (``SignalState.PHASE_*``)."""

    VEHICLE_GREEN = 0  #: vehicles may go, pedestrians wait
    VEHICLE_YELLOW = 1  #: vehicles stop if they safely can
    PEDESTRIAN_WALK = 2  #: vehicles red, pedestrians may cross
    PEDESTRIAN_CLEARANCE = 3  #: vehicles red, pedestrians must not start crossing


#: Phases in which vehicles must stop before the stop line.
VEHICLE_RED = (Phase.PEDESTRIAN_WALK, Phase.PEDESTRIAN_CLEARANCE)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd ray casting, vectorised over points; ``polygon`` (K, 2), any orientation."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    x, y = pts[:, 0:1], pts[:, 1:2]
    x1, y1 = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return np.logical_xor.reduce(crosses & (x < x_at), axis=1)


@dataclasses.dataclass
class SignalConfig:
    """Timing of the crossing's signal [s] and the pedestrian prediction.

    :param crossing_polygon: the crossing (zebra) area, global frame, (x, y) [m] vertices.
    """

    crossing_polygon: Sequence[Tuple[float, float]] = ((-2.0, -4.0), (2.0, -4.0), (2.0, 4.0),
                                                       (-2.0, 4.0))
    veh_min_green_s: float = 6.0
    yellow_s: float = 3.0
    ped_min_green_s: float = 5.0
    ped_max_green_s: float = 30.0
    clearance_s: float = 2.0
    max_clearance_s: float = 10.0
    lookahead_s: float = 3.0
    lookahead_step_s: float = 0.25
    #: Pedestrians faster than this are not "walking into the crossing" (likely misclassified).
    max_pedestrian_speed_mps: float = 4.0


@dataclasses.dataclass
class SignalOutput:
    """What the optimizer decided this cycle (mirrors ``SignalState.msg``)."""

    phase: Phase
    remaining_s: float  #: earliest time until the phase may end with the current demand [s]
    max_remaining_s: float  #: latest time until the phase ends [s], -1: open-ended
    vehicle_red_in_s: float  #: earliest time until vehicles get red [s], 0: red now
    vehicle_green_in_s: float  #: earliest time until vehicles get green [s], 0: green now
    elapsed_s: float
    pedestrians_on_crossing: int
    pedestrians_approaching: int
    reason: str


class TrafficOptimizer:
    """Deterministic state machine; call :meth:`step` once per RSU cycle."""

    def __init__(self, config: Optional[SignalConfig] = None, start_s: float = 0.0,
                 phase: Phase = Phase.VEHICLE_GREEN):
        self.config = config or SignalConfig()
        self.polygon = np.asarray(self.config.crossing_polygon, dtype=float).reshape(-1, 2)
        if len(self.polygon) < 3:
            raise ValueError('crossing_polygon needs at least 3 vertices')
        self.phase = phase
        self.phase_start_s = start_s
        self.demand_since_s: Optional[float] = None

    def pedestrian_demand(self, fused: ObjectBatch) -> Tuple[int, int]:
        """(pedestrians on the crossing, pedestrians predicted to enter within the lookahead)."""
        cfg = self.config
        # Only pedestrians within reach of the crossing can be on it or enter it in time (the
        # speed limit bounds the distance): the other thousands are not stepped through.
        reach = cfg.max_pedestrian_speed_mps * cfg.lookahead_s
        lo, hi = self.polygon.min(axis=0) - reach, self.polygon.max(axis=0) + reach
        near = (fused.cls == int(ObjectClass.PEDESTRIAN)) & \
            np.all((fused.pos >= lo) & (fused.pos <= hi), axis=1)
        if not near.any():
            return 0, 0
        pos, vel = fused.pos[near], fused.vel[near]
        on = points_in_polygon(pos, self.polygon)
        speed = np.hypot(vel[:, 0], vel[:, 1])
        steps = np.arange(cfg.lookahead_step_s, cfg.lookahead_s + 1e-9, cfg.lookahead_step_s)
        future = pos[None] + vel[None] * steps[:, None, None]  # (steps, n, 2)
        will = points_in_polygon(future.reshape(-1, 2), self.polygon).reshape(len(steps), -1)
        approaching = ~on & will.any(axis=0) & (speed <= cfg.max_pedestrian_speed_mps)
        return int(on.sum()), int(approaching.sum())

    def _enter(self, phase: Phase, now_s: float):
        self.phase = phase
        self.phase_start_s = now_s

    def step(self, now_s: float, fused: ObjectBatch) -> SignalOutput:
        cfg = self.config
        on, approaching = self.pedestrian_demand(fused)
        demand = on + approaching > 0
        if demand and self.demand_since_s is None:
            self.demand_since_s = now_s
        elif not demand:
            self.demand_since_s = None
        elapsed = now_s - self.phase_start_s
        reason = ''
        if self.phase == Phase.VEHICLE_GREEN:
            if demand and elapsed >= cfg.veh_min_green_s:
                self._enter(Phase.VEHICLE_YELLOW, now_s)
                reason = 'pedestrian demand (%d on, %d approaching): ending vehicle green' % (
                    on, approaching)
        elif self.phase == Phase.VEHICLE_YELLOW:
            if elapsed >= cfg.yellow_s:
                self._enter(Phase.PEDESTRIAN_WALK, now_s)
                reason = 'yellow served: pedestrian walk'
        elif self.phase == Phase.PEDESTRIAN_WALK:
            if elapsed >= cfg.ped_max_green_s:
                self._enter(Phase.PEDESTRIAN_CLEARANCE, now_s)
                reason = 'pedestrian max green %.0f s reached' % cfg.ped_max_green_s
            elif elapsed >= cfg.ped_min_green_s and not demand:
                self._enter(Phase.PEDESTRIAN_CLEARANCE, now_s)
                reason = 'crossing empty and nobody approaching: clearance'
        elif self.phase == Phase.PEDESTRIAN_CLEARANCE:
            if elapsed >= cfg.max_clearance_s or (elapsed >= cfg.clearance_s and on == 0):
                self._enter(Phase.VEHICLE_GREEN, now_s)
                reason = 'crossing cleared: vehicle green' if on == 0 else \
                    'max clearance reached with %d pedestrian(s) on the crossing' % on
        elapsed = now_s - self.phase_start_s
        remaining, latest = self._remaining(elapsed, demand, on)
        if not reason:
            reason = self._hold_reason(on, approaching, elapsed)
        red_in, green_in = self._vehicle_times(remaining)
        return SignalOutput(self.phase, remaining, latest, red_in, green_in, elapsed, on,
                            approaching, reason)

    def _vehicle_times(self, remaining: float) -> Tuple[float, float]:
        """(earliest vehicle red, earliest vehicle green) from now [s]."""
        cfg = self.config
        if self.phase == Phase.VEHICLE_GREEN:
            return remaining + cfg.yellow_s, 0.0
        if self.phase == Phase.VEHICLE_YELLOW:
            return remaining, remaining + cfg.ped_min_green_s + cfg.clearance_s
        if self.phase == Phase.PEDESTRIAN_WALK:
            return 0.0, remaining + cfg.clearance_s
        return 0.0, remaining

    def _remaining(self, elapsed: float, demand: bool, on: int) -> Tuple[float, float]:
        cfg = self.config
        if self.phase == Phase.VEHICLE_GREEN:
            # Green ends only on demand, after the minimum green: open-ended otherwise.
            return max(cfg.veh_min_green_s - elapsed, 0.0), -1.0
        if self.phase == Phase.VEHICLE_YELLOW:
            r = max(cfg.yellow_s - elapsed, 0.0)
            return r, r
        if self.phase == Phase.PEDESTRIAN_WALK:
            latest = max(cfg.ped_max_green_s - elapsed, 0.0)
            earliest = latest if demand else max(cfg.ped_min_green_s - elapsed, 0.0)
            return earliest, latest
        latest = max(cfg.max_clearance_s - elapsed, 0.0)
        return (latest if on else max(cfg.clearance_s - elapsed, 0.0)), latest

    def _hold_reason(self, on: int, approaching: int, elapsed: float) -> str:
        if self.phase == Phase.PEDESTRIAN_WALK and on + approaching:
            return 'holding walk: %d pedestrian(s) on the crossing, %d about to enter' % (
                on, approaching)
        if self.phase == Phase.PEDESTRIAN_WALK:
            return 'walk minimum green'
        if self.phase == Phase.VEHICLE_GREEN and on + approaching:
            return 'pedestrian demand, serving vehicle minimum green'
        if self.phase == Phase.VEHICLE_GREEN:
            return 'no pedestrian demand'
        if self.phase == Phase.PEDESTRIAN_CLEARANCE and on:
            return 'clearance: %d pedestrian(s) still on the crossing' % on
        return self.phase.name.lower().replace('_', ' ')

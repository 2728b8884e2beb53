"""When the OBU sends its object list: ETSI CAM generation rules plus the CPM pedestrian rule.

CAM (EN 302 637-2 V1.3.2, section 6.1.3), checked every ``check_period_s`` (T_CheckCamGen, at most
T_GenCamMin):

1. at least ``min_interval_s`` (T_GenCamMin, 100 ms) since the last message, and since then the
   ego position moved by ``distance_threshold_m`` (4 m), the velocity heading changed by ``heading_threshold_deg``
   (4 deg) or the speed changed by ``speed_threshold_mps`` (0.5 m/s) or more: send now and set
   T_GenCam to the elapsed time;
2. otherwise send when T_GenCam has elapsed; after ``n_gen`` (N_GenCam, 3) such messages in a
   row T_GenCam returns to ``max_interval_s`` (T_GenCamMax, 1000 ms).

At constant speed ``v`` the 4 m rule dominates: an interval of ``4 / v`` clamped to 0.1..1 s, i.e.
about v/4 Hz (1 Hz at 10 km/h, ~3.5 Hz at 50 km/h, 10 Hz at 144 km/h).

The speed is the norm of the *whole* velocity vector and the heading is the direction of that
vector (both components): AutowareV2X's bug of comparing ``linear.x`` twice misses a sideways or
reversing change. Below ``heading_min_speed_mps`` the heading is undefined and not compared.

CPM (TS 103 324, VRU rule as in AutowareV2X/OpenCDA): when any pedestrian has gone
``pedestrian_max_unsent_s`` (500 ms) without being sent, all pedestrians are sent. A pedestrian
that was never sent counts from when it was first seen. The OBU always sends its full list, so a
pedestrian trigger sends the list (it does not change T_GenCam).
"""

import dataclasses
import math
from typing import Dict, Hashable, Iterable, List, Optional, Tuple

import numpy as np

_EPS = 1e-9


@dataclasses.dataclass
class RatePolicyConfig:
    """Thresholds of :class:`SendRatePolicy` (defaults: the ETSI values); the field names are
    the obu_node's parameter names."""

    min_interval_s: float = 0.1
    max_interval_s: float = 1.0
    distance_threshold_m: float = 4.0
    heading_threshold_deg: float = 4.0
    speed_threshold_mps: float = 0.5
    heading_min_speed_mps: float = 0.5
    n_gen: int = 3
    pedestrian_max_unsent_s: float = 0.5
    send_on_vru_update: bool = False

    def validate(self) -> "RatePolicyConfig":
        if not 0.0 < self.min_interval_s <= self.max_interval_s:
            raise ValueError("need 0 < min_interval_s <= max_interval_s, got %r, %r"
                             % (self.min_interval_s, self.max_interval_s))
        for name in ("distance_threshold_m", "heading_threshold_deg", "speed_threshold_mps",
                     "pedestrian_max_unsent_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError("%s must be > 0, got %r" % (name, getattr(self, name)))
        if self.n_gen < 1:
            raise ValueError("n_gen must be >= 1, got %r" % self.n_gen)
        return self


@dataclasses.dataclass(frozen=True)
class SendDecision:
    """Whether to send now, and why (``first``, ``distance``, ``heading``, ``speed``, ``timer``,
    ``pedestrian``, ``vru_update``)."""

    send: bool
    reasons: Tuple[str, ...] = ()


def _heading(v: np.ndarray) -> float:
    return math.atan2(v[1], v[0])


class SendRatePolicy:
    """Pure send-rate state machine; the caller supplies the time (ROS or simulated)."""

    def __init__(self, config: Optional[RatePolicyConfig] = None):
        self.config = (config or RatePolicyConfig()).validate()
        self.t_gen_s = self.config.max_interval_s
        self._last_t: Optional[float] = None
        self._last_pos = np.zeros(2)
        self._last_vel = np.zeros(2)
        self._timer_count = 0
        self._ped_ref: Dict[Hashable, float] = {}   # id -> last sent (or first seen) [s]
        self._ped_sent_meas: Dict[Hashable, float] = {}  # id -> measurement time last sent [s]

    @property
    def last_sent_s(self) -> Optional[float]:
        return self._last_t

    def decide(self, now_s: float, position, velocity,
               pedestrian_ids: Iterable[Hashable] = ()) -> SendDecision:
        """Evaluate the rules at ``now_s`` for the ego ``position`` (x, y) [m] and ``velocity``
        (vx, vy) [m/s] (any fixed frame) and the ids of the pedestrians in the list (or a dict
        ``{id: measurement time [s]}``, which ``send_on_vru_update`` needs)."""
        cfg = self.config
        peds = list(pedestrian_ids)
        measured = pedestrian_ids if isinstance(pedestrian_ids, dict) else {}
        for pid in list(self._ped_ref):
            if pid not in peds:
                del self._ped_ref[pid]          # gone: forget it
                self._ped_sent_meas.pop(pid, None)
        for pid in peds:
            self._ped_ref.setdefault(pid, now_s)
        if self._last_t is None:
            return SendDecision(True, ("first",))
        elapsed = now_s - self._last_t
        if elapsed < cfg.min_interval_s - _EPS:
            return SendDecision(False)
        pos = np.asarray(position, dtype=float)[:2]
        vel = np.asarray(velocity, dtype=float)[:2]
        reasons: List[str] = []
        # ">= threshold" (ETSI: "exceeds"): the difference has measure zero, but at exactly
        # 40 m/s = 144 km/h it makes the 100 ms interval deterministic instead of float noise.
        if np.linalg.norm(pos - self._last_pos) >= cfg.distance_threshold_m - _EPS:
            reasons.append("distance")
        speed, last_speed = float(np.linalg.norm(vel)), float(np.linalg.norm(self._last_vel))
        if abs(speed - last_speed) >= cfg.speed_threshold_mps - _EPS:
            reasons.append("speed")
        if min(speed, last_speed) >= cfg.heading_min_speed_mps:
            dh = math.remainder(_heading(vel) - _heading(self._last_vel), math.tau)
            if abs(math.degrees(dh)) >= cfg.heading_threshold_deg - _EPS:
                reasons.append("heading")
        if not reasons and elapsed >= self.t_gen_s - _EPS:
            reasons.append("timer")
        if any(now_s - t >= cfg.pedestrian_max_unsent_s - _EPS for t in self._ped_ref.values()):
            reasons.append("pedestrian")
        if cfg.send_on_vru_update and any(t > self._ped_sent_meas.get(pid, -math.inf)
                                          for pid, t in measured.items()):
            reasons.append("vru_update")
        return SendDecision(bool(reasons), tuple(reasons))

    def mark_sent(self, now_s: float, position, velocity, decision: SendDecision,
                  pedestrian_ids: Iterable[Hashable] = ()) -> None:
        """Record that the list was sent at ``now_s`` for ``decision``."""
        cfg = self.config
        reasons = set(decision.reasons)
        if reasons & {"distance", "speed", "heading"}:
            elapsed = now_s - self._last_t
            self.t_gen_s = min(max(elapsed, cfg.min_interval_s), cfg.max_interval_s)
            self._timer_count = 0
        elif "timer" in reasons:
            self._timer_count += 1
            if self._timer_count >= cfg.n_gen:
                self.t_gen_s = cfg.max_interval_s
                self._timer_count = 0
        self._last_t = now_s
        self._last_pos = np.asarray(position, dtype=float)[:2].copy()
        self._last_vel = np.asarray(velocity, dtype=float)[:2].copy()
        for pid in pedestrian_ids:
            self._ped_ref[pid] = now_s
        if isinstance(pedestrian_ids, dict):
            self._ped_sent_meas.update(pedestrian_ids)

    def step(self, now_s: float, position, velocity,
             pedestrian_ids: Iterable[Hashable] = ()) -> SendDecision:
        """:meth:`decide` and, if it says send, :meth:`mark_sent` (the sender sends everything)."""
        peds = pedestrian_ids if isinstance(pedestrian_ids, dict) else list(pedestrian_ids)
        decision = self.decide(now_s, position, velocity, peds)
        if decision.send:
            self.mark_sent(now_s, position, velocity, decision, peds)
        return decision


def simulate(track, duration_s: float, check_period_s: float = 0.02,
             config: Optional[RatePolicyConfig] = None, pedestrians=lambda t: ()):
    """Run the policy on ``track(t) -> (position, velocity)`` checked every ``check_period_s``.

    :returns: list of ``(time_s, reasons)`` of the sends.
    """
    policy = SendRatePolicy(config)
    sends = []
    n = int(round(duration_s / check_period_s))
    for k in range(n + 1):
        t = k * check_period_s
        pos, vel = track(t)
        d = policy.step(t, pos, vel, pedestrians(t))
        if d.send:
            sends.append((t, d.reasons))
    return sends


def steady_rate_hz(speed_mps: float, check_period_s: float = 0.02,
                   config: Optional[RatePolicyConfig] = None, duration_s: float = 20.0) -> float:
    """Steady-state send rate [Hz] driving straight at constant ``speed_mps``."""
    sends = simulate(lambda t: ((speed_mps * t, 0.0), (speed_mps, 0.0)), duration_s,
                     check_period_s, config)
    times = [t for t, _ in sends if t >= duration_s / 2.0]   # skip the start-up transient
    if len(times) < 2:
        return 0.0
    return (len(times) - 1) / (times[-1] - times[0])

"""OBU send-rate policy: ETSI CAM generation rules and the CPM pedestrian rule (pure)."""

import math

import numpy as np
import pytest

from v2x_perception.obu.rate_policy import (RatePolicyConfig, SendDecision, SendRatePolicy,
                                            simulate, steady_rate_hz)

KMH = 1.0 / 3.6


@pytest.mark.parametrize("speed_kmh, rate_hz", [
    (0.0, 1.0),        # T_GenCamMax
    (10.0, 1.0),       # 4 m take 1.44 s > 1 s
    (50.0, 1.0 / 0.30),  # 4 m in 0.288 s, seen at the next 20 ms check
    (144.0, 10.0),     # 4 m in exactly 0.1 s = T_GenCamMin
    (200.0, 10.0),     # clamped by T_GenCamMin
])
def test_steady_rate_at_speed(speed_kmh, rate_hz):
    assert steady_rate_hz(speed_kmh * KMH) == pytest.approx(rate_hz, rel=1e-6)


def test_rate_is_about_v_over_4_between_the_clamps():
    for v in (5.0, 8.0, 12.0, 20.0, 30.0):
        # Within one check period of the ideal 4 m / v interval.
        assert 1.0 / steady_rate_hz(v, check_period_s=0.01) == pytest.approx(4.0 / v, abs=0.0101)


def test_first_call_sends_and_min_interval_holds():
    p = SendRatePolicy()
    assert p.step(0.0, (0, 0), (0, 0)).reasons == ("first",)
    # A huge jump 50 ms later still waits for T_GenCamMin.
    assert not p.step(0.05, (100, 0), (30, 0)).send
    assert set(p.step(0.1, (100, 0), (30, 0)).reasons) == {"distance", "speed"}


def test_heading_trigger():
    omega = math.radians(20.0)     # 20 deg/s at 10 m/s: 4 deg after 0.2 s, 4 m only after 0.4 s

    def track(t):
        return (10.0 * t, 0.0), (10.0 * math.cos(omega * t), 10.0 * math.sin(omega * t))

    sends = simulate(track, 1.0, check_period_s=0.01)
    assert sends[1][0] == pytest.approx(0.2) and sends[1][1] == ("heading",)


def test_speed_trigger_forward():
    sends = simulate(lambda t: ((2.0 * t + 1.25 * t * t, 0.0), (2.0 + 2.5 * t, 0.0)), 1.0, 0.01)
    assert sends[1][0] == pytest.approx(0.2) and "speed" in sends[1][1]


def test_speed_trigger_uses_all_velocity_components():
    """A sideways (or reversing) speed change triggers: not only the forward component."""

    def track(t):
        vy = 1.0 if t >= 0.5 else 0.0
        return (0.0, vy * max(t - 0.5, 0.0)), (0.0, vy)

    sends = simulate(track, 0.9, 0.01)
    assert [(round(t, 3), r) for t, r in sends] == [(0.0, ("first",)), (0.5, ("speed",))]

    def reverse(t):   # forward 3 m/s to backward 3 m/s: |v| unchanged, heading flips 180 deg
        v = 3.0 if t < 0.5 else -3.0
        return (0.0, 0.0), (v, 0.0)

    sends = simulate(reverse, 0.9, 0.01)
    assert sends[1] == (pytest.approx(0.5), ("heading",))


def test_heading_ignored_at_standstill_noise():
    rng = np.random.default_rng(3)
    noise = {}

    def track(t):
        noise.setdefault(t, rng.normal(0.0, 0.05, 2))
        return (0.0, 0.0), noise[t]

    times = [t for t, _ in simulate(track, 3.0, 0.02)]
    assert times == pytest.approx([0.0, 1.0, 2.0, 3.0])


def test_t_gen_cam_follows_dynamic_interval_then_resets_after_n_gen():
    p = SendRatePolicy()
    p.step(0.0, (0, 0), (13.0, 0))
    d = p.step(0.3, (4.0, 0), (13.0, 0))
    assert d.reasons == ("distance",) and p.t_gen_s == pytest.approx(0.3)
    # The vehicle stops reporting motion (e.g. stuck position): timer CAMs every 0.3 s, 3 times,
    # then back to 1 s.
    sends = [0.3]
    t = 0.3
    while t < 4.5:
        t = round(t + 0.01, 10)
        if p.step(t, (4.0, 0), (13.0, 0)).send:
            sends.append(t)
    assert np.diff(sends) == pytest.approx([0.3, 0.3, 0.3, 1.0, 1.0, 1.0])


def test_pedestrian_rule_at_standstill():
    """Parked vehicle (1 Hz CAM) that sees pedestrians: the 500 ms rule sends at 2 Hz."""
    sends = simulate(lambda t: ((0, 0), (0, 0)), 2.0, 0.02, pedestrians=lambda t: (7, 8))
    assert [round(t, 3) for t, _ in sends] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert sends[1][1] == ("pedestrian",)


def test_pedestrian_first_seen_and_forgotten():
    def peds(t):
        return (1,) if 0.2 <= t < 1.5 else ()

    sends = simulate(lambda t: ((0, 0), (0, 0)), 3.0, 0.02, pedestrians=peds)
    times = [round(t, 3) for t, _ in sends]
    # First seen at 0.2 -> due at 0.7; sends at 1.2 (ped), then gone: 1 s timer from 1.2.
    assert times == [0.0, 0.7, 1.2, 2.2]


def test_pedestrian_rule_silent_when_fast_enough():
    sends = simulate(lambda t: ((13.89 * t, 0), (13.89, 0)), 3.0, 0.02, pedestrians=lambda t: (1,))
    assert all("pedestrian" not in r for _, r in sends[1:])


def test_vru_update_rule_sends_a_remeasured_pedestrian_at_once():
    """send_on_vru_update: a pedestrian measured again since its last send goes out at the next
    check (at most every min_interval_s); without a new measurement only the 500 ms rule."""
    cfg = RatePolicyConfig(send_on_vru_update=True)
    policy = SendRatePolicy(cfg)
    assert policy.step(0.0, (0, 0), (0, 0), {7: 0.0}).reasons == ("first",)
    assert not policy.step(0.05, (0, 0), (0, 0), {7: 0.04}).send   # within min_interval_s
    assert policy.step(0.2, (0, 0), (0, 0), {7: 0.04}).reasons == ("vru_update",)
    assert not policy.step(0.4, (0, 0), (0, 0), {7: 0.04}).send    # nothing new
    assert policy.step(0.7, (0, 0), (0, 0), {7: 0.04}).reasons == ("pedestrian",)
    assert policy.step(0.8, (0, 0), (0, 0), {7: 0.04, 9: 0.75}).reasons == ("vru_update",)
    # Off (the default, ETSI): the same measurements wait for the 500 ms rule.
    plain = SendRatePolicy(RatePolicyConfig())
    plain.step(0.0, (0, 0), (0, 0), {7: 0.0})
    assert not plain.step(0.2, (0, 0), (0, 0), {7: 0.15}).send
    assert plain.step(0.5, (0, 0), (0, 0), {7: 0.45}).reasons == ("pedestrian",)


def test_config_validation():
    with pytest.raises(ValueError):
        RatePolicyConfig(min_interval_s=2.0, max_interval_s=1.0).validate()
    with pytest.raises(ValueError):
        RatePolicyConfig(distance_threshold_m=0.0).validate()
    assert SendDecision(False).reasons == ()

"""Traffic optimizer (pedestrian phase hold/extend, min/max green) and the recommender."""

import math

import numpy as np

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.rsu.recommender import Action, Recommender, ray_polygon_interval
from v2x_perception.rsu.traffic_optimizer import (Phase, SignalConfig, TrafficOptimizer,
                                                  points_in_polygon)
from v2x_perception.v2x.objects import ObjectClass, V2XObject

# A zebra crossing 4 m wide (x in [-2, 2]) across a road 8 m wide (y in [-4, 4]).
CROSSING = [(-2.0, -4.0), (2.0, -4.0), (2.0, 4.0), (-2.0, 4.0)]


def peds(*states, cls=ObjectClass.PEDESTRIAN):
    """states: (x, y, vx, vy)."""
    return ObjectBatch.from_objects([V2XObject(i, 0.0, cls, 0.9, (x, y), np.eye(2) * 0.1, 0.0,
                                               (vx, vy)) for i, (x, y, vx, vy) in
                                     enumerate(states)], 1)


NONE = ObjectBatch.empty()


def test_points_in_polygon():
    pts = np.array([[0, 0], [1.99, 3.99], [2.01, 0], [0, -4.5], [-1.9, 0]])
    assert points_in_polygon(pts, np.array(CROSSING)).tolist() == [True, True, False, False, True]
    tri = np.array([[0, 0], [4, 0], [0, 4]])
    assert points_in_polygon(np.array([[1, 1], [3, 3]]), tri).tolist() == [True, False]


def test_pedestrian_demand_equals_stepping_every_pedestrian():
    """The reach prefilter drops no pedestrian that is on the crossing or can enter it."""
    cfg = SignalConfig(crossing_polygon=CROSSING)
    opt = TrafficOptimizer(cfg, start_s=0.0)
    steps = np.arange(cfg.lookahead_step_s, cfg.lookahead_s + 1e-9, cfg.lookahead_step_s)
    rng = np.random.default_rng(5)
    for _ in range(40):
        n = 300
        pos = rng.uniform(-25, 25, (n, 2))
        vel = rng.normal(0, 3, (n, 2))
        b = peds(*np.c_[pos, vel].tolist())
        b.cls[rng.random(n) < 0.2] = int(ObjectClass.VEHICLE)
        ped = b.cls == int(ObjectClass.PEDESTRIAN)
        p, v = b.pos[ped], b.vel[ped]
        on = points_in_polygon(p, np.array(CROSSING))
        future = (p[None] + v[None] * steps[:, None, None]).reshape(-1, 2)
        will = points_in_polygon(future, np.array(CROSSING)).reshape(len(steps), -1).any(axis=0)
        slow = np.hypot(v[:, 0], v[:, 1]) <= cfg.max_pedestrian_speed_mps
        assert opt.pedestrian_demand(b) == (int(on.sum()), int((~on & will & slow).sum()))


def run(opt, t0, t1, objects, dt=0.1):
    out, t = None, t0
    while t < t1 - 1e-9:
        t = round(t + dt, 6)
        out = opt.step(t, objects)
    return out, t


def test_signal_cycle_hold_and_extend():
    cfg = SignalConfig(crossing_polygon=CROSSING, veh_min_green_s=6, yellow_s=3,
                       ped_min_green_s=5, ped_max_green_s=20, clearance_s=2, max_clearance_s=8,
                       lookahead_s=3)
    opt = TrafficOptimizer(cfg, start_s=0.0)
    # No demand: vehicle green indefinitely.
    out, t = run(opt, 0.0, 10.0, NONE)
    assert out.phase == Phase.VEHICLE_GREEN and out.max_remaining_s == -1
    assert out.vehicle_green_in_s == 0.0
    # A pedestrian 2 m before the kerb walking in at 1 m/s: "about to enter" (2 s < 3 s).
    waiting = peds((0.0, -6.0, 0.0, 1.0))
    assert opt.pedestrian_demand(waiting) == (0, 1)
    assert opt.pedestrian_demand(peds((0.0, -6.0, 0.0, -1.0))) == (0, 0)  # walking away
    out = opt.step(10.1, waiting)
    assert out.phase == Phase.VEHICLE_YELLOW and 'demand' in out.reason
    out, t = run(opt, 10.1, 13.1, waiting)
    assert out.phase == Phase.PEDESTRIAN_WALK
    # While a pedestrian is on the crossing the walk phase is held past the min green ...
    on = peds((0.0, 0.0, 0.0, 0.0))
    out, t = run(opt, t, t + 10.0, on)
    assert out.phase == Phase.PEDESTRIAN_WALK and 'holding walk' in out.reason
    assert out.pedestrians_on_crossing == 1
    # ... but not beyond the max green.
    out, t = run(opt, t, 13.1 + 20.05, on)
    assert out.phase == Phase.PEDESTRIAN_CLEARANCE and 'still on the crossing' in out.reason
    # Clearance extends while someone is on the crossing, capped by max_clearance_s.
    out, t = run(opt, t, t + 5.0, on)
    assert out.phase == Phase.PEDESTRIAN_CLEARANCE
    out, t = run(opt, t, t + 3.1, on)
    assert out.phase == Phase.VEHICLE_GREEN


def test_walk_ends_after_min_green_when_empty():
    cfg = SignalConfig(crossing_polygon=CROSSING, ped_min_green_s=5, clearance_s=2)
    opt = TrafficOptimizer(cfg, start_s=0.0, phase=Phase.PEDESTRIAN_WALK)
    out, t = run(opt, 0.0, 4.9, NONE)
    assert out.phase == Phase.PEDESTRIAN_WALK and out.vehicle_green_in_s > 2.0
    out, t = run(opt, t, 5.1, NONE)
    assert out.phase == Phase.PEDESTRIAN_CLEARANCE
    out, t = run(opt, t, 7.2, NONE)
    assert out.phase == Phase.VEHICLE_GREEN


def green():
    return TrafficOptimizer(SignalConfig(crossing_polygon=CROSSING)).step(0.0, NONE)


def test_ray_polygon_interval():
    assert ray_polygon_interval((-20, 0), 0.0, np.array(CROSSING)) == (18.0, 22.0)
    assert ray_polygon_interval((-20, 0), math.pi, np.array(CROSSING)) == (-22.0, -18.0)
    assert ray_polygon_interval((-20, 10), 0.0, np.array(CROSSING)) is None


def test_recommender_proceed_slow_stop():
    rec = Recommender(CROSSING)
    ego, yaw = (-30.0, 0.0), 0.0  # 28 m before the crossing, driving +x
    # Nobody around: proceed.
    a = rec.advise(ego, yaw, 10.0, green(), NONE)
    assert a.action == Action.PROCEED and a.distance_to_stop_line_m == 26.0
    assert abs(a.time_to_arrival_s - 2.8) < 1e-9
    # A pedestrian walking across the lane now (in the crossing, heading +y at 1.4 m/s, at
    # y = -3): on the path during the vehicle's arrival window -> slow down or stop.
    a = rec.advise(ego, yaw, 10.0, green(), peds((0.0, -3.0, 0.0, 1.4)))
    assert a.action in (Action.SLOW_DOWN, Action.STOP)
    assert 'pedestrian predicted on the crossing at arrival in' in a.reason
    if a.action == Action.SLOW_DOWN:
        assert 2.0 <= a.target_speed_mps < 10.0
    # A pedestrian standing in the middle of the lane: cannot arrive after it clears -> STOP.
    a = rec.advise(ego, yaw, 10.0, green(), peds((0.0, 0.0, 0.0, 0.0)))
    assert a.action == Action.STOP and a.target_speed_mps == 0.0
    assert np.allclose(a.stop_point, (-4.0, 0.0))
    # A pedestrian far off the vehicle's lane does not matter; cars are not pedestrians.
    assert rec.advise(ego, yaw, 10.0, green(), peds((0.0, 30.0, 0.0, 0.0))).action == \
        Action.PROCEED
    assert rec.advise(ego, yaw, 10.0, green(), peds((0.0, 0.0, 0.0, 0.0),
                                                    cls=ObjectClass.VEHICLE)).action == \
        Action.PROCEED
    # Past the crossing: nothing to advise.
    assert rec.advise((10.0, 0.0), 0.0, 10.0, green(), NONE).reason == 'crossing not ahead'


def test_recommender_signal():
    rec = Recommender(CROSSING)
    opt = TrafficOptimizer(SignalConfig(crossing_polygon=CROSSING, ped_min_green_s=5,
                                        clearance_s=2), phase=Phase.PEDESTRIAN_WALK)
    walk = opt.step(0.0, NONE)  # vehicle green in 7 s at the earliest
    # Far away and fast: slow down to arrive at green.
    a = rec.advise((-80.0, 0.0), 0.0, 13.0, walk, NONE)
    assert a.action == Action.SLOW_DOWN and abs(a.target_speed_mps - 76.0 / 7.0) < 1e-6
    # Close: stop before the line.
    a = rec.advise((-10.0, 0.0), 0.0, 10.0, walk, NONE)
    assert a.action == Action.STOP and 'stop before the stop line' in a.reason
    # Standing at the line on red: keep standing.
    assert rec.advise((-4.5, 0.0), 0.0, 0.0, walk, NONE).action == Action.STOP


def test_advise_many_equals_advise_and_cached_crossing_prediction():
    """Many vehicles at once (rays computed together, the pedestrians' predicted positions on
    the crossing once per batch) give each vehicle the advice advise() gives it alone."""
    rng = np.random.default_rng(21)
    opt = TrafficOptimizer(SignalConfig(crossing_polygon=CROSSING))
    objects = peds(*[tuple(v) for v in np.c_[rng.uniform(-15, 15, (60, 2)),
                                             rng.normal(0, 1.2, (60, 2))]])
    signal = opt.step(0.0, objects)
    pos = rng.uniform(-40, 40, (200, 2))
    pos[:40] = np.c_[rng.uniform(-40, -5, 40), rng.uniform(-3, 3, 40)]  # heading at it
    yaw = rng.uniform(-math.pi, math.pi, 200)
    yaw[:40] = rng.normal(0, 0.05, 40)
    speed = rng.uniform(0, 15, 200)
    many = Recommender(CROSSING).advise_many(pos, yaw, speed, signal, objects)
    alone = [Recommender(CROSSING).advise(p, y, v, signal, objects)
             for p, y, v in zip(pos, yaw, speed)]
    assert many == alone
    assert {a.action for a in many} >= {Action.PROCEED, Action.STOP}
    assert sum(a.reason.startswith('pedestrian') for a in many) > 0
    assert Recommender(CROSSING).advise_many(np.zeros((0, 2)), [], [], signal, objects) == []


def test_advisory_repetition():
    """STOP / SLOW_DOWN every cycle; PROCEED on change and every refresh period."""
    from v2x_perception.rsu.recommender import Advice, AdvisoryRepetition

    def advice(action, speed=0.0):
        return Advice(action=action, target_speed_mps=speed, distance_to_stop_line_m=-1.0,
                      time_to_arrival_s=-1.0, reason='', stop_point=(0.0, 0.0))

    rep = AdvisoryRepetition(refresh_s=1.0)
    sent = [rep.due(1, advice(Action.PROCEED, 10.0), t / 10.0) for t in range(25)]
    assert [t for t, s in enumerate(sent) if s] == [0, 10, 20]
    assert rep.due(1, advice(Action.PROCEED, 8.0), 2.5)  # target speed changed
    assert not rep.due(1, advice(Action.PROCEED, 8.04), 2.6)  # same to 0.1 m/s
    assert all(rep.due(1, advice(Action.STOP), 2.7 + t / 10.0) for t in range(5))
    assert rep.due(1, advice(Action.PROCEED, 8.0), 3.2)  # back to PROCEED: a change
    assert rep.due(2, advice(Action.PROCEED, 8.0), 3.2)  # per vehicle
    rep.forget_all_but([2])
    assert rep.due(1, advice(Action.PROCEED, 8.0), 3.3)  # forgotten: sent again
    every = AdvisoryRepetition(refresh_s=0.0)
    assert all(every.due(1, advice(Action.PROCEED, 10.0), t / 10.0) for t in range(5))

"""Polar range filter vs a brute-force Cartesian check, and global <-> local round trips."""

import dataclasses
import math

import numpy as np
import pytest

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.rsu.polar_filter import (RangeModel, global_to_local, in_range, rotation,
                                             select_for_vehicles, wrap_angle)
from v2x_perception.v2x.objects import ObjectClass, V2XObject


def local_to_global(batch, ego_pos, ego_yaw):
    """Inverse of :func:`global_to_local` (the round trip's other half)."""
    rot = rotation(ego_yaw)
    out = dataclasses.replace(batch)
    out.pos = batch.pos @ rot.T + np.asarray(ego_pos, dtype=float)
    out.vel = batch.vel @ rot.T
    out.pos_cov = rot @ batch.pos_cov @ rot.T
    out.vel_cov = rot @ batch.vel_cov @ rot.T
    out.yaw = wrap_angle(batch.yaw + ego_yaw)
    return out


def brute_force(points, ego, yaw, model):
    """Cartesian check: rotate into the vehicle frame, test x^2 + y^2 <= R^2 and the half-angle
    via the dot product with the heading (no atan2, no wrapping)."""
    d = points - ego
    inside = (d ** 2).sum(axis=1) <= model.radius_m ** 2
    if model.fov_rad >= 2 * math.pi:
        return inside
    h = np.array([math.cos(yaw), math.sin(yaw)])
    norm = np.linalg.norm(d, axis=1)
    cos_angle = np.where(norm > 0, d @ h / np.where(norm > 0, norm, 1), 1.0)
    return inside & (cos_angle >= math.cos(model.fov_rad / 2))


@pytest.mark.parametrize('seed', range(20))
def test_polar_matches_cartesian_random(seed):
    rng = np.random.default_rng(seed)
    ego = rng.uniform(-100, 100, 2)
    # Headings near +-pi on purpose (the sector straddles the wrap), and arbitrary ones.
    yaw = rng.choice([math.pi - 0.01, -math.pi + 0.01, math.pi, rng.uniform(-4, 4)])
    model = RangeModel(rng.uniform(5, 80), rng.choice([rng.uniform(0.1, 6.0), 2 * math.pi, 7.0]))
    points = ego + rng.uniform(-100, 100, (4000, 2))
    got = in_range(points, ego, yaw, model)
    want = brute_force(points, ego, yaw, model)
    # Exclude points within float noise of an edge, where both methods may legitimately differ.
    d = points - ego
    r = np.hypot(d[:, 0], d[:, 1])
    ang = np.abs(wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - yaw))
    edge = (np.abs(r - model.radius_m) < 1e-9) | (np.abs(ang - model.fov_rad / 2) < 1e-9)
    assert np.array_equal(got[~edge], want[~edge])
    assert got.sum() > 0 or want.sum() == 0


def test_range_edges_inclusive_and_wrap():
    model = RangeModel(10.0, math.radians(90))
    ego, yaw = np.array([0.0, 0.0]), math.pi  # facing -x: the sector straddles +-pi
    pts = np.array([[-10.0, 0.0],  # exactly on the radius
                    [-10.0001, 0.0],  # just outside
                    [-5.0, 4.9], [-5.0, -4.9],  # just inside the +-45 deg edges across +-pi
                    [-5.0, 5.1], [-5.0, -5.1],  # just outside
                    [5.0, 0.0],  # behind
                    [0.0, 0.0]])  # at the vehicle
    assert in_range(pts, ego, yaw, model).tolist() == [True, False, True, True, False, False,
                                                       False, True]
    # Exactly on the angular edge (45 deg to the left of heading 0).
    assert in_range(np.array([[3.0, 3.0], [3.0, -3.0]]), ego, 0.0, model).tolist() == [True, True]
    assert in_range(np.array([[5.0, 0.0]]), ego, 3 * math.pi, model).tolist() == [False]


def test_select_for_vehicles_matches_per_vehicle():
    rng = np.random.default_rng(3)
    points = rng.uniform(-200, 200, (5000, 2))
    vehicles = [(rng.uniform(-150, 150, 2), rng.uniform(-math.pi, math.pi),
                 RangeModel(rng.uniform(10, 60), rng.uniform(0.5, 7))) for _ in range(30)]
    sel = select_for_vehicles(points, vehicles)
    for (pos, yaw, model), idx in zip(vehicles, sel):
        assert np.array_equal(idx, np.flatnonzero(in_range(points, pos, yaw, model)))
    assert select_for_vehicles(np.zeros((0, 2)), vehicles[:1])[0].size == 0


def batch(n=50, seed=0):
    rng = np.random.default_rng(seed)
    objs = []
    for i in range(n):
        a = rng.normal(size=(2, 2))
        objs.append(V2XObject(i, 10.0, ObjectClass.PEDESTRIAN, 0.9, rng.uniform(-50, 50, 2),
                              a @ a.T + 0.1 * np.eye(2), 0.0, rng.normal(size=2),
                              np.diag(rng.uniform(0.01, 1, 2)), rng.uniform(-4, 4)))
    return ObjectBatch.from_objects(objs, 7)


def test_global_local_round_trip():
    b = batch()
    ego, yaw = np.array([12.0, -3.0]), 2.5
    loc = global_to_local(b, ego, yaw)
    back = local_to_global(loc, ego, yaw)
    for f in ('pos', 'vel', 'pos_cov', 'vel_cov'):
        assert np.allclose(getattr(back, f), getattr(b, f))
    assert np.allclose(wrap_angle(back.yaw - b.yaw), 0.0)
    # Invariants: distances to the vehicle and covariance traces/determinants are preserved.
    assert np.allclose(np.linalg.norm(loc.pos, axis=1), np.linalg.norm(b.pos - ego, axis=1))
    assert np.allclose(np.trace(loc.pos_cov, axis1=1, axis2=2),
                       np.trace(b.pos_cov, axis1=1, axis2=2))
    assert np.allclose(np.linalg.det(loc.pos_cov), np.linalg.det(b.pos_cov))


def test_local_frame_axes():
    b = batch(1)
    b.pos[0] = [1.0, 1.0]
    b.vel[0] = [0.0, 2.0]
    b.pos_cov[0] = np.diag([4.0, 1.0])
    loc = global_to_local(b, np.array([1.0, 0.0]), math.pi / 2)  # vehicle faces +y
    assert np.allclose(loc.pos[0], [1.0, 0.0])  # straight ahead
    assert np.allclose(loc.vel[0], [2.0, 0.0])
    assert np.allclose(loc.pos_cov[0], np.diag([1.0, 4.0]))  # axes swap


def test_batch_object_round_trip():
    b = batch(5)
    objs = b.to_objects()
    b2 = ObjectBatch.from_objects(objs, 7)
    assert np.allclose(b2.pos_cov, b.pos_cov) and np.array_equal(b2.object_id, b.object_id)
    assert len(b.take(np.array([True, False, True, False, False]))) == 2
    # Batch prediction equals the shared model's V2XObject.predicted.
    p = b.predicted(11.5)
    q = objs[3].predicted(11.5)
    assert np.allclose(p.pos[3], q.position) and np.allclose(p.pos_cov[3], q.position_cov)


def test_localise_flat_equals_per_vehicle():
    from v2x_perception.rsu.polar_filter import localise_flat, select_flat

    b = batch(300, seed=4)
    rng = np.random.default_rng(9)
    vehicles = [(rng.uniform(-40, 40, 2), rng.uniform(-4, 4), RangeModel(30, 2.0))
                for _ in range(6)]
    sel = select_for_vehicles(b.pos, vehicles)
    local = localise_flat(b, *select_flat(b.pos, vehicles), vehicles)
    offsets = np.r_[0, np.cumsum([len(s) for s in sel])]
    for k, ((pos, yaw, _), idx) in enumerate(zip(vehicles, sel)):
        want = global_to_local(b.take(idx), pos, yaw)
        got = local.take(np.arange(offsets[k], offsets[k + 1]))
        for f in ('pos', 'vel', 'pos_cov', 'vel_cov', 'yaw'):
            assert np.allclose(getattr(got, f), getattr(want, f))


def test_demo_world_occlusion():
    from v2x_perception.demo.world import DemoWorld

    w = DemoWorld()
    lists = [w.object_list(k, k + 1, 0.0, 100.0) for k in range(3)]
    peds = [[o for o in ol.objects if o.classification == ObjectClass.PEDESTRIAN]
            for ol in lists]
    assert [len(p) for p in peds] == [0, 1, 1]  # vehicle 1 cannot see the pedestrian
    assert w.visible((0, 0), (10, 10)) and not w.visible((-30, -2), (0, -5))

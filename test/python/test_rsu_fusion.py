"""RSU fusion: association, Covariance Intersection properties, stable ids, expiry."""

import numpy as np
import pytest

from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.rsu.fusion import (Fuser, FusionConfig, StationStore, chi2_quantile_2dof,
                                       ci_omega, covariance_intersection, mahalanobis2)
from v2x_perception.v2x.objects import EgoState, ObjectClass, V2XObject

PED, CAR = ObjectClass.PEDESTRIAN, ObjectClass.VEHICLE


def obj(oid, xy, cls=PED, stamp=10.0, var=0.25, vel=(0.0, 0.0)):
    return V2XObject(oid, stamp, cls, 0.8, np.array(xy, float), np.eye(2) * var, 0.0,
                     np.array(vel, float), np.eye(2) * 0.1)


def stations(*lists):
    """lists: (station_id, [V2XObject, ...]) -> one batch."""
    return ObjectBatch.concat([ObjectBatch.from_objects(o, s) for s, o in lists])


def test_chi2_quantile():
    assert chi2_quantile_2dof(0.99) == pytest.approx(9.2103, abs=1e-3)


def test_two_cars_one_pedestrian_one_fused_object():
    b = stations((1, [obj(5, (10.0, 2.0))]), (2, [obj(9, (10.4, 1.8))]))
    res = Fuser().fuse(b, 10.0)
    assert len(res.batch) == 1
    assert sorted(res.source_ids()[0]) == ['1:5', '2:9']
    assert np.allclose(res.batch.pos[0], [10.2, 1.9], atol=0.05)


def test_two_distinct_pedestrians_stay_two():
    b = stations((1, [obj(5, (10.0, 2.0)), obj(6, (14.0, 2.0))]),
                 (2, [obj(9, (10.2, 2.1)), obj(3, (14.1, 1.9))]))
    res = Fuser().fuse(b, 10.0)
    assert len(res.batch) == 2
    assert sorted(sorted(s) for s in res.source_ids()) == [['1:5', '2:9'], ['1:6', '2:3']]


def test_same_station_objects_never_merge_and_classes_kept_apart():
    # Two pedestrians of station 1 close together, station 2 sees one in between: the chain
    # 1:5 - 2:9 - 1:6 must not become one object.
    b = stations((1, [obj(5, (0.0, 0.0)), obj(6, (1.0, 0.0))]), (2, [obj(9, (0.4, 0.0))]),
                 (3, [obj(1, (0.0, 0.0), cls=CAR)]))
    res = Fuser().fuse(b, 10.0)
    groups = sorted(sorted(s) for s in res.source_ids())
    assert groups == [['1:5', '2:9'], ['1:6'], ['3:1']]


def test_time_alignment_before_gating():
    # Station 2 reports 1 s later; the walking pedestrian moved 1.5 m meanwhile.
    b = stations((1, [obj(5, (0.0, 0.0), stamp=9.0, vel=(1.5, 0.0), var=0.04)]),
                 (2, [obj(9, (1.5, 0.0), stamp=10.0, vel=(1.5, 0.0), var=0.04)]))
    res = Fuser().fuse(b, 10.0)
    assert len(res.batch) == 1 and np.allclose(res.batch.pos[0], [1.5, 0.0], atol=0.05)
    assert np.all(res.batch.stamp == 10.0)


def test_far_apart_not_associated():
    b = stations((1, [obj(5, (0.0, 0.0), var=0.04)]), (2, [obj(9, (2.0, 0.0), var=0.04)]))
    assert mahalanobis2([0, 0], np.eye(2) * 0.04, [2, 0], np.eye(2) * 0.04) > 9.21
    assert len(Fuser().fuse(b, 10.0).batch) == 2


def random_spd(rng):
    a = rng.normal(size=(2, 2))
    return a @ a.T + 0.05 * np.eye(2)


@pytest.mark.parametrize('criterion', ['trace', 'det'])
def test_ci_consistent_for_any_correlation(criterion):
    """CI's covariance bounds the true error covariance for random cross-correlations."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        pa, pb = random_spd(rng), random_spd(rng)
        # A valid joint covariance [[Pa, Pab], [Pab^T, Pb]]: Pab = La C Lb^T, ||C|| <= 1.
        la, lb = np.linalg.cholesky(pa), np.linalg.cholesky(pb)
        u, _, vt = np.linalg.svd(rng.normal(size=(2, 2)))
        c = u @ np.diag(rng.uniform(-1, 1, 2)) @ vt
        pab = la @ c @ lb.T
        x, p, w = covariance_intersection(np.zeros(2), pa, np.zeros(2), pb, criterion)
        ka = p @ (w * np.linalg.inv(pa))
        kb = p @ ((1 - w) * np.linalg.inv(pb))
        true = ka @ pa @ ka.T + kb @ pb @ kb.T + ka @ pab @ kb.T + kb @ pab.T @ ka.T
        assert np.linalg.eigvalsh(p - true).min() > -1e-9
        assert np.allclose(ka + kb, np.eye(2))  # unbiased


def test_ci_optimum_and_identical_inputs():
    rng = np.random.default_rng(5)
    pa, pb = random_spd(rng), random_spd(rng)
    for criterion, f in (('trace', np.trace), ('det', np.linalg.det)):
        w = ci_omega(pa, pb, criterion)
        grid = np.linspace(0, 1, 2001)
        costs = [f(np.linalg.inv(g * np.linalg.inv(pa) + (1 - g) * np.linalg.inv(pb)))
                 for g in grid]
        _, p, _ = covariance_intersection(np.zeros(2), pa, np.zeros(2), pb, criterion)
        assert f(p) <= min(costs) + 1e-9
        assert f(p) <= min(f(pa), f(pb)) + 1e-12
    # Two copies of one estimate (fully correlated): CI must not claim more certainty.
    _, p, _ = covariance_intersection(np.ones(2), pa, np.ones(2), pa)
    assert np.allclose(p, pa)
    # Complementary ellipses: the fused covariance is smaller than both.
    _, p, w = covariance_intersection([0, 0], np.diag([4.0, 0.1]), [0, 0], np.diag([0.1, 4.0]))
    assert 0.4 < w < 0.6 and np.trace(p) < 4.1 * 0.5


def test_fused_ids_stable_across_cycles_and_when_sources_change():
    f = Fuser()
    first = f.fuse(stations((1, [obj(5, (10, 2))]), (2, [obj(9, (10.2, 2))]),
                            (3, [obj(1, (30, 0))])), 10.0)
    ids = dict(zip([tuple(sorted(s)) for s in first.source_ids()], first.batch.object_id))
    second = f.fuse(stations((1, [obj(5, (10.1, 2), stamp=10.1)]),
                             (3, [obj(1, (30, 0), stamp=10.1)]),
                             (4, [obj(2, (30.2, 0.1), stamp=10.1)])), 10.1)
    got = dict(zip([tuple(sorted(s)) for s in second.source_ids()], second.batch.object_id))
    assert got[('1:5',)] == ids[('1:5', '2:9')]
    assert got[('3:1', '4:2')] == ids[('3:1',)]
    # All sources renumbered: the id survives through the Mahalanobis fallback.
    third = f.fuse(stations((7, [obj(50, (10.1, 2), stamp=10.2)])), 10.2)
    assert third.batch.object_id[0] == ids[('1:5', '2:9')]
    # A genuinely new object gets a new id.
    fourth = f.fuse(stations((7, [obj(50, (10.1, 2), stamp=10.3), obj(51, (60, 0), stamp=10.3)])),
                    10.3)
    assert len(set(fourth.batch.object_id)) == 2
    assert set(fourth.batch.object_id) - set(ids.values())


def test_many_stations_one_object():
    rng = np.random.default_rng(2)
    lists = [(s, [obj(s * 10, rng.normal([5, 5], 0.3), var=0.09)]) for s in range(1, 9)]
    res = Fuser(FusionConfig(ci_criterion='det')).fuse(stations(*lists), 10.0)
    assert len(res.batch) == 1 and len(res.source_ids()[0]) == 8
    assert np.linalg.det(res.batch.pos_cov[0]) <= 0.09 ** 2 + 1e-12


def test_station_store_expiry_and_reordering():
    store = StationStore(expiry_s=1.0)
    ego = EgoState(position=(0, 0))
    store.update(1, 10.0, ego, ObjectBatch.from_objects([obj(1, (1, 1))], 1), received_s=100.0)
    store.update(2, 10.0, ego, ObjectBatch.from_objects([obj(1, (1, 1))], 2), received_s=100.5)
    assert not store.update(1, 9.9, ego, ObjectBatch.empty(), received_s=100.6)
    assert store.out_of_order == 1
    assert store.expire(101.0) == [] and len(store.all_objects(include_ego=False)) == 2
    assert store.expire(101.2) == [1]
    assert sorted(store.entries) == [2]
    assert len(store.all_objects()) == 2  # the object of station 2 and its ego
    assert store.expire(102.0) == [2] and len(store.all_objects()) == 0


def test_station_address_moves_only_with_a_newer_sequence():
    """A captured uplink whose original was lost passes the replay window; re-sent from elsewhere
    with its older sequence it must not redirect the station's advisories (issue 18)."""
    store = StationStore(expiry_s=10.0)
    ego = EgoState(position=(0, 0))
    here, there = ('10.0.0.5', 5000), ('10.9.9.9', 6666)
    store.update(1, 10.0, ego, ObjectBatch.empty(), 100.0, here, sequence=500)
    store.update(1, 10.1, ego, ObjectBatch.empty(), 100.1, there, sequence=400)   # older datagram
    assert store.entries[1].address == here and store.address_kept == 1
    store.update(1, 10.2, ego, ObjectBatch.empty(), 100.2, None, sequence=600)    # no address given
    assert store.entries[1].address == here
    store.update(1, 10.3, ego, ObjectBatch.empty(), 100.3, there, sequence=700)   # the vehicle moved
    assert store.entries[1].address == there and store.entries[1].address_sequence == 700


def test_empty_and_single():
    f = Fuser()
    assert len(f.fuse(ObjectBatch.empty(), 1.0).batch) == 0
    res = f.fuse(stations((1, [obj(1, (0, 0))])), 10.0)
    assert len(res.batch) == 1 and res.source_ids() == [['1:1']]


def test_chain_through_other_stations_is_split():
    # 1:A - 2:C - 3:D - 1:B are all pairwise mutual best matches: the component holds station
    # 1 twice and must be split, closest pairs first.
    b = stations((1, [obj(1, (0.0, 0.0)), obj(2, (1.0, 0.0))]), (2, [obj(3, (0.2, 0.0))]),
                 (3, [obj(4, (0.8, 0.0))]))
    f = Fuser()
    res = f.fuse(b, 10.0)
    assert f.last_split_components == 1
    groups = sorted(sorted(s) for s in res.source_ids())
    assert groups == [['1:1', '2:3'], ['1:2', '3:4']]
    assert res.contains_source(2, 3).tolist() == [g == ['1:1', '2:3'] for g in
                                                  [sorted(s) for s in res.source_ids()]]


def test_fusion_config_is_checked_at_start():
    for bad in ({"ci_criterion": "trce"}, {"gate_probability": 1.0}, {"max_gate_distance_m": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            FusionConfig(**bad)
    assert FusionConfig(ci_criterion="det").ci_criterion == "det"


def test_config_from_params_converts_names_and_refuses_bad_types():
    from v2x_perception.node_runner import config_from_dict
    config, unknown = config_from_dict(FusionConfig, {"gate_probability": 0.99, "max_gate_distance_m": 5,
                                                      "ci_criterion": "det", "ci_critrion": "det"}, "/rsu/fusion")
    assert config.max_gate_distance_m == 5.0 and isinstance(config.max_gate_distance_m, float)
    assert config.ci_criterion == "det" and unknown == ["ci_critrion"]
    with pytest.raises(ValueError, match="/rsu/fusion/gate_probability must be float"):
        config_from_dict(FusionConfig, {"gate_probability": "high"}, "/rsu/fusion")
    with pytest.raises(ValueError, match="ci_criterion"):
        config_from_dict(FusionConfig, {"ci_criterion": "trce"}, "/rsu/fusion")

"""Baselines and evaluation helpers of the prediction validation (v2x_perception.prediction_eval)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from v2x_perception.prediction_eval import baselines as B
from v2x_perception.prediction_eval import evaluation as E
from v2x_perception.sim.raster import GridGeometry, rasterise_ellipses

G = GridGeometry(0.05, width=200, height=160, origin_x_m=-2.0, origin_y_m=-4.0)


def _centroid(grid):
    ys, xs = np.indices(grid.shape)
    m = grid.sum()
    return (G.origin_x_m + (np.sum(grid * xs) / m + 0.5) * G.resolution_m,
            G.origin_y_m + (np.sum(grid * ys) / m + 0.5) * G.resolution_m)


def _track(x=0.0, y=0.0, speed=0.1, heading=math.pi / 2):
    # A 3 x 3 footprint of cell centres around (x, y) on the grid.
    cx = np.arange(-1, 2) * G.resolution_m
    cells = np.array([[x + a, y + b] for a in cx for b in cx]) + 0.5 * G.resolution_m
    return B.TrackState(np.array([x, y]) + 0.5 * G.resolution_m, speed, heading, cells, np.full(9, 0.6))


def test_splat_at_cell_centre_and_halfway():
    g = B.splat(G, [[0.025, 0.025]], [1.0])
    r, c = G.map_to_cell(0.025, 0.025)
    assert g[r, c] == pytest.approx(1.0) and g.sum() == pytest.approx(1.0)
    g = B.splat(G, [[0.05, 0.025]], [1.0])          # on the border of two cells: half each
    assert g[r, c] == pytest.approx(0.5) and g[r, c + 1] == pytest.approx(0.5)
    assert B.splat(G, [[100.0, 100.0]], [1.0]).sum() == 0.0   # outside: dropped


def test_zero_heading_noise_is_the_footprint_shifted_by_v_t():
    t = _track(speed=0.1)
    headings = [np.full(8, t.heading_rad)]
    g = B.cv_sampled_heading_occupancy(G, [t], headings, 10.0)
    assert g.sum() == pytest.approx(9 * 0.6)                     # mass kept
    assert _centroid(g) == pytest.approx((t.position_m[0], t.position_m[1] + 1.0), abs=1e-9)
    assert g.max() == pytest.approx(0.6)                         # 1 m = 20 whole cells: no blur


def test_sampled_heading_spreads_across_the_direction_of_motion():
    rng = np.random.default_rng(0)
    t = _track(speed=0.2)
    h = B.sample_headings(t.heading_rad, math.radians(25.0), 256, rng)
    assert np.std(h) == pytest.approx(math.radians(25.0), rel=0.15)
    g = B.cv_sampled_heading_occupancy(G, [t], [h], 10.0)
    cx, cy = _centroid(g)
    # The mean moves less far than v t (E[cos] < 1) and spreads in x, the cross direction.
    assert 1.5 < cy - t.position_m[1] < 2.0
    assert abs(cx - t.position_m[0]) < 0.1
    xs = np.nonzero(g.sum(axis=0) > 1e-6)[0]
    assert (xs.max() - xs.min()) * G.resolution_m > 1.0
    assert g.max() < 0.6
    # Same seed, same result.
    h2 = B.sample_headings(t.heading_rad, math.radians(25.0), 256, np.random.default_rng(0))
    np.testing.assert_array_equal(h, h2)


def test_objects_combine_by_probabilistic_or():
    a, b = _track(), _track()
    h = [np.array([a.heading_rad])]
    one = B.cv_sampled_heading_occupancy(G, [a], h, 0.0)
    two = B.cv_sampled_heading_occupancy(G, [a, b], h * 2, 0.0)
    assert two.max() == pytest.approx(1.0 - 0.4 * 0.4)
    assert one.max() == pytest.approx(0.6)


def _ped(pid, x, y, r=0.25, a=None, b=None, yaw=0.0):
    return SimpleNamespace(id=pid, position=SimpleNamespace(x=x, y=y), radius=r,
                           semi_axis_x=a if a is not None else r, semi_axis_y=b if b is not None else r, yaw=yaw)


def test_windowed_footprints_equal_the_full_grid_raster():
    peds = [_ped(1, 0.3, 0.2), _ped(2, 4.0, -3.9, a=0.15, b=0.25, yaw=0.7), _ped(3, 50.0, 0.0)]
    full = rasterise_ellipses(G, [[p.position.x, p.position.y, p.semi_axis_x, p.semi_axis_y, p.yaw]
                                  for p in peds])
    np.testing.assert_array_equal(E.rasterise_footprints(G, peds), full)
    assert full.sum() > 0


def test_observed_pedestrians_need_a_dynamic_cell_near_them():
    dyn = np.zeros((G.height, G.width), dtype=np.float32)
    r, c = G.map_to_cell(0.3 + 0.3, 0.2)            # 0.3 m from pedestrian 1: within 0.25 + 0.1
    dyn[r, c] = 0.575
    r, c = G.map_to_cell(3.0, 3.0)                  # far from everyone, and too weak anyway
    dyn[r, c] = 0.3
    assert E.observed_ids(G, dyn, [_ped(1, 0.3, 0.2), _ped(2, 3.0, 3.0)]) == {1}


def test_association_is_one_to_one_and_gated():
    pairs = E.associate([[0.0, 0.0], [0.1, 0.0], [5.0, 5.0]], [[0.05, 0.0], [0.2, 0.0]])
    assert sorted(pairs) == [(0, 0), (1, 1)]
    assert E.associate([[0.0, 0.0]], [[2.0, 0.0]]) == []
    assert E.associate([], [[0.0, 0.0]]) == []


def test_stamp_lookup_tolerance():
    s = E._Stamped([(1_000_000_000, "a"), (1_040_000_000, "b")])
    assert s.get(1_001_000_000) == "a"
    assert s.get(1_039_000_000) == "b"
    assert s.get(1_020_000_000) is None
    assert s.get_item(1_020_000_000, 30_000_000)[1] in ("a", "b")

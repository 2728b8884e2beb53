"""Exact ray casting: circles, segments, ellipses, occlusion order (v2x_perception.sim.geometry)."""

import math

import numpy as np
import pytest

from v2x_perception.sim.geometry import (Pose2D, cast_rays, directions_from_angles,
                                         distance_to_boundaries, ray_circle_distances,
                                         ray_ellipse_distances, ray_segment_distances)

ORIGIN = (0.0, 0.0)
PLUS_X = np.array([[1.0, 0.0]])


# --- circles ---------------------------------------------------------------------------------

def test_circle_hit_returns_distance_to_near_boundary():
    d = ray_circle_distances(ORIGIN, PLUS_X, [[5.0, 0.0, 1.0]])
    assert d.shape == (1, 1)
    assert d[0, 0] == pytest.approx(4.0, abs=1e-12)


def test_circle_behind_the_ray_is_missed():
    assert np.isinf(ray_circle_distances(ORIGIN, PLUS_X, [[-5.0, 0.0, 1.0]])[0, 0])


def test_circle_beside_the_ray_is_missed():
    assert np.isinf(ray_circle_distances(ORIGIN, PLUS_X, [[5.0, 1.01, 1.0]])[0, 0])


def test_tangent_ray_counts_as_hit_at_tangent_point():
    # Discriminant exactly zero: circle touches the x axis at (5, 0).
    d = ray_circle_distances((-5.0, 0.0), PLUS_X, [[0.0, 1.0, 1.0]])
    assert d[0, 0] == pytest.approx(5.0, abs=1e-12)


def test_origin_inside_circle_hits_the_exit_boundary():
    d = ray_circle_distances((0.5, 0.0), PLUS_X, [[0.0, 0.0, 2.0]])
    assert d[0, 0] == pytest.approx(1.5, abs=1e-12)


def test_oblique_ray_matches_closed_form():
    angle = math.radians(30.0)
    directions = directions_from_angles([angle])
    # Circle centred on the ray at distance 10, radius 1: near boundary at 9.
    centre = 10.0 * directions[0]
    d = ray_circle_distances(ORIGIN, directions, [[centre[0], centre[1], 1.0]])
    assert d[0, 0] == pytest.approx(9.0, abs=1e-12)


# --- segments --------------------------------------------------------------------------------

def test_segment_hit_perpendicular():
    d = ray_segment_distances(ORIGIN, PLUS_X, [[3.0, -1.0, 3.0, 1.0]])
    assert d[0, 0] == pytest.approx(3.0, abs=1e-12)


def test_segment_endpoint_is_part_of_the_segment():
    d = ray_segment_distances(ORIGIN, PLUS_X, [[3.0, 0.0, 3.0, 1.0], [4.0, -1.0, 4.0, 0.0]])
    assert d[0, 0] == pytest.approx(3.0, abs=1e-12)
    assert d[0, 1] == pytest.approx(4.0, abs=1e-12)


def test_segment_just_past_the_endpoint_is_missed():
    d = ray_segment_distances(ORIGIN, PLUS_X, [[3.0, 1e-6, 3.0, 1.0]])
    assert np.isinf(d[0, 0])


def test_parallel_segment_is_missed():
    d = ray_segment_distances(ORIGIN, PLUS_X, [[1.0, 0.5, 5.0, 0.5]])
    assert np.isinf(d[0, 0])


def test_collinear_segment_hits_its_nearest_point():
    d = ray_segment_distances(ORIGIN, PLUS_X, [[2.0, 0.0, 5.0, 0.0], [-3.0, 0.0, -1.0, 0.0],
                                               [-1.0, 0.0, 1.0, 0.0]])
    assert d[0, 0] == pytest.approx(2.0)
    assert np.isinf(d[0, 1])          # behind the origin
    assert d[0, 2] == 0.0             # origin on the segment


def test_segment_behind_origin_is_missed():
    assert np.isinf(ray_segment_distances(ORIGIN, PLUS_X, [[-3.0, -1.0, -3.0, 1.0]])[0, 0])


# --- ellipses --------------------------------------------------------------------------------

def test_ellipse_axis_aligned_hits_on_both_axes():
    # Semi-axes 2 (x) and 0.5 (y) centred at (10, 0).
    ellipse = [[10.0, 0.0, 2.0, 0.5, 0.0]]
    assert ray_ellipse_distances(ORIGIN, PLUS_X, ellipse)[0, 0] == pytest.approx(8.0)
    from_below = ray_ellipse_distances((10.0, -5.0), [[0.0, 1.0]], ellipse)
    assert from_below[0, 0] == pytest.approx(4.5)


def test_ellipse_yaw_rotates_the_shape():
    # Rotated by 90 deg the long axis points along y: from the left the ray meets y-extent 0.5.
    ellipse = [[10.0, 0.0, 2.0, 0.5, math.pi / 2.0]]
    assert ray_ellipse_distances(ORIGIN, PLUS_X, ellipse)[0, 0] == pytest.approx(9.5)


def test_ellipse_with_equal_axes_equals_circle():
    directions = directions_from_angles(np.linspace(-0.3, 0.3, 61))
    e = ray_ellipse_distances(ORIGIN, directions, [[6.0, 0.5, 0.7, 0.7, 1.234]])
    c = ray_circle_distances(ORIGIN, directions, [[6.0, 0.5, 0.7]])
    np.testing.assert_allclose(e, c, rtol=0, atol=1e-9)
    assert np.isfinite(e).sum() > 5 and np.isinf(e).sum() > 5


def test_ellipse_hit_points_lie_on_the_boundary():
    cx, cy, a, b, yaw = 7.0, 1.0, 0.4, 0.2, 0.6
    directions = directions_from_angles(np.linspace(0.05, 0.25, 41))
    d = ray_ellipse_distances(ORIGIN, directions, [[cx, cy, a, b, yaw]])[:, 0]
    hit = np.isfinite(d)
    assert hit.sum() >= 3
    p = directions[hit] * d[hit, None] - (cx, cy)
    u = math.cos(yaw) * p[:, 0] + math.sin(yaw) * p[:, 1]
    v = -math.sin(yaw) * p[:, 0] + math.cos(yaw) * p[:, 1]
    np.testing.assert_allclose((u / a) ** 2 + (v / b) ** 2, 1.0, atol=1e-9)


# --- occlusion and combined casting ---------------------------------------------------------

def test_no_primitives_returns_inf_and_minus_one():
    d, index = cast_rays(ORIGIN, directions_from_angles([0.0, 1.0]))
    assert np.all(np.isinf(d)) and np.all(index == -1)


def test_nearest_wins_pedestrian_occludes_wall_and_other_pedestrian():
    wall = [[10.0, -5.0, 10.0, 5.0]]
    circles = [[7.0, 0.0, 0.3],       # far pedestrian
               [4.0, 0.0, 0.3]]       # near pedestrian, in front of the far one
    directions = directions_from_angles([0.0, math.radians(20.0)])
    d, index = cast_rays(ORIGIN, directions, segments=wall, circles=circles)
    assert d[0] == pytest.approx(3.7)
    assert index[0] == 2              # segments first, then circles: the near pedestrian
    assert index[1] == 0              # a beam past both pedestrians hits the wall
    assert d[1] == pytest.approx(10.0 / math.cos(math.radians(20.0)))


def test_order_of_primitives_does_not_change_the_nearest_hit():
    circles = np.array([[4.0, 0.0, 0.3], [7.0, 0.0, 0.3], [5.5, 0.1, 0.2]])
    directions = directions_from_angles(np.linspace(-0.2, 0.2, 81))
    d1, _ = cast_rays(ORIGIN, directions, circles=circles)
    d2, _ = cast_rays(ORIGIN, directions, circles=circles[::-1])
    np.testing.assert_array_equal(d1, d2)


def test_ellipse_index_follows_segments_and_circles():
    d, index = cast_rays(ORIGIN, PLUS_X, segments=[[20.0, -1, 20.0, 1]], circles=[[0.0, 9.0, 1.0]],
                         ellipses=[[5.0, 0.0, 0.5, 0.5, 0.0]])
    assert index[0] == 2 and d[0] == pytest.approx(4.5)


# --- helpers ---------------------------------------------------------------------------------

def test_pose_compose_inverse_and_apply():
    a = Pose2D(1.0, 2.0, math.radians(90.0))
    b = Pose2D(0.5, 0.0, math.radians(-30.0))
    ab = a.compose(b)
    assert (ab.x_m, ab.y_m) == pytest.approx((1.0, 2.5))
    assert ab.yaw_rad == pytest.approx(math.radians(60.0))
    identity = a.compose(a.inverse())
    assert (identity.x_m, identity.y_m, identity.yaw_rad) == pytest.approx((0, 0, 0), abs=1e-12)
    np.testing.assert_allclose(a.apply([[1.0, 0.0]]), [[1.0, 3.0]], atol=1e-12)


def test_distance_to_boundaries_segment_circle_ellipse():
    pts = [[0.0, 1.0], [5.0, 0.0], [12.0, 0.0]]
    d = distance_to_boundaries(pts, segments=[[-1.0, 0.0, 1.0, 0.0]], circles=[[5.0, 0.0, 2.0]],
                               ellipses=[[12.0, 0.0, 0.5, 0.3, 0.0]])
    assert d == pytest.approx([1.0, 2.0, 0.3], abs=1e-4)

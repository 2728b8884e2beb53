"""Rasterisation on a MapMetaData-like grid and grid comparison (v2x_perception.sim.raster)."""

import math

import numpy as np
import pytest

from v2x_perception.sim.raster import (GridGeometry, compare_grids, rasterise_circles,
                                       rasterise_ellipses, rasterise_segments, rasterise_world)
from v2x_perception.sim.scenario import load_scenario


def test_cell_centres_and_map_to_cell():
    g = GridGeometry(0.1, width=4, height=3, origin_x_m=-0.2, origin_y_m=1.0)
    c = g.cell_centres()
    assert c.shape == (3, 4, 2)
    assert tuple(c[0, 0]) == pytest.approx((-0.15, 1.05))
    assert tuple(c[2, 3]) == pytest.approx((0.15, 1.25))
    assert g.map_to_cell(0.0, 1.0) == (0, 2)          # on a border: the upper cell
    assert g.map_to_cell(-0.21, 0.99) == (-1, -1)     # outside


def test_rotated_grid_origin():
    g = GridGeometry(1.0, width=2, height=1, origin_x_m=5.0, origin_y_m=0.0,
                     origin_yaw_rad=math.pi / 2.0)
    np.testing.assert_allclose(g.cell_centres()[0], [[4.5, 0.5], [4.5, 1.5]], atol=1e-12)
    assert g.map_to_cell(4.5, 1.5) == (0, 1)


def test_circle_boundary_through_cell_centre_counts_as_occupied():
    g = GridGeometry(1.0, width=5, height=5)
    # Circle at the centre of cell (2, 2) with radius 1: touches the 4 neighbour centres exactly.
    grid = rasterise_circles(g, [[2.5, 2.5, 1.0]])
    expected = np.zeros((5, 5), dtype=bool)
    expected[2, 1:4] = True
    expected[1:4, 2] = True
    np.testing.assert_array_equal(grid, expected)
    # Slightly smaller: only the centre cell.
    assert rasterise_circles(g, [[2.5, 2.5, 0.999]]).sum() == 1


def test_ellipse_rasterisation_respects_yaw():
    g = GridGeometry(1.0, width=7, height=7)
    flat = rasterise_ellipses(g, [[3.5, 3.5, 2.0, 0.5, 0.0]])
    upright = rasterise_ellipses(g, [[3.5, 3.5, 2.0, 0.5, math.pi / 2.0]])
    assert flat[3, 1:6].all() and flat.sum() == 5
    np.testing.assert_array_equal(upright, flat.T)


def test_segment_marks_the_cells_it_crosses():
    g = GridGeometry(1.0, width=5, height=3)
    grid = rasterise_segments(g, [[0.0, 1.5, 5.0, 1.5]])
    assert grid[1].all() and not grid[0].any() and not grid[2].any()


def test_shipped_world_rasterises_the_kerbs():
    world = load_scenario("single_pedestrian").world
    g = GridGeometry(0.1, width=100, height=100, origin_x_m=0.0, origin_y_m=-5.0)
    grid = rasterise_world(g, world)
    row = g.map_to_cell(1.0, -3.5)[0]
    assert grid[row - 1:row + 1, :60].any(axis=0).all()    # kerb continuous up to x = 6 m
    assert not grid[:, 72:98].any()                        # lowered kerb at the crossing


def test_compare_grids_counts_and_metrics():
    truth = np.array([[1, 1, 0], [0, 0, 0]], dtype=bool)
    estimate = np.array([[1, 0, 1], [0, 0, 0]], dtype=bool)
    c = compare_grids(estimate, truth)
    assert (c.hits, c.misses, c.false_alarms, c.correct_rejections) == (1, 1, 1, 3)
    assert c.iou == pytest.approx(1.0 / 3.0)
    assert c.precision == pytest.approx(0.5) and c.recall == pytest.approx(0.5)
    masked = compare_grids(estimate, truth, mask=np.array([[1, 1, 0], [1, 1, 1]], dtype=bool))
    assert masked.false_alarms == 0 and masked.iou == pytest.approx(0.5)
    empty = compare_grids(np.zeros((2, 2), bool), np.zeros((2, 2), bool))
    assert empty.iou == 1.0
    with pytest.raises(ValueError, match="shapes differ"):
        compare_grids(np.zeros((2, 2), bool), np.zeros((2, 3), bool))

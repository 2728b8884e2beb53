"""Pure parts of the rostest harness (v2x_perception.testing.harness), no ROS master needed."""

import math
import subprocess
import sys
from types import SimpleNamespace as NS

import numpy as np
import pytest

from v2x_perception.v2x.objects import yaw_to_quaternion
from v2x_perception.testing.harness import (grid_geometry_from_map_metadata, occupancy_to_bool,
                                            rasterise_ground_truth)


def map_metadata(resolution, width, height, x, y, yaw=0.0):
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    return NS(resolution=resolution, width=width, height=height,
              origin=NS(position=NS(x=x, y=y, z=0.0),
                        orientation=NS(x=qx, y=qy, z=qz, w=qw)))


def pedestrian(x, y, moving, shape=0, radius=0.5, ax=0.5, ay=0.5, yaw=0.0):
    return NS(position=NS(x=x, y=y, z=0.0), moving=moving, shape=shape, radius=radius,
              semi_axis_x=ax, semi_axis_y=ay, yaw=yaw)


def test_map_metadata_becomes_grid_geometry_with_yaw():
    g = grid_geometry_from_map_metadata(map_metadata(0.05, 40, 30, -1.0, 2.0, math.radians(30)))
    assert (g.resolution_m, g.width, g.height) == (0.05, 40, 30)
    assert (g.origin_x_m, g.origin_y_m) == (-1.0, 2.0)
    assert g.origin_yaw_rad == pytest.approx(math.radians(30))


def test_rasterise_ground_truth_circles_ellipses_and_moving_only():
    info = map_metadata(1.0, 10, 4, 0.0, 0.0)
    gt = NS(pedestrians=[pedestrian(2.5, 1.5, moving=True),                  # one cell
                         pedestrian(6.5, 1.5, moving=False, shape=1, ax=1.0, ay=0.2)])
    grid = rasterise_ground_truth(gt, info)
    assert grid.shape == (4, 10)
    assert set(zip(*np.nonzero(grid))) == {(1, 2), (1, 5), (1, 6), (1, 7)}
    moving = rasterise_ground_truth(gt, info, moving_only=True)
    assert set(zip(*np.nonzero(moving))) == {(1, 2)}


def test_rasterise_ground_truth_on_a_rotated_grid():
    # Grid rotated by 90 deg: its columns run along map +y.
    info = map_metadata(1.0, 5, 1, 0.0, 0.0, math.pi / 2.0)
    gt = NS(pedestrians=[pedestrian(-0.5, 3.5, moving=True, radius=0.1)])
    assert list(np.nonzero(rasterise_ground_truth(gt, info))[1]) == [3]


def test_occupancy_to_bool_threshold_and_unknown():
    msg = NS(info=NS(width=3, height=2), data=[-1, 0, 49, 50, 100, 70])
    np.testing.assert_array_equal(occupancy_to_bool(msg),
                                  [[False, False, False], [True, True, True]])


def test_ros_free_modules_do_not_import_rospy():
    code = ("import sys; import v2x_perception.sim.geometry, v2x_perception.sim.scenario, "
            "v2x_perception.sim.lidar, v2x_perception.sim.raster, v2x_perception.sim.simulator, "
            "v2x_perception.sim.topview, v2x_perception.testing.harness; "
            "sys.exit('rospy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0

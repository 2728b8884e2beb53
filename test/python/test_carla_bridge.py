"""Carla bridge: pure conversions on synthetic buffers, and its exit without carla / a server.

No Carla server runs here; the bridge was not run against one (see README)."""
import importlib.util
import math
import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField

from v2x_perception.carla_bridge.conversions import (crossing_layout, lidar_points_from_raw,
                                                     quaternion_from_rpy, ros_pose_from_carla,
                                                     split_closed_polygons)
from v2x_perception.carla_bridge.scene import SceneOptions
from v2x_perception.dvs.node import pointcloud2_msg
from v2x_perception.pointcloud_fields import structured_from_pointcloud2

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BRIDGE = os.path.join(REPO, "scripts", "carla_bridge")
HAVE_CARLA = importlib.util.find_spec("carla") is not None


def test_lidar_raw_buffer_to_ros_points_and_cloud():
    raw = np.array([[1.0, 2.0, -0.5, 0.9], [10.0, -3.0, 0.25, 0.1]], "<f4").tobytes()
    pts = lidar_points_from_raw(raw)
    assert pts.dtype.names == ("x", "y", "z", "intensity")
    np.testing.assert_allclose(pts["x"], [1.0, 10.0])
    np.testing.assert_allclose(pts["y"], [-2.0, 3.0])     # Carla's y is to the right
    np.testing.assert_allclose(pts["z"], [-0.5, 0.25])
    np.testing.assert_allclose(pts["intensity"], [0.9, 0.1], rtol=1e-6)
    msg = pointcloud2_msg(None, pts)
    assert isinstance(msg, PointCloud2) and msg.point_step == 16 and msg.width == 2
    assert [(f.name, f.offset, f.datatype) for f in msg.fields] == [
        ("x", 0, PointField.FLOAT32), ("y", 4, PointField.FLOAT32), ("z", 8, PointField.FLOAT32),
        ("intensity", 12, PointField.FLOAT32)]
    back = structured_from_pointcloud2(msg, required=("x", "y", "z"))
    np.testing.assert_array_equal(back["y"], pts["y"])
    with pytest.raises(ValueError, match="16-byte"):
        lidar_points_from_raw(raw[:-4])
    assert lidar_points_from_raw(b"").size == 0


def rotate(q, v):
    x, y, z, w = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return r @ np.asarray(v, float)


def test_carla_pose_to_ros_flips_y_and_yaw():
    (x, y, z), q = ros_pose_from_carla((5.0, 2.0, 1.0), (0.0, 0.0, 90.0))
    assert (x, y, z) == (5.0, -2.0, 1.0)
    # Carla yaw +90 deg turns x (forward) towards Carla's +y (right), i.e. ROS -y
    np.testing.assert_allclose(rotate(q, [1, 0, 0]), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(quaternion_from_rpy(0.3, -0.2, 1.0)), 1.0)
    # Carla pitch +10 deg raises the nose: forward gets a +z component in ROS too
    _, q = ros_pose_from_carla((0, 0, 0), (0.0, 10.0, 0.0))
    assert rotate(q, [1, 0, 0])[2] == pytest.approx(math.sin(math.radians(10)))


def test_crosswalks_split_into_closed_polygons():
    a = [(0, 0), (4, 0), (4, 10), (0, 10), (0, 0)]
    b = [(20, 0), (23, 0), (23, 8), (20, 8), (20, 0)]
    polys = split_closed_polygons(a + b)
    assert len(polys) == 2 and polys[0].shape == (4, 2) and polys[1][0].tolist() == [20, 0]


def test_crossing_layout_puts_groups_at_the_two_kerbs():
    zebra = np.array([(0, 0), (4, 0), (4, 10), (0, 10)], float)   # 10 m across the road (y)
    lay = crossing_layout(zebra, n_standing=3, n_walking=2, spacing_m=0.8, kerb_offset_m=1.0)
    np.testing.assert_allclose(lay.centre, [2, 5])
    assert abs(abs(lay.axis[1]) - 1.0) < 1e-9 and lay.length_m == pytest.approx(10.0)
    along = lambda p: float((p - lay.centre) @ lay.axis)   # noqa: E731
    assert [round(along(p), 6) for p in lay.standing] == [7.0] * 3          # 2 m past the far end
    assert [round(along(p), 6) for p in lay.walker_starts] == [-6.0] * 2   # 1 m before the near end
    assert [round(along(p), 6) for p in lay.walker_goals] == [6.0] * 2
    spread = sorted(float(p[0]) for p in lay.standing)
    np.testing.assert_allclose(np.diff(spread), [0.8, 0.8])
    with pytest.raises(ValueError, match="3 vertices"):
        crossing_layout(zebra[:2], 1, 1)


def test_scene_options_are_validated():
    assert SceneOptions().validated().lidar_channels == 64
    with pytest.raises(ValueError, match="fixed_delta_s"):
        SceneOptions(fixed_delta_s=0.5).validated()
    with pytest.raises(ValueError, match="port"):
        SceneOptions(port=0).validated()


@pytest.mark.skipif(HAVE_CARLA, reason="the carla module is installed here")
def test_without_carla_module_says_so_and_exits_1():
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:1")   # no master needed either
    out = subprocess.run([sys.executable, BRIDGE], capture_output=True, text=True, timeout=60,
                         env=env)
    assert out.returncode == 1
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "carla Python module is not installed" in lines[0], out.stderr


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(not HAVE_CARLA, reason="no carla module (pip install carla==0.9.16) to test "
                    "the no-server exit with")
def test_without_server_says_so_and_exits_1(tmp_path):
    master_port, carla_port = free_port(), free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % master_port,
               ROS_LOG_DIR=str(tmp_path), ROS_HOME=str(tmp_path))
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(master_port)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", master_port), 1).close()
                break
            except OSError:
                assert time.time() < deadline, "rosmaster did not start"
                time.sleep(0.1)
        out = subprocess.run([sys.executable, BRIDGE, "_port:=%d" % carla_port,
                              "_timeout_s:=1.0"], capture_output=True, text=True, timeout=120,
                             env=env)
    finally:
        master.terminate()
        master.wait(30)
    assert out.returncode == 1
    fatal = [line for line in (out.stdout + out.stderr).splitlines() if "carla_bridge:" in line]
    assert len(fatal) == 1 and "no Carla server at 127.0.0.1:%d" % carla_port in fatal[0], \
        out.stdout + out.stderr

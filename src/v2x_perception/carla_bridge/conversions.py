"""Pure conversions for the Carla bridge: no ``carla`` and no ROS import.

Carla (Unreal) uses a left-handed frame: x forward, y right, z up, angles in degrees. ROS
(REP-103) is right-handed: x forward, y left, z up. So y flips, and roll stays while pitch and
yaw change sign (as carla_ros_bridge does).
"""

import dataclasses
import math
from typing import List, Sequence, Tuple

import numpy as np

#: carla.LidarMeasurement.raw_data: float32 x, y, z, intensity per point (Carla >= 0.9.10)
CARLA_LIDAR_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4")])


def lidar_points_from_raw(raw_data) -> np.ndarray:
    """``LidarMeasurement.raw_data`` -> structured float32 array (x, y, z, intensity) in the
    sensor's ROS frame (y to the left) [m]. ValueError for a buffer that is not whole points."""
    buf = memoryview(raw_data).cast("B")
    if len(buf) % CARLA_LIDAR_DTYPE.itemsize:
        raise ValueError("lidar buffer of %d bytes is not a whole number of 16-byte points"
                         % len(buf))
    pts = np.frombuffer(buf, dtype=CARLA_LIDAR_DTYPE).copy()
    pts["y"] *= -1.0
    return pts


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation R = Rz(yaw) Ry(pitch) Rx(roll) [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def ros_pose_from_carla(location_m: Sequence[float], rotation_deg: Sequence[float]):
    """Carla location (x, y, z) [m] and rotation (roll, pitch, yaw) [deg] -> ROS translation
    (x, y, z) [m] and quaternion (x, y, z, w)."""
    x, y, z = location_m
    roll, pitch, yaw = (math.radians(a) for a in rotation_deg)
    return (float(x), -float(y), float(z)), quaternion_from_rpy(roll, -pitch, -yaw)


def split_closed_polygons(points_xy: Sequence[Sequence[float]], tol_m: float = 1e-3) -> List[np.ndarray]:
    """``Map.get_crosswalks()`` gives the vertices of all crosswalks in one list, each polygon
    closed by repeating its first vertex. Returns one (N, 2) array per polygon (the repeated
    vertex dropped); an unclosed tail is returned as a polygon of its own."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    polygons, start = [], 0
    i = 1
    while i < len(pts):
        if i - start >= 3 and np.hypot(*(pts[i] - pts[start])) <= tol_m:
            polygons.append(pts[start:i].copy())
            start = i + 1
            i = start + 1
            continue
        i += 1
    if len(pts) - start >= 3:
        polygons.append(pts[start:].copy())
    return polygons


@dataclasses.dataclass
class CrossingLayout:
    """Where the paper's scene goes on one zebra crossing (Carla x, y [m])."""

    centre: np.ndarray             #: crossing centre
    axis: np.ndarray               #: unit vector along the crossing (across the road)
    length_m: float                #: extent of the crossing along ``axis``
    standing: List[np.ndarray]     #: standing pedestrians, beyond the far end (kerb)
    walker_starts: List[np.ndarray]
    walker_goals: List[np.ndarray]


def crossing_layout(polygon_xy: np.ndarray, n_standing: int, n_walking: int,
                    spacing_m: float = 0.8, kerb_offset_m: float = 1.0) -> CrossingLayout:
    """Standing group on the pavement ``2 kerb_offset_m`` beyond one end of the crossing, walking
    group starting ``kerb_offset_m`` beyond the other end with goals ``kerb_offset_m`` beyond
    the first: they cross towards the waiting group. The crossing
    axis is the long principal axis of the polygon (a zebra is longer across the road than
    wide); people of a group stand ``spacing_m`` apart across that axis."""
    poly = np.asarray(polygon_xy, float).reshape(-1, 2)
    if len(poly) < 3:
        raise ValueError("a crosswalk polygon needs >= 3 vertices, got %d" % len(poly))
    centre = poly.mean(axis=0)
    _, _, vt = np.linalg.svd(poly - centre)
    axis = vt[0] / np.linalg.norm(vt[0])
    side = np.array([-axis[1], axis[0]])
    proj = (poly - centre) @ axis
    lo, hi = float(proj.min()), float(proj.max())

    def group(end, n):
        offsets = (np.arange(n) - (n - 1) / 2.0) * spacing_m
        return [centre + axis * end + side * o for o in offsets]

    far, near = hi + kerb_offset_m, lo - kerb_offset_m
    return CrossingLayout(centre=centre, axis=axis, length_m=hi - lo,
                          standing=group(hi + 2.0 * kerb_offset_m, n_standing), walker_starts=group(near, n_walking),
                          walker_goals=group(far, n_walking))

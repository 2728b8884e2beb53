"""A spinning 3D lidar in the scenario world (the paper's Carla software-in-the-loop path).

The 2D scenario world is extruded: a ground plane at z = 0, kerbs, walls and fences as vertical
faces of a height per kind, poles and pedestrians as vertical cylinders (ellipses as elliptic
cylinders). Every beam is cast analytically: the 2D ray functions of :mod:`.geometry` give the
horizontal distance to each primitive per azimuth, and a beam of elevation ``e`` hits it if its
height there, ``z0 + s tan(e)``, lies on the primitive. Ground truth labels come with the points.
"""

from dataclasses import dataclass

import numpy as np

from .geometry import (directions_from_angles, ray_circle_distances, ray_ellipse_distances,
                       ray_segment_distances)
from .simulator import pedestrian_primitives

#: Heights of the extruded world [m].
SEGMENT_HEIGHTS_M = {"kerb": 0.12, "wall": 4.0, "fence": 1.2}
POLE_HEIGHT_M = 2.5
PEDESTRIAN_HEIGHT_M = 1.75

#: Point labels.
GROUND, KERB, STATIC, PEDESTRIAN = 0, 1, 2, 3


@dataclass(frozen=True)
class Lidar3DModel:
    """A 64-channel spinning lidar (HDL-64-like defaults; Carla's ``sensor.lidar.ray_cast``)."""

    channels: int = 64
    elevation_min_deg: float = -24.8
    elevation_max_deg: float = 2.0
    azimuth_step_deg: float = 0.2
    range_max_m: float = 60.0
    noise_std_m: float = 0.02
    mount_height_m: float = 1.8   # sensor above the ground [m]

    def azimuths_rad(self):
        n = int(round(360.0 / self.azimuth_step_deg))
        return np.radians(-180.0 + self.azimuth_step_deg * np.arange(n))

    def elevations_rad(self):
        return np.radians(np.linspace(self.elevation_min_deg, self.elevation_max_deg, self.channels))

    def cast(self, world, pedestrian_states, sensor_xy_yaw, rng=None):
        """One revolution from a sensor at ``(x, y, yaw)`` in the map, mount_height_m above ground.

        :return: ``(points, labels, ids)``: ``(N, 3)`` float32 points in the sensor frame
            (x forward, z up) [m], ``(N,)`` labels (GROUND, KERB, STATIC, PEDESTRIAN) and
            ``(N,)`` pedestrian ids (-1 for anything else).
        """
        x0, y0, yaw = (float(v) for v in sensor_xy_yaw)
        az = self.azimuths_rad()
        el = self.elevations_rad()
        tan_el = np.tan(el)[None, :]
        dirs = directions_from_angles(az + yaw)
        origin = (x0, y0)
        z0 = self.mount_height_m

        best = np.full((az.size, el.size), np.inf)       # horizontal distance [m]
        label = np.full(best.shape, -1, dtype=np.int8)
        ident = np.full(best.shape, -1, dtype=np.int32)

        def consider(horizontal, height, lab, pid=-1, base=0.0):
            # horizontal: (A,) distances to one primitive; hit where the beam's height is on it.
            s = horizontal[:, None]
            z = z0 + s * tan_el
            hit = np.isfinite(s) & (z >= base) & (z <= base + height) & (s < best)
            best[hit] = np.broadcast_to(s, best.shape)[hit]
            label[hit] = lab
            ident[hit] = pid

        with np.errstate(divide="ignore", invalid="ignore"):
            ground = np.where(el < 0.0, z0 / -np.tan(el), np.inf)
        hit = ground[None, :] < best
        best[hit] = np.broadcast_to(ground[None, :], best.shape)[hit]
        label[hit] = GROUND

        segments = world.segment_array()
        if len(segments):
            dist = ray_segment_distances(origin, dirs, segments)
            for j, seg in enumerate(world.segments):
                h = SEGMENT_HEIGHTS_M.get(seg.kind, 1.0)
                consider(dist[:, j], h, KERB if seg.kind == "kerb" else STATIC)
        poles = world.pole_array()
        if len(poles):
            dist = ray_circle_distances(origin, dirs, poles)
            for j in range(len(poles)):
                consider(dist[:, j], POLE_HEIGHT_M, STATIC)
        circles, circle_ids, ellipses, ellipse_ids = pedestrian_primitives(pedestrian_states)
        if len(circles):
            dist = ray_circle_distances(origin, dirs, circles)
            for j, pid in enumerate(circle_ids):
                consider(dist[:, j], PEDESTRIAN_HEIGHT_M, PEDESTRIAN, pid)
        if len(ellipses):
            dist = ray_ellipse_distances(origin, dirs, ellipses)
            for j, pid in enumerate(ellipse_ids):
                consider(dist[:, j], PEDESTRIAN_HEIGHT_M, PEDESTRIAN, pid)

        rng = rng if rng is not None else np.random.default_rng(0)
        cos_el = np.cos(el)[None, :]
        r = best / cos_el
        keep = np.isfinite(r) & (r <= self.range_max_m)
        r = r + (rng.normal(0.0, self.noise_std_m, r.shape) if self.noise_std_m > 0 else 0.0)
        a_grid = np.broadcast_to(az[:, None], r.shape)
        e_grid = np.broadcast_to(el[None, :], r.shape)
        r, a_grid, e_grid = r[keep], a_grid[keep], e_grid[keep]
        points = np.stack((r * np.cos(e_grid) * np.cos(a_grid), r * np.cos(e_grid) * np.sin(a_grid),
                           r * np.sin(e_grid)), axis=-1).astype(np.float32)
        return points, label[keep], ident[keep]


def ray_box_distances(origin, directions, boxes):
    """Distance from ``origin`` along each unit 3D direction to each axis-aligned box (slabs).

    :param origin: ``(3,)`` [m]; :param directions: ``(N, 3)``; :param boxes: ``(B, 6)`` as
        ``min_x, min_y, min_z, max_x, max_y, max_z`` [m].
    :return: ``(N, B)`` distances [m], ``inf`` where the ray misses (or starts inside).
    """
    d = np.asarray(directions, dtype=float)[:, None, :]
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 6)
    o = np.asarray(origin, dtype=float)[None, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (boxes[None, :, :3] - o) / d
        t2 = (boxes[None, :, 3:] - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=2)
    far = np.nanmin(np.maximum(t1, t2), axis=2)
    hit = (near <= far) & (near > 1e-9)
    return np.where(hit, near, np.inf)


@dataclass(frozen=True)
class DepthCameraModel:
    """A depth camera (RealSense D435-like field of view) as a grid of rays, no noise."""

    cols: int = 80
    rows: int = 60
    hfov_deg: float = 69.0
    vfov_deg: float = 42.0
    range_max_m: float = 5.0

    def rays(self):
        """``(N, 3)`` unit rays in the camera body frame (x forward, y left, z up)."""
        u = np.tan(np.radians(self.hfov_deg) / 2) * (1.0 - 2.0 * (np.arange(self.cols) + 0.5) / self.cols)
        v = np.tan(np.radians(self.vfov_deg) / 2) * (1.0 - 2.0 * (np.arange(self.rows) + 0.5) / self.rows)
        uu, vv = np.meshgrid(u, v)
        rays = np.stack((np.ones(uu.size), uu.ravel(), vv.ravel()), axis=-1)
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def cast(self, boxes, origin, rotation):
        """Points (camera body frame) where the rays of a camera at ``origin`` with body->world
        ``rotation`` (3x3) hit the boxes or the ground z = 0 within range_max_m."""
        body = self.rays()
        world = body @ np.asarray(rotation, dtype=float).T
        dist = ray_box_distances(origin, world, boxes).min(axis=1) if len(boxes) else np.full(len(body), np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            ground = np.where(world[:, 2] < 0.0, -float(origin[2]) / world[:, 2], np.inf)
        t = np.minimum(dist, ground)
        keep = t <= self.range_max_m
        return (body[keep] * t[keep, None]).astype(np.float32)


def rotation_yaw_pitch(yaw_rad, pitch_rad):
    """Body -> world rotation of a camera turned by yaw about z, then pitched up by pitch."""
    cy, sy, cp, sp = np.cos(yaw_rad), np.sin(yaw_rad), np.cos(pitch_rad), np.sin(pitch_rad)
    yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    pitch = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])  # nose up for pitch > 0
    return yaw @ pitch

"""The paper's range filter in polar coordinates, and global <-> vehicle-local frames.

Range model of a vehicle: a circular sector about the vehicle position, radius ``radius_m``,
opening angle ``fov_rad`` centred on the vehicle heading (``fov_rad >= 2 pi``: all round). As
in the paper, the detection range (given in the global frame), the vehicle and the objects are
expressed in polar coordinates (r, theta) about the vehicle: the range becomes
``r <= radius`` and ``theta in [heading - fov/2, heading + fov/2]``; theta is compared modulo
2 pi so sectors that straddle +-pi work. Both bounds are inclusive.

Local frame of a vehicle ("base_link"): origin at the vehicle position, x along its heading,
y to the left. Velocities stay over ground (not relative to the vehicle), rotated into the
local axes; covariances are rotated as R^T P R.
"""

import dataclasses
import math
from typing import List, Sequence, Tuple

import numpy as np

from v2x_perception.rsu.batch import ObjectBatch

TWO_PI = 2.0 * math.pi


@dataclasses.dataclass
class RangeModel:
    """Detection range of one vehicle.

    :param radius_m: range [m], > 0.
    :param fov_rad: full opening angle [rad] centred on the heading; >= 2 pi is all-round.
    """

    radius_m: float = 50.0
    fov_rad: float = TWO_PI

    def __post_init__(self):
        if not self.radius_m > 0.0 or not self.fov_rad > 0.0:
            raise ValueError('radius_m and fov_rad must be positive: %r' % (self,))

    @classmethod
    def from_degrees(cls, radius_m: float, fov_deg: float) -> 'RangeModel':
        return cls(float(radius_m), math.radians(float(fov_deg)))


def wrap_angle(a):
    """Wrap to [-pi, pi) (vectorised)."""
    return np.mod(np.asarray(a, dtype=float) + math.pi, TWO_PI) - math.pi


def to_polar(points: np.ndarray, origin: Sequence[float]) -> Tuple[np.ndarray, np.ndarray]:
    """(r, theta) of ``points`` (N, 2) about ``origin``; theta in the global frame, [-pi, pi]."""
    d = np.asarray(points, dtype=float).reshape(-1, 2) - np.asarray(origin, dtype=float)
    return np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0])


def in_range(points: np.ndarray, ego_pos: Sequence[float], ego_yaw: float,
             model: RangeModel) -> np.ndarray:
    """Boolean mask of ``points`` (global frame) inside the vehicle's detection range."""
    r, theta = to_polar(points, ego_pos)
    inside = r <= model.radius_m
    if model.fov_rad >= TWO_PI:
        return inside
    # The sector [theta_min, theta_min + fov] in polar coordinates about the vehicle; the
    # offset from theta_min is taken modulo 2 pi, which handles sectors across +-pi.
    theta_min = ego_yaw - 0.5 * model.fov_rad
    offset = np.mod(theta - theta_min, TWO_PI)
    # An offset a hair below 2 pi is the lower edge itself seen from the other side.
    in_sector = (offset <= model.fov_rad) | (offset >= TWO_PI - 1e-12)
    # r == 0 has no direction: an object at the vehicle is within any sector.
    return inside & (in_sector | (r == 0.0))


def rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def global_to_local(batch: ObjectBatch, ego_pos: Sequence[float], ego_yaw: float) -> ObjectBatch:
    """``batch`` (global frame) in the local frame of a vehicle at ``ego_pos``, ``ego_yaw``."""
    rot = rotation(ego_yaw)  # local -> global
    out = dataclasses.replace(batch)
    out.pos = (batch.pos - np.asarray(ego_pos, dtype=float)) @ rot  # = R^T (p - e) per row
    out.vel = batch.vel @ rot
    out.pos_cov = rot.T @ batch.pos_cov @ rot
    out.vel_cov = rot.T @ batch.vel_cov @ rot
    out.yaw = wrap_angle(batch.yaw - ego_yaw)
    return out


def local_to_global(batch: ObjectBatch, ego_pos: Sequence[float], ego_yaw: float) -> ObjectBatch:
    """Inverse of :func:`global_to_local`."""
    rot = rotation(ego_yaw)
    out = dataclasses.replace(batch)
    out.pos = batch.pos @ rot.T + np.asarray(ego_pos, dtype=float)
    out.vel = batch.vel @ rot.T
    out.pos_cov = rot @ batch.pos_cov @ rot.T
    out.vel_cov = rot @ batch.vel_cov @ rot.T
    out.yaw = wrap_angle(batch.yaw + ego_yaw)
    return out


def select_for_vehicles(points: np.ndarray, vehicles: Sequence[Tuple[Sequence[float], float,
                                                                       RangeModel]]
                        ) -> List[np.ndarray]:
    """Indices of ``points`` inside each vehicle's range: [(ego_pos, ego_yaw, model), ...].

    A KD-tree over the points prunes by radius first, so the polar test runs only on the
    candidates of each vehicle (100 vehicles x 20,000 objects stays in milliseconds).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(vehicles):
        return []
    if len(points) == 0:
        return [np.zeros(0, dtype=np.int64) for _ in vehicles]
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    centres = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    # A tiny margin so the KD-tree's own float rounding never drops an object on the edge.
    radii = np.array([v[2].radius_m for v in vehicles]) * (1 + 1e-9) + 1e-9
    candidates = tree.query_ball_point(centres, radii, return_sorted=True)
    out = []
    for (pos, yaw, model), cand in zip(vehicles, candidates):
        cand = np.asarray(cand, dtype=np.int64)
        if len(cand):
            cand = cand[in_range(points[cand], pos, yaw, model)]
        out.append(cand)
    return out


def localise_many(batch: ObjectBatch, selections: Sequence[np.ndarray],
                  vehicles: Sequence[Tuple[Sequence[float], float, RangeModel]]
                  ) -> Tuple[ObjectBatch, np.ndarray]:
    """All vehicles' selections in their local frames at once (one gather, per-row rotations).

    :returns: (batch of every selected object in its vehicle's frame, offsets) where vehicle
        ``k``'s objects are rows ``offsets[k]:offsets[k + 1]``.
    """
    sizes = np.array([len(s) for s in selections], dtype=np.int64)
    offsets = np.r_[0, np.cumsum(sizes)]
    if offsets[-1] == 0:
        return batch.take(np.zeros(0, dtype=np.int64)), offsets
    idx = np.concatenate([np.asarray(s, dtype=np.int64) for s in selections])
    owner = np.repeat(np.arange(len(selections)), sizes)
    ego_pos = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)[owner]
    ego_yaw = np.array([v[1] for v in vehicles], dtype=float)[owner]
    out = batch.take(idx)
    c, s = np.cos(ego_yaw), np.sin(ego_yaw)
    rot = np.empty((len(idx), 2, 2))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
    rot_t = np.swapaxes(rot, 1, 2)
    d = out.pos - ego_pos
    out.pos = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    v = out.vel
    out.vel = np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=1)
    out.pos_cov = rot_t @ out.pos_cov @ rot
    out.vel_cov = rot_t @ out.vel_cov @ rot
    out.yaw = wrap_angle(out.yaw - ego_yaw)
    return out, offsets

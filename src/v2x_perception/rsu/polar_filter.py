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
import itertools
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


def _in_range_rows(d, radius, yaw, fov):
    """:func:`in_range` with per-row parameters: ``d`` (N, 2) offsets point - vehicle, and the
    radius, heading and opening angle of each row's vehicle (same arithmetic, vectorised)."""
    r = np.hypot(d[:, 0], d[:, 1])
    inside = r <= radius
    sector = np.flatnonzero(fov < TWO_PI)
    if len(sector):
        fs = fov[sector]
        theta = np.arctan2(d[sector, 1], d[sector, 0])
        offset = np.mod(theta - (yaw[sector] - 0.5 * fs), TWO_PI)
        in_sector = (offset <= fs) | (offset >= TWO_PI - 1e-12)
        inside[sector] &= in_sector | (r[sector] == 0.0)
    return inside


def select_flat(points: np.ndarray, vehicles: Sequence[Tuple[Sequence[float], float, RangeModel]]
                ) -> Tuple[np.ndarray, np.ndarray]:
    """:func:`select_for_vehicles` as one index array: vehicle ``k``'s objects are
    ``idx[offsets[k]:offsets[k + 1]]`` (ascending)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    k = len(vehicles)
    if k == 0 or len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(k + 1, dtype=np.int64)
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    centres = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    radius = np.array([v[2].radius_m for v in vehicles], dtype=float)
    # A tiny margin so the KD-tree's own float rounding never drops an object on the edge.
    candidates = tree.query_ball_point(centres, radius * (1 + 1e-9) + 1e-9, return_sorted=True)
    sizes = np.fromiter(map(len, candidates), dtype=np.int64, count=k)
    idx = np.fromiter(itertools.chain.from_iterable(candidates), dtype=np.int64,
                      count=int(sizes.sum()))
    owner = np.repeat(np.arange(k), sizes)
    # The polar test on all candidates of all vehicles at once (per-row vehicle parameters).
    yaw = np.array([v[1] for v in vehicles], dtype=float)
    fov = np.array([v[2].fov_rad for v in vehicles], dtype=float)
    d = np.take(points, idx, axis=0) - np.take(centres, owner, axis=0)
    keep = _in_range_rows(d, radius[owner], yaw[owner], fov[owner])
    offsets = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner[keep], minlength=k), out=offsets[1:])
    return idx[keep], offsets


def select_for_vehicles(points: np.ndarray, vehicles: Sequence[Tuple[Sequence[float], float,
                                                                       RangeModel]]
                        ) -> List[np.ndarray]:
    """Indices of ``points`` inside each vehicle's range: [(ego_pos, ego_yaw, model), ...].

    A KD-tree over the points prunes by radius first, then the polar test runs once on the
    candidates of all vehicles (100 vehicles x 20,000 objects stays in milliseconds).
    """
    if not len(vehicles):
        return []
    idx, offsets = select_flat(points, vehicles)
    return [idx[offsets[k]:offsets[k + 1]] for k in range(len(vehicles))]


def _rotate_cov_into(p: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``R^T P R`` per row, ``R = [[c, -s], [s, c]]`` (any 2x2 ``P``), written out."""
    a, b, e, d = p[:, 0, 0], p[:, 0, 1], p[:, 1, 0], p[:, 1, 1]
    m00, m01 = c * a + s * e, c * b + s * d  # R^T P
    m10, m11 = c * e - s * a, c * d - s * b
    out = np.empty_like(p)
    out[:, 0, 0], out[:, 0, 1] = m00 * c + m01 * s, m01 * c - m00 * s
    out[:, 1, 0], out[:, 1, 1] = m10 * c + m11 * s, m11 * c - m10 * s
    return out


def localise_flat(batch: ObjectBatch, idx: np.ndarray, offsets: np.ndarray,
                  vehicles: Sequence[Tuple[Sequence[float], float, RangeModel]]) -> ObjectBatch:
    """Rows ``idx`` of ``batch``, vehicle ``k``'s (``idx[offsets[k]:offsets[k + 1]]``) in its
    local frame: one gather, per-row rotations written out for 2x2."""
    idx = np.asarray(idx, dtype=np.int64)
    out = batch.take(idx)
    if len(idx) == 0:
        return out
    owner = np.repeat(np.arange(len(vehicles)), np.diff(offsets))
    ego_pos = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    ego_yaw = np.array([v[1] for v in vehicles], dtype=float)
    cv, sv = np.cos(ego_yaw), np.sin(ego_yaw)
    c, s = cv[owner], sv[owner]
    dx, dy = out.pos[:, 0] - ego_pos[owner, 0], out.pos[:, 1] - ego_pos[owner, 1]
    out.pos = np.stack([c * dx + s * dy, c * dy - s * dx], axis=1)
    vx, vy = out.vel[:, 0], out.vel[:, 1]
    out.vel = np.stack([c * vx + s * vy, c * vy - s * vx], axis=1)
    out.pos_cov = _rotate_cov_into(out.pos_cov, c, s)
    out.vel_cov = _rotate_cov_into(out.vel_cov, c, s)
    out.yaw = wrap_angle(out.yaw - ego_yaw[owner])
    return out

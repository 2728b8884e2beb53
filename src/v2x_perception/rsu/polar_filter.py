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

from v2x_perception.v2x.batch import ObjectBatch, argsort_pairs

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


def _grid_candidates(points: np.ndarray, centres: np.ndarray, reach: np.ndarray):
    """(owner, idx): every point within ``reach[k]`` of centre ``k`` (and some farther), from a
    grid of cells half the largest reach wide; None where the grid does not apply (non-finite
    input, or far more cells than points)."""
    if not (np.isfinite(points).all() and np.isfinite(centres).all() and
            np.isfinite(reach).all()) or not reach.max() > 0:
        return None
    cell = 0.5 * float(reach.max())
    x0, y0 = points.min(axis=0)
    gx = np.floor((points[:, 0] - x0) / cell).astype(np.int64)
    gy = np.floor((points[:, 1] - y0) / cell).astype(np.int64)
    w, h = int(gx.max()) + 1, int(gy.max()) + 1
    if w * h > 4 * len(points) + 65536:
        return None
    key = gy * w + gx
    order = np.argsort(key.astype(np.uint16) if w * h <= 2 ** 16 else key, kind='stable')
    first = np.zeros(w * h + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=w * h), out=first[1:])
    # Each centre's block of cells, widened by a margin against the rounding of the cell
    # coordinates, clipped to the grid; one key range per row of the block.
    margin = reach * (1.0 + 1e-6) + 1e-6 * (np.abs(centres).max() + np.abs(points).max() + 1.0)
    lo_x = np.clip(np.floor((centres[:, 0] - margin - x0) / cell), 0, w - 1).astype(np.int64)
    hi_x = np.clip(np.floor((centres[:, 0] + margin - x0) / cell), -1, w - 1).astype(np.int64)
    lo_y = np.clip(np.floor((centres[:, 1] - margin - y0) / cell), 0, h).astype(np.int64)
    hi_y = np.clip(np.floor((centres[:, 1] + margin - y0) / cell), -1, h - 1).astype(np.int64)
    rows = np.where(hi_x >= lo_x, np.maximum(hi_y - lo_y + 1, 0), 0)
    vehicle = np.repeat(np.arange(len(centres)), rows)
    row = np.arange(int(rows.sum())) - np.repeat(np.cumsum(rows) - rows - lo_y, rows)
    start = first[row * w + lo_x[vehicle]]
    count = first[row * w + hi_x[vehicle] + 1] - start
    total = int(count.sum())
    owner = np.repeat(vehicle, count)
    at = np.arange(total) - np.repeat(np.cumsum(count) - count - start, count)
    return owner, order[at]


def select_flat(points: np.ndarray, vehicles: Sequence[Tuple[Sequence[float], float, RangeModel]]
                ) -> Tuple[np.ndarray, np.ndarray]:
    """:func:`select_for_vehicles` as one index array: vehicle ``k``'s objects are
    ``idx[offsets[k]:offsets[k + 1]]`` (ascending)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    k = len(vehicles)
    if k == 0 or len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(k + 1, dtype=np.int64)
    centres = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    radius = np.array([v[2].radius_m for v in vehicles], dtype=float)
    yaw = np.array([v[1] for v in vehicles], dtype=float)
    fov = np.array([v[2].fov_rad for v in vehicles], dtype=float)
    # A tiny margin so the pre-selection's own float rounding never drops an object on the
    # edge; the polar test below decides.
    reach = radius * (1 + 1e-9) + 1e-9
    found = _grid_candidates(points, centres, reach)
    if found is None:
        owner, idx = _tree_candidates(points, centres, reach)
    else:
        owner, idx = found
    # The polar test on all candidates of all vehicles at once (per-row vehicle parameters),
    # after a cheap squared-distance cut (beyond reach, the test fails anyway).
    d = np.take(points, idx, axis=0) - np.take(centres, owner, axis=0)
    dx, dy = d[:, 0], d[:, 1]
    near = np.flatnonzero(dx * dx + dy * dy <= np.take(reach * reach, owner))
    owner, idx, d = np.take(owner, near), np.take(idx, near), np.take(d, near, axis=0)
    keep = np.flatnonzero(_in_range_rows(d, radius[owner], yaw[owner], fov[owner]))
    owner, idx = np.take(owner, keep), np.take(idx, keep)
    if found is not None:  # grid candidates come in cell order: ascending per vehicle
        by_vehicle = argsort_pairs(owner, idx)
        owner, idx = owner[by_vehicle], idx[by_vehicle]
    offsets = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=k), out=offsets[1:])
    return idx, offsets


def _tree_candidates(points, centres, reach):
    """(owner, idx) from a KD-tree ball query, ascending per vehicle."""
    from scipy.spatial import cKDTree

    candidates = cKDTree(points).query_ball_point(centres, reach, return_sorted=True)
    sizes = np.fromiter(map(len, candidates), dtype=np.int64, count=len(centres))
    idx = np.fromiter(itertools.chain.from_iterable(candidates), dtype=np.int64,
                      count=int(sizes.sum()))
    return np.repeat(np.arange(len(centres)), sizes), idx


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


def _rotate_cov_rows(p: np.ndarray, idx: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``R^T P R`` of the rows ``idx`` of ``p``, ``R = [[c, -s], [s, c]]`` per row (any 2x2
    ``P``), written out; the four components gathered straight from ``p``."""
    flat = p.reshape(-1, 4)
    a, b, e, d = (np.take(flat[:, k], idx) for k in range(4))
    m00, m01 = c * a + s * e, c * b + s * d  # R^T P
    m10, m11 = c * e - s * a, c * d - s * b
    out = np.empty((len(idx), 4))
    out[:, 0], out[:, 1] = m00 * c + m01 * s, m01 * c - m00 * s
    out[:, 2], out[:, 3] = m10 * c + m11 * s, m11 * c - m10 * s
    return out.reshape(-1, 2, 2)


_ROTATED = ('pos', 'vel', 'pos_cov', 'vel_cov', 'yaw', 'source_ids')


def localise_flat(batch: ObjectBatch, idx: np.ndarray, offsets: np.ndarray,
                  vehicles: Sequence[Tuple[Sequence[float], float, RangeModel]]) -> ObjectBatch:
    """Rows ``idx`` of ``batch``, vehicle ``k``'s (``idx[offsets[k]:offsets[k + 1]]``) in its
    local frame: one gather per field, per-row rotations written out for 2x2."""
    idx = np.asarray(idx, dtype=np.int64)
    if len(idx) == 0:
        return batch.take(idx)
    owner = np.repeat(np.arange(len(vehicles)), np.diff(offsets))
    ego_pos = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    ego_yaw = np.array([v[1] for v in vehicles], dtype=float)
    c, s = np.take(np.cos(ego_yaw), owner), np.take(np.sin(ego_yaw), owner)
    fields = {f.name: np.take(getattr(batch, f.name), idx, axis=0)
              for f in dataclasses.fields(batch) if f.name not in _ROTATED}
    n = len(idx)
    dx = np.take(batch.pos[:, 0], idx) - np.take(ego_pos[:, 0], owner)
    dy = np.take(batch.pos[:, 1], idx) - np.take(ego_pos[:, 1], owner)
    pos = np.empty((n, 2))
    pos[:, 0], pos[:, 1] = c * dx + s * dy, c * dy - s * dx
    vx, vy = np.take(batch.vel[:, 0], idx), np.take(batch.vel[:, 1], idx)
    vel = np.empty((n, 2))
    vel[:, 0], vel[:, 1] = c * vx + s * vy, c * vy - s * vx
    return ObjectBatch(
        pos=pos, vel=vel, pos_cov=_rotate_cov_rows(batch.pos_cov, idx, c, s),
        vel_cov=_rotate_cov_rows(batch.vel_cov, idx, c, s),
        yaw=wrap_angle(np.take(batch.yaw, idx) - np.take(ego_yaw, owner)),
        source_ids=[batch.source_ids[i] for i in idx] if batch.source_ids is not None else None,
        **fields)

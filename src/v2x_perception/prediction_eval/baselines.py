"""Reference predictors for the validation of the occupancy prediction (ROS-free, numpy only).

* Constant velocity with sampled heading (the strong simple baseline of the pedestrian-prediction
  literature, e.g. Schöller et al., "What the constant velocity model can teach us about pedestrian
  motion prediction", RA-L 2020): each tracked object keeps its estimated speed; its heading is
  drawn once per Monte Carlo sample from N(estimated heading, sigma^2) and held for the whole
  horizon. The occupancy is the sample mean of the footprint moved along each sample's straight
  line (bilinear, sub-cell), objects combined by probabilistic OR.
* "Nothing moves": the current dynamic occupancy held constant at every horizon (a grid,
  :func:`v2x_perception.prediction_eval.metrics.band_probability` of the current ``dynamic_grid``),
  and for positions the track's current position.

Grids follow :class:`v2x_perception.sim.raster.GridGeometry` (row-major ``(height, width)``,
cell ``(row, col)`` centred at ``origin + (col + 0.5, row + 0.5) * resolution``).
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class TrackState:
    """What a baseline needs of one track at t0 (map frame)."""

    #: Estimated centre [m].
    position_m: np.ndarray
    #: Estimated speed [m/s] and heading [rad, ccw from x].
    speed_mps: float
    heading_rad: float
    #: ``(N, 2)`` footprint cell centres [m] and their probabilities (the last detection).
    footprint_xy_m: np.ndarray
    footprint_p: np.ndarray


def sample_headings(heading_rad, sigma_rad, n_samples, rng):
    """``n_samples`` headings from N(heading, sigma^2) [rad]."""
    return heading_rad + sigma_rad * rng.standard_normal(n_samples)


def cv_positions(position_m, speed_mps, headings_rad, times_s):
    """``(S, K, 2)`` positions at ``times_s`` of S straight lines at constant speed."""
    d = np.stack((np.cos(headings_rad), np.sin(headings_rad)), axis=-1)        # (S, 2)
    t = np.asarray(times_s, dtype=np.float64)
    return np.asarray(position_m, float)[None, None, :] + speed_mps * t[None, :, None] * d[:, None, :]


def splat(geometry, points_xy_m, weights):
    """Bilinear splat of weighted points onto a ``(height, width)`` grid (mass kept inside it)."""
    grid = np.zeros((geometry.height, geometry.width))
    pts = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
    w = np.asarray(weights, dtype=np.float64).ravel()
    if abs(geometry.origin_yaw_rad) > 1e-12:
        raise ValueError("rotated grids are not supported")
    # Continuous cell coordinates with cell centres on integers.
    gx = (pts[:, 0] - geometry.origin_x_m) / geometry.resolution_m - 0.5
    gy = (pts[:, 1] - geometry.origin_y_m) / geometry.resolution_m - 0.5
    x0, y0 = np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)
    ax, ay = gx - x0, gy - y0
    for dx, dy, f in ((0, 0, (1 - ax) * (1 - ay)), (1, 0, ax * (1 - ay)),
                      (0, 1, (1 - ax) * ay), (1, 1, ax * ay)):
        cx, cy = x0 + dx, y0 + dy
        ok = (cx >= 0) & (cx < geometry.width) & (cy >= 0) & (cy < geometry.height)
        np.add.at(grid, (cy[ok], cx[ok]), (w * f)[ok])
    return grid


def cv_sampled_heading_occupancy(geometry, tracks, headings, horizon_s):
    """Occupancy probabilities at ``horizon_s`` of the constant-velocity, sampled-heading model.

    :param tracks: list of :class:`TrackState`.
    :param headings: per track, its ``(S,)`` sampled headings [rad] (:func:`sample_headings`),
        the same for every horizon (one straight line per sample).
    :returns: ``(height, width)`` probabilities in [0, 1].
    """
    not_occupied = np.ones((geometry.height, geometry.width))
    for track, h in zip(tracks, headings):
        cells = np.asarray(track.footprint_xy_m, dtype=np.float64).reshape(-1, 2)
        p = np.asarray(track.footprint_p, dtype=np.float64).ravel()
        if cells.shape[0] == 0 or p.sum() <= 0.0:
            continue
        # The footprint is moved to the filtered position first (as the C++ predictor does).
        offset = np.asarray(track.position_m, float) - (p[:, None] * cells).sum(0) / p.sum()
        shifts = cv_positions(offset, track.speed_mps, h, [horizon_s])[:, 0, :]     # (S, 2)
        pts = (cells[None, :, :] + shifts[:, None, :]).reshape(-1, 2)
        weights = np.broadcast_to(p[None, :] / len(h), (len(h), p.size))
        not_occupied *= 1.0 - np.clip(splat(geometry, pts, weights), 0.0, 1.0)
    return 1.0 - not_occupied

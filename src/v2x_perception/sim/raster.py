"""Rasterisation of pedestrians and static world into boolean grids, and grid comparison.

Grid geometry follows ``nav_msgs/MapMetaData``: cell ``(row, col)`` covers
``[col, col + 1) x [row, row + 1)`` cells of ``resolution_m`` in the grid frame, whose origin
(the corner of cell ``(0, 0)``) is at ``(origin_x_m, origin_y_m)`` in map, rotated by
``origin_yaw_rad``. Arrays are ``(height, width)``, row-major like ``OccupancyGrid.data``
(``data[row * width + col]``).

A cell is occupied by a shape if its **centre** lies inside or on the boundary (closed test,
tolerance :data:`BORDER_TOLERANCE_M`). Segments have no area; they occupy the cells whose centre
is within ``segment_half_width_m`` (default half a cell) of the segment.
"""

from dataclasses import dataclass

import numpy as np

#: A centre within this distance outside a boundary still counts as on it [m].
BORDER_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class GridGeometry:
    """Size and placement of a grid (the fields of ``nav_msgs/MapMetaData``)."""

    resolution_m: float
    width: int
    height: int
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    origin_yaw_rad: float = 0.0

    def __post_init__(self):
        if not self.resolution_m > 0.0:
            raise ValueError("resolution_m must be > 0, got %r" % self.resolution_m)
        if self.width < 0 or self.height < 0:
            raise ValueError("width and height must be >= 0, got %r x %r"
                             % (self.width, self.height))

    def cell_centres(self):
        """``(height, width, 2)`` map coordinates [m] of the cell centres."""
        cols = (np.arange(self.width) + 0.5) * self.resolution_m
        rows = (np.arange(self.height) + 0.5) * self.resolution_m
        gx, gy = np.meshgrid(cols, rows)
        c, s = np.cos(self.origin_yaw_rad), np.sin(self.origin_yaw_rad)
        return np.stack((self.origin_x_m + c * gx - s * gy,
                         self.origin_y_m + s * gx + c * gy), axis=-1)

    def map_to_cell(self, x_m, y_m):
        """``(row, col)`` of the cell containing map point ``(x_m, y_m)`` (may be outside)."""
        c, s = np.cos(self.origin_yaw_rad), np.sin(self.origin_yaw_rad)
        dx, dy = x_m - self.origin_x_m, y_m - self.origin_y_m
        gx, gy = c * dx + s * dy, -s * dx + c * dy
        return (int(np.floor(gy / self.resolution_m)), int(np.floor(gx / self.resolution_m)))

    def empty(self):
        """An all-False ``(height, width)`` grid."""
        return np.zeros((self.height, self.width), dtype=bool)


def rasterise_circles(geometry, circles, grid=None):
    """Mark cells whose centre is inside a circle ``(cx, cy, radius)`` [m]."""
    grid = geometry.empty() if grid is None else grid
    centres = geometry.cell_centres()
    for cx, cy, radius in np.asarray(circles, dtype=float).reshape(-1, 3):
        d = np.hypot(centres[..., 0] - cx, centres[..., 1] - cy)
        grid |= d <= radius + BORDER_TOLERANCE_M
    return grid


def rasterise_ellipses(geometry, ellipses, grid=None):
    """Mark cells whose centre is inside an ellipse ``(cx, cy, semi_x, semi_y, yaw)``."""
    grid = geometry.empty() if grid is None else grid
    centres = geometry.cell_centres()
    for cx, cy, a, b, yaw in np.asarray(ellipses, dtype=float).reshape(-1, 5):
        dx, dy = centres[..., 0] - cx, centres[..., 1] - cy
        c, s = np.cos(yaw), np.sin(yaw)
        u, v = c * dx + s * dy, -s * dx + c * dy
        # Closed test with the tolerance applied in metres along the semi-axes.
        grid |= (u / (a + BORDER_TOLERANCE_M)) ** 2 + (v / (b + BORDER_TOLERANCE_M)) ** 2 <= 1.0
    return grid


def rasterise_segments(geometry, segments, segment_half_width_m=None, grid=None):
    """Mark cells whose centre is within ``segment_half_width_m`` of a segment.

    :param segments: ``(M, 4)`` segments ``x1, y1, x2, y2`` [m].
    :param segment_half_width_m: default half a cell [m].
    """
    from .geometry import distance_to_boundaries
    grid = geometry.empty() if grid is None else grid
    half_width = segment_half_width_m
    if half_width is None:
        half_width = 0.5 * geometry.resolution_m
    segments = np.asarray(segments, dtype=float).reshape(-1, 4)
    if segments.shape[0] == 0 or grid.size == 0:
        return grid
    centres = geometry.cell_centres().reshape(-1, 2)
    for seg in segments:
        d = distance_to_boundaries(centres, segments=seg[None, :])
        grid |= (d <= half_width + BORDER_TOLERANCE_M).reshape(grid.shape)
    return grid


def rasterise_world(geometry, world, segment_half_width_m=None, grid=None):
    """Mark the cells covered by the static :class:`~.scenario.World` (segments and poles)."""
    grid = rasterise_segments(geometry, world.segment_array(), segment_half_width_m, grid)
    return rasterise_circles(geometry, world.pole_array(), grid)


@dataclass(frozen=True)
class GridComparison:
    """Per-cell agreement of an estimated occupied-cell grid with the ground truth."""

    #: Truth occupied, estimate occupied.
    hits: int
    #: Truth occupied, estimate free.
    misses: int
    #: Truth free, estimate occupied.
    false_alarms: int
    #: Truth free, estimate free.
    correct_rejections: int

    @property
    def iou(self):
        """Intersection over union of the occupied cells; 1.0 if both are empty."""
        union = self.hits + self.misses + self.false_alarms
        return 1.0 if union == 0 else self.hits / union

    @property
    def precision(self):
        """Hits over estimated occupied cells; 1.0 if nothing was estimated occupied."""
        estimated = self.hits + self.false_alarms
        return 1.0 if estimated == 0 else self.hits / estimated

    @property
    def recall(self):
        """Hits over truly occupied cells; 1.0 if nothing is truly occupied."""
        truth = self.hits + self.misses
        return 1.0 if truth == 0 else self.hits / truth


def compare_grids(estimate, truth, mask=None):
    """Count per-cell hits, misses, false alarms and correct rejections.

    :param estimate: boolean ``(H, W)`` grid (True = occupied).
    :param truth: boolean ``(H, W)`` grid of the same shape.
    :param mask: optional boolean grid; only cells where it is True are counted (e.g. the cells
        the sensor can observe).
    :rtype: GridComparison
    """
    estimate = np.asarray(estimate, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    if estimate.shape != truth.shape:
        raise ValueError("grid shapes differ: estimate %s, truth %s"
                         % (estimate.shape, truth.shape))
    if mask is None:
        mask = np.ones_like(truth)
    mask = np.asarray(mask, dtype=bool)
    return GridComparison(int(np.count_nonzero(estimate & truth & mask)),
                          int(np.count_nonzero(~estimate & truth & mask)),
                          int(np.count_nonzero(estimate & ~truth & mask)),
                          int(np.count_nonzero(~estimate & ~truth & mask)))

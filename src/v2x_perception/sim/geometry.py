"""Exact 2D ray casting against segments, circles and ellipses (numpy, vectorised).

All functions take one ray origin (the lidar) and ``N`` unit direction vectors and return, per
beam and primitive, the ray parameter ``t`` [m] of the first boundary crossing with ``t >= 0``,
or ``inf`` where the ray misses. The tests are closed-form (no sampling), so results are exact up
to floating point.

Conventions (chosen once, tested in ``test/python/test_sim_geometry.py``):

* **Tangent** rays (discriminant exactly 0) count as hits: a beam grazing a circle returns.
* **Origin inside** a circle/ellipse: the ray hits the boundary where it leaves the shape
  (the smallest root with ``t >= 0``), as a sensor inside a hollow body would see its wall.
* **Segment endpoints** are part of the segment (closed interval, tolerance :data:`EPSILON`).
* **Parallel** rays never hit a segment; a ray **collinear** with a segment hits its nearest
  point (``t = 0`` if the origin lies on the segment).
"""

import numpy as np

#: Tolerance for the segment parameter and for parallelism tests [dimensionless].
EPSILON = 1e-12


def directions_from_angles(angles_rad):
    """Unit direction vectors for beam angles.

    :param angles_rad: ``(N,)`` beam angles [rad], counter-clockwise from the x axis.
    :return: ``(N, 2)`` array of unit vectors.
    """
    angles_rad = np.asarray(angles_rad, dtype=float)
    return np.stack((np.cos(angles_rad), np.sin(angles_rad)), axis=-1)


def ray_segment_distances(origin, directions, segments):
    """Distance from ``origin`` along each direction to each segment.

    All rays share one origin, so the per-beam work is two matrix products and a few
    element-wise operations (``t = cross(p, e) / cross(d, e)``, ``s = cross(p, d) / cross(d, e)``
    with ``p`` the first endpoint relative to the origin and ``e`` the segment vector).

    :param origin: ``(2,)`` ray origin [m].
    :param directions: ``(N, 2)`` unit direction vectors.
    :param segments: ``(M, 4)`` segments as ``x1, y1, x2, y2`` [m].
    :return: ``(N, M)`` distances [m], ``inf`` where the ray misses.
    """
    directions = np.asarray(directions, dtype=float).reshape(-1, 2)
    segments = np.asarray(segments, dtype=float).reshape(-1, 4)
    if segments.shape[0] == 0:
        return np.full((directions.shape[0], 0), np.inf)
    px = segments[:, 0] - float(origin[0])
    py = segments[:, 1] - float(origin[1])
    ex = segments[:, 2] - segments[:, 0]
    ey = segments[:, 3] - segments[:, 1]
    t_num = px * ey - py * ex                                 # (M,) cross(p, e)
    denom = directions @ np.stack((ey, -ex))                  # (N, M) cross(d, e)
    s_num = directions @ np.stack((-py, px))                  # (N, M) cross(p, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = t_num / denom
        s = s_num / denom
        # Exactly parallel rays give inf/nan here, which fail every comparison: no hit.
        hit = (t >= 0.0) & (s >= -EPSILON) & (s <= 1.0 + EPSILON)
    dist = np.where(hit, t, np.inf)

    # Collinear: origin on the segment's supporting line and the ray along it.
    seg_len = np.hypot(ex, ey)
    on_line = np.abs(t_num) <= EPSILON * np.maximum(seg_len, 1.0)
    if np.any(on_line):
        cols = np.nonzero(on_line)[0]
        sub = denom[:, cols]
        collinear = np.abs(sub) <= EPSILON * np.maximum(seg_len[cols], 1.0)
        t1 = directions @ np.stack((px[cols], py[cols]))      # endpoint projections on the ray
        t2 = directions @ np.stack((px[cols] + ex[cols], py[cols] + ey[cols]))
        near = np.maximum(np.minimum(t1, t2), 0.0)
        reach = np.maximum(t1, t2) >= 0.0
        dist[:, cols] = np.where(collinear & reach, near, dist[:, cols])
    return dist


def _smallest_nonnegative_root(qa, qb, qc):
    """Smallest root ``t >= 0`` of ``qa t^2 + 2 qb t + qc = 0`` (``qa > 0``), inf if none.

    ``qb`` is ``(N, K)``; ``qa`` a scalar or ``(N, K)``; ``qc`` broadcasts. Most beams miss most
    shapes, so the roots are only computed where the discriminant is non-negative.
    """
    disc = qb * qb - qa * qc
    hit = disc >= 0.0
    out = np.full(disc.shape, np.inf)
    if hit.any():
        b = qb[hit]
        a = qa[hit] if np.ndim(qa) else qa
        root = np.sqrt(disc[hit])
        t_near = -(b + root) / a
        t = np.where(t_near >= 0.0, t_near, (root - b) / a)
        t[t < 0.0] = np.inf
        out[hit] = t
    return out


def ray_circle_distances(origin, directions, circles):
    """Distance from ``origin`` along each direction to each circle's boundary.

    :param origin: ``(2,)`` ray origin [m].
    :param directions: ``(N, 2)`` unit direction vectors.
    :param circles: ``(K, 3)`` circles as ``cx, cy, radius`` [m].
    :return: ``(N, K)`` distances [m], ``inf`` where the ray misses.
    """
    directions = np.asarray(directions, dtype=float).reshape(-1, 2)
    circles = np.asarray(circles, dtype=float).reshape(-1, 3)
    if circles.shape[0] == 0:
        return np.full((directions.shape[0], 0), np.inf)
    oc = np.stack((float(origin[0]) - circles[:, 0], float(origin[1]) - circles[:, 1]))
    qb = directions @ oc                                    # (N, K) d . (o - c)
    qc = oc[0] * oc[0] + oc[1] * oc[1] - circles[:, 2] ** 2  # (K,)
    return _smallest_nonnegative_root(1.0, qb, qc)


def ray_ellipse_distances(origin, directions, ellipses):
    """Distance from ``origin`` along each direction to each ellipse's boundary.

    The ray is mapped into the ellipse's frame and scaled so that the ellipse becomes the unit
    circle; the ray parameter ``t`` is invariant under this affine map.

    :param origin: ``(2,)`` ray origin [m].
    :param directions: ``(N, 2)`` unit direction vectors.
    :param ellipses: ``(E, 5)`` ellipses as ``cx, cy, semi_axis_x, semi_axis_y, yaw`` [m, m, m,
        m, rad]; ``semi_axis_x`` lies along the ellipse's own x axis, rotated by ``yaw``.
    :return: ``(N, E)`` distances [m], ``inf`` where the ray misses.
    """
    directions = np.asarray(directions, dtype=float).reshape(-1, 2)
    ellipses = np.asarray(ellipses, dtype=float).reshape(-1, 5)
    if ellipses.shape[0] == 0:
        return np.full((directions.shape[0], 0), np.inf)
    cos_y = np.cos(ellipses[:, 4])
    sin_y = np.sin(ellipses[:, 4])
    inv_a = 1.0 / ellipses[:, 2]
    inv_b = 1.0 / ellipses[:, 3]
    ox = float(origin[0]) - ellipses[:, 0]
    oy = float(origin[1]) - ellipses[:, 1]
    # Origin (E,) and directions (N, E) in the scaled ellipse frames.
    o_u = (cos_y * ox + sin_y * oy) * inv_a
    o_v = (-sin_y * ox + cos_y * oy) * inv_b
    d_u = directions @ np.stack((cos_y * inv_a, sin_y * inv_a))
    d_v = directions @ np.stack((-sin_y * inv_b, cos_y * inv_b))
    qa = d_u * d_u + d_v * d_v
    qb = d_u * o_u + d_v * o_v
    qc = o_u * o_u + o_v * o_v - 1.0
    return _smallest_nonnegative_root(qa, qb, qc)


def cast_rays(origin, directions, segments=(), circles=(), ellipses=()):
    """Nearest hit per beam over all primitives (occlusion by the nearest surface).

    Primitives are indexed in the order segments, circles, ellipses, so a hit index ``i`` refers to
    ``segments[i]`` if ``i < M``, to ``circles[i - M]`` if ``i < M + K``, and so on.

    :param origin: ``(2,)`` ray origin [m].
    :param directions: ``(N, 2)`` unit direction vectors.
    :param segments: ``(M, 4)`` segments ``x1, y1, x2, y2`` [m].
    :param circles: ``(K, 3)`` circles ``cx, cy, radius`` [m].
    :param ellipses: ``(E, 5)`` ellipses ``cx, cy, semi_axis_x, semi_axis_y, yaw``.
    :return: ``(distances, hit_index)``: ``(N,)`` nearest distance [m] (``inf`` for no hit) and
        ``(N,)`` int index of the primitive hit (``-1`` for no hit).
    """
    directions = np.asarray(directions, dtype=float).reshape(-1, 2)
    parts = [ray_segment_distances(origin, directions, segments),
             ray_circle_distances(origin, directions, circles),
             ray_ellipse_distances(origin, directions, ellipses)]
    all_dist = np.concatenate(parts, axis=1)
    n = directions.shape[0]
    if all_dist.shape[1] == 0:
        return np.full(n, np.inf), np.full(n, -1, dtype=int)
    index = np.argmin(all_dist, axis=1)
    dist = all_dist[np.arange(n), index]
    index[~np.isfinite(dist)] = -1
    return dist, index


class Pose2D:
    """A rigid 2D transform / pose: position ``(x_m, y_m)`` [m] and heading ``yaw_rad`` [rad].

    ``a.compose(b)`` is ``a * b``: if ``a`` is parent->child and ``b`` child->grandchild, the
    result is parent->grandchild. ``apply`` maps points from the child into the parent frame.
    """

    __slots__ = ("x_m", "y_m", "yaw_rad")

    def __init__(self, x_m=0.0, y_m=0.0, yaw_rad=0.0):
        self.x_m = float(x_m)
        self.y_m = float(y_m)
        self.yaw_rad = float(yaw_rad)

    def __repr__(self):
        return "Pose2D(x_m=%.4f, y_m=%.4f, yaw_rad=%.4f)" % (self.x_m, self.y_m, self.yaw_rad)

    def __eq__(self, other):
        return (isinstance(other, Pose2D) and self.x_m == other.x_m and self.y_m == other.y_m
                and self.yaw_rad == other.yaw_rad)

    def compose(self, other):
        """Return ``self * other``."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return Pose2D(self.x_m + c * other.x_m - s * other.y_m,
                      self.y_m + s * other.x_m + c * other.y_m,
                      normalize_angle(self.yaw_rad + other.yaw_rad))

    def inverse(self):
        """Return the inverse transform."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return Pose2D(-c * self.x_m - s * self.y_m, s * self.x_m - c * self.y_m, -self.yaw_rad)

    def apply(self, points):
        """Map ``(K, 2)`` points [m] from the child frame into the parent frame."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return np.stack((self.x_m + c * points[:, 0] - s * points[:, 1],
                         self.y_m + s * points[:, 0] + c * points[:, 1]), axis=-1)


def normalize_angle(angle_rad):
    """Wrap an angle [rad] into ``[-pi, pi)``."""
    return (angle_rad + np.pi) % (2.0 * np.pi) - np.pi


def distance_to_boundaries(points, segments=(), circles=(), ellipses=(), ellipse_samples=720):
    """Distance from each point to the nearest primitive boundary (for checking lidar hits).

    Exact for segments and circles; ellipses are approximated by ``ellipse_samples`` boundary
    points (error below ``max_semi_axis * (1 - cos(pi / ellipse_samples))``, 0.01 mm for 0.5 m).

    :param points: ``(K, 2)`` points [m].
    :return: ``(K,)`` distances [m] (``inf`` if there are no primitives).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    best = np.full(points.shape[0], np.inf)
    segments = np.asarray(segments, dtype=float).reshape(-1, 4)
    if segments.shape[0]:
        a = segments[None, :, 0:2]
        e = segments[None, :, 2:4] - a
        rel = points[:, None, :] - a
        length2 = np.maximum(np.sum(e * e, axis=-1), EPSILON)
        s = np.clip(np.sum(rel * e, axis=-1) / length2, 0.0, 1.0)
        closest = rel - s[..., None] * e
        best = np.minimum(best, np.min(np.hypot(closest[..., 0], closest[..., 1]), axis=1))
    circles = np.asarray(circles, dtype=float).reshape(-1, 3)
    if circles.shape[0]:
        d = np.hypot(points[:, None, 0] - circles[None, :, 0],
                     points[:, None, 1] - circles[None, :, 1])
        best = np.minimum(best, np.min(np.abs(d - circles[None, :, 2]), axis=1))
    ellipses = np.asarray(ellipses, dtype=float).reshape(-1, 5)
    if ellipses.shape[0]:
        phi = np.linspace(0.0, 2.0 * np.pi, ellipse_samples, endpoint=False)
        for cx, cy, a, b, yaw in ellipses:
            c, s = np.cos(yaw), np.sin(yaw)
            bx = cx + c * a * np.cos(phi) - s * b * np.sin(phi)
            by = cy + s * a * np.cos(phi) + c * b * np.sin(phi)
            d = np.hypot(points[:, None, 0] - bx[None, :], points[:, None, 1] - by[None, :])
            best = np.minimum(best, np.min(d, axis=1))
    return best

"""2D lidar model: beam angles, Gaussian range noise, dropouts and range limits.

The defaults describe a SICK LMS1xx (LMS111-like) as mounted on the paper's Pioneer 3DX:
270 deg field of view, 0.5 deg resolution (541 beams), 25 Hz, 0.05-20 m.

Measurement model, applied per beam to the exact ray-cast distance ``d``
(see :meth:`LidarModel.measure`):

1. ``d`` finite: ``r = max(0, d + n)`` with ``n ~ N(0, range_noise_std_m^2)``.
2. No hit (``d = inf``): ``r = inf``, as SICK drivers report beams without an echo.
3. ``r > range_max_m``: ``r = inf`` (the sensor reports nothing beyond its range).
4. ``r < range_min_m``: kept as measured; real drivers report such ranges and leave the
   filtering to the consumer (who compares against ``LaserScan.range_min``).
5. Dropout (probability ``dropout_rate`` per beam, independent): ``r = inf``, i.e. a lost
   echo looks like a beam that hit nothing, never like a spurious short range.

All beams of one scan are cast at the same instant (the scan's stamp); at the speeds of this
scene the motion during one 40 ms sweep is a few millimetres (documented simplification).
"""

from dataclasses import dataclass, fields, replace

import numpy as np


@dataclass(frozen=True)
class LidarModel:
    """Configuration of the simulated 2D lidar. Beam 0 is at ``-fov_deg / 2`` (right side)."""

    #: Field of view [deg], symmetric about the laser's x axis.
    fov_deg: float = 270.0
    #: Angle between neighbouring beams [deg].
    angle_increment_deg: float = 0.5
    #: Scan rate [Hz].
    rate_hz: float = 25.0
    #: Minimum range reported in ``LaserScan.range_min`` [m].
    range_min_m: float = 0.05
    #: Maximum range [m]; measured ranges beyond it become ``inf``.
    range_max_m: float = 20.0
    #: Standard deviation of the additive Gaussian range noise [m].
    range_noise_std_m: float = 0.012
    #: Probability that a beam loses its echo and returns ``inf`` [0..1].
    dropout_rate: float = 0.001

    def validate(self):
        """Check the configuration.

        :raise ValueError: naming the first invalid field.
        """
        positive = ("fov_deg", "angle_increment_deg", "rate_hz", "range_max_m")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError("%s: must be > 0, got %r" % (name, getattr(self, name)))
        if not 0.0 < self.fov_deg <= 360.0:
            raise ValueError("fov_deg: must be in (0, 360], got %r" % self.fov_deg)
        if not 0.0 <= self.range_min_m < self.range_max_m:
            raise ValueError("range_min_m: must be in [0, range_max_m), got %r" % self.range_min_m)
        if not self.range_noise_std_m >= 0.0:
            raise ValueError("range_noise_std_m: must be >= 0, got %r" % self.range_noise_std_m)
        if not 0.0 <= self.dropout_rate <= 1.0:
            raise ValueError("dropout_rate: must be in [0, 1], got %r" % self.dropout_rate)
        return self

    def with_overrides(self, **overrides):
        """Return a validated copy with some fields replaced."""
        return replace(self, **overrides).validate()

    @staticmethod
    def field_names():
        """Names of the configurable fields (the keys allowed in a scenario's ``lidar`` section)."""
        return tuple(f.name for f in fields(LidarModel))

    @property
    def num_beams(self):
        """Number of beams per scan (541 for the default)."""
        return int(round(self.fov_deg / self.angle_increment_deg)) + 1

    @property
    def angle_min_rad(self):
        """Angle of the first beam [rad]."""
        return -0.5 * np.deg2rad(self.fov_deg)

    @property
    def angle_increment_rad(self):
        """Angle between beams [rad]."""
        return float(np.deg2rad(self.angle_increment_deg))

    @property
    def angle_max_rad(self):
        """Angle of the last beam [rad]."""
        return self.angle_min_rad + (self.num_beams - 1) * self.angle_increment_rad

    @property
    def scan_period_s(self):
        """Time between scans [s] (``LaserScan.scan_time``)."""
        return 1.0 / self.rate_hz

    @property
    def time_increment_s(self):
        """Time between beams [s]: a rotating mirror sweeps 360 deg per scan period."""
        return self.scan_period_s * self.angle_increment_deg / 360.0

    def beam_angles(self):
        """``(num_beams,)`` beam angles [rad] in the laser frame."""
        return self.angle_min_rad + np.arange(self.num_beams) * self.angle_increment_rad

    def measure(self, true_ranges_m, rng):
        """Turn exact ray-cast distances into measured ranges (see the module docstring).

        Draws exactly ``2 * num_beams`` numbers from ``rng`` per call whatever the scene, so a
        seeded run is reproducible even when objects come and go.

        :param true_ranges_m: ``(num_beams,)`` exact distances [m], ``inf`` for no hit.
        :param rng: a :class:`numpy.random.Generator`.
        :return: ``(num_beams,)`` float32 ranges [m].
        """
        true_ranges_m = np.asarray(true_ranges_m, dtype=float)
        noise = rng.standard_normal(true_ranges_m.shape) * self.range_noise_std_m
        dropped = rng.random(true_ranges_m.shape) < self.dropout_rate
        with np.errstate(invalid="ignore"):
            ranges = np.maximum(true_ranges_m + noise, 0.0)
        ranges[~np.isfinite(true_ranges_m)] = np.inf
        ranges[ranges > self.range_max_m] = np.inf
        ranges[dropped] = np.inf
        return ranges.astype(np.float32)


def scan_to_points(ranges_m, angle_min_rad, angle_increment_rad, range_min_m=0.0,
                   range_max_m=np.inf):
    """Cartesian points of the valid returns of a scan, in the laser frame.

    :param ranges_m: ``(N,)`` ranges [m].
    :param angle_min_rad: angle of beam 0 [rad].
    :param angle_increment_rad: angle between beams [rad].
    :param range_min_m: returns below this are dropped [m].
    :param range_max_m: returns above this are dropped [m].
    :return: ``(points, beam_index)``: ``(K, 2)`` points [m] and ``(K,)`` their beam indices.
    """
    ranges_m = np.asarray(ranges_m, dtype=float)
    index = np.nonzero(np.isfinite(ranges_m) & (ranges_m >= range_min_m)
                       & (ranges_m <= range_max_m))[0]
    angles = angle_min_rad + index * angle_increment_rad
    r = ranges_m[index]
    return np.stack((r * np.cos(angles), r * np.sin(angles)), axis=-1), index

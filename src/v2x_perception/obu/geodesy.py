"""Geodetic <-> local Cartesian conversions and rigid-frame algebra for the OBU's GPS section.

Frames (REP-103 axes: x east / y north / z up for world frames, x forward / y left / z up for
bodies; REP-105 naming):

``local`` (default name ``enu``)
    Local Cartesian ENU tangent plane about the vehicle's datum (configured, or the first fix).
``global`` (default name ``map``)
    Local Cartesian ENU tangent plane about the *shared* datum that every station (OBU and RSU)
    is configured with; the frame of the object lists sent to the RSU.

Why local Cartesian ENU and not UTM: UTM coordinates jump by hundreds of km at a zone border
(robot_localization issue #222) and UTM grid north differs from true north by the grid
convergence (up to several degrees), which geonav_transform ignores. An ENU plane is one
continuous Cartesian frame everywhere, and the rotation between the ENU axes at the vehicle and the
ENU axes at the datum (the analogue of grid convergence, :meth:`LocalCartesian.heading_offset_rad`)
is computed exactly instead of being ignored.

All geodesy goes through PROJ (pyproj): ``cart`` (geodetic -> ECEF, WGS-84) and ``topocentric``
(ECEF -> ENU). No hand-written projection formulas.
"""

import dataclasses
import math
from typing import Tuple

import numpy as np
import pyproj
from scipy.spatial.transform import Rotation

WGS84 = "+ellps=WGS84"


class LocalCartesian:
    """ENU tangent plane about a geodetic datum (WGS-84), exact round trip via PROJ.

    :param lat_deg: datum latitude [deg], WGS-84.
    :param lon_deg: datum longitude [deg], WGS-84.
    :param alt_m: datum ellipsoidal height [m].
    :raises ValueError: for non-finite or out-of-range datum coordinates.
    """

    def __init__(self, lat_deg: float, lon_deg: float, alt_m: float = 0.0):
        if not all(math.isfinite(v) for v in (lat_deg, lon_deg, alt_m)):
            raise ValueError("datum must be finite, got (%r, %r, %r)" % (lat_deg, lon_deg, alt_m))
        if not (-90.0 < lat_deg < 90.0 and -180.0 <= lon_deg <= 180.0):
            raise ValueError("datum out of range: lat %r lon %r" % (lat_deg, lon_deg))
        self.lat_deg = float(lat_deg)
        self.lon_deg = float(lon_deg)
        self.alt_m = float(alt_m)
        topo = ("+proj=topocentric %s +lat_0=%.12f +lon_0=%.12f +h_0=%.6f"
                % (WGS84, self.lat_deg, self.lon_deg, self.alt_m))
        # Geodetic (deg, PROJ's lon/lat order) -> ECEF -> ENU in one pipeline.
        self._geo_to_enu = pyproj.Transformer.from_pipeline(
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            "+step +proj=cart %s +step %s" % (WGS84, topo))
        self._ecef_to_enu = pyproj.Transformer.from_pipeline(topo)
        self._geo_to_ecef = pyproj.Transformer.from_pipeline(
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            "+step +proj=cart %s" % WGS84)
        self.origin_ecef = np.array(self._geo_to_ecef.transform(self.lon_deg, self.lat_deg,
                                                                self.alt_m))
        # topocentric is affine in ECEF (p_enu = R (p_ecef - origin)), so R's columns are the images
        # of the ECEF unit vectors: exact to rounding, and it keeps PROJ the only source of geodesy.
        o = np.array(self._ecef_to_enu.transform(*self.origin_ecef))
        cols = [np.array(self._ecef_to_enu.transform(*(self.origin_ecef + e))) - o
                for e in np.eye(3) * 1000.0]
        self.rotation_ecef_to_enu = np.column_stack(cols) / 1000.0

    def __repr__(self):
        return "LocalCartesian(%.9f, %.9f, %.3f)" % (self.lat_deg, self.lon_deg, self.alt_m)

    def forward(self, lat_deg, lon_deg, alt_m=0.0) -> np.ndarray:
        """Geodetic -> ENU.

        :returns: (east, north, up) [m]; arrays in, arrays out (shape (3, ...)).
        """
        e, n, u = self._geo_to_enu.transform(lon_deg, lat_deg, alt_m)
        return np.array([e, n, u])

    def reverse(self, east_m, north_m, up_m=0.0) -> Tuple[float, float, float]:
        """ENU -> geodetic.

        :returns: (lat [deg], lon [deg], ellipsoidal height [m]).
        """
        lon, lat, alt = self._geo_to_enu.transform(east_m, north_m, up_m, direction="INVERSE")
        return lat, lon, alt

    def enu_rotation_at(self, lat_deg: float, lon_deg: float) -> np.ndarray:
        """Rotation taking vectors in the ENU axes *at* (lat, lon) into this datum's ENU axes."""
        at_point = LocalCartesian(lat_deg, lon_deg, 0.0)
        return self.rotation_ecef_to_enu @ at_point.rotation_ecef_to_enu.T

    def heading_offset_rad(self, lat_deg: float, lon_deg: float) -> float:
        """Angle [rad, CCW] from the local east axis at (lat, lon) to the datum's east axis.

        About ``(lon - lon0) * sin(lat)``: the term that ignoring "grid convergence" gets wrong.
        Exact for a heading of east; for other headings far from the datum (hundreds of km) the
        tilt between the planes adds a small heading-dependent term: use :meth:`yaw_in_datum`.
        """
        return self.yaw_in_datum(lat_deg, lon_deg, 0.0)

    def orientation_in_datum(self, lat_deg: float, lon_deg: float, yaw_local: float) -> np.ndarray:
        """Rotation of a body level at (lat, lon) with ENU yaw ``yaw_local``, in datum axes."""
        yaw = Rotation.from_euler("z", yaw_local).as_matrix()
        return self.enu_rotation_at(lat_deg, lon_deg) @ yaw

    def yaw_in_datum(self, lat_deg: float, lon_deg: float, yaw_local: float) -> float:
        """Yaw [rad] in this frame of a heading ``yaw_local`` measured in the ENU axes at the
        vehicle.

        A heading from an IMU/INS (REP-103: ENU, 0 = east, CCW) is relative to true north at the
        vehicle; far from the datum that differs from the datum's north. The result is the
        direction of the body's forward axis projected onto the datum's horizontal plane.
        """
        r = self.orientation_in_datum(lat_deg, lon_deg, yaw_local)
        return math.atan2(r[1, 0], r[0, 0])


@dataclasses.dataclass
class RigidTransform:
    """A rigid 3D transform ``p_target = rotation @ p_source + translation``.

    Named like tf: ``T_a_b`` maps points given in frame b into frame a.
    """

    rotation: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        self.rotation = np.asarray(self.rotation, dtype=float).reshape(3, 3)
        self.translation = np.asarray(self.translation, dtype=float).reshape(3)

    @classmethod
    def from_quaternion(cls, translation, quaternion_xyzw) -> "RigidTransform":
        q = np.asarray(quaternion_xyzw, dtype=float)
        if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise ValueError("invalid quaternion %r" % (quaternion_xyzw,))
        return cls(Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), translation)

    @classmethod
    def from_yaw(cls, x: float, y: float, yaw: float, z: float = 0.0) -> "RigidTransform":
        return cls(Rotation.from_euler("z", yaw).as_matrix(), (x, y, z))

    def apply(self, points) -> np.ndarray:
        """Transform a point (3,) or points (N, 3)."""
        p = np.asarray(points, dtype=float)
        return p @ self.rotation.T + self.translation

    def rotate(self, vectors) -> np.ndarray:
        """Rotate free vectors (velocities), (3,) or (N, 3)."""
        return np.asarray(vectors, dtype=float) @ self.rotation.T

    def __matmul__(self, other: "RigidTransform") -> "RigidTransform":
        return RigidTransform(self.rotation @ other.rotation,
                              self.rotation @ other.translation + self.translation)

    def inverse(self) -> "RigidTransform":
        return RigidTransform(self.rotation.T, -self.rotation.T @ self.translation)

    @property
    def quaternion(self) -> np.ndarray:
        """(x, y, z, w)."""
        return Rotation.from_matrix(self.rotation).as_quat()

    @property
    def yaw(self) -> float:
        """Heading of the transformed x axis, projected onto the target's xy plane [rad]."""
        return math.atan2(self.rotation[1, 0], self.rotation[0, 0])


def enu_to_enu(source: LocalCartesian, target: LocalCartesian) -> RigidTransform:
    """The exact rigid transform ``T_target_source`` between two ENU tangent planes.

    Both planes are rigid images of ECEF, so ``p_t = R_t R_s^T p_s + R_t (o_s - o_t)`` holds for
    every point, however far apart the datums are (the small tilt between the planes is kept).
    """
    rot = target.rotation_ecef_to_enu @ source.rotation_ecef_to_enu.T
    trans = target.rotation_ecef_to_enu @ (source.origin_ecef - target.origin_ecef)
    return RigidTransform(rot, trans)


def rotate_covariance(rotation: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``R C R^T`` for a covariance expressed in the source frame's axes."""
    rotation = np.asarray(rotation, dtype=float)
    return rotation @ np.asarray(cov, dtype=float) @ rotation.T


def is_valid_fix(lat_deg: float, lon_deg: float, alt_m: float) -> bool:
    """True for a finite, in-range geodetic position (NaN altitude is allowed: use 0)."""
    return (math.isfinite(lat_deg) and math.isfinite(lon_deg) and -90.0 < lat_deg < 90.0
            and -180.0 <= lon_deg <= 180.0 and (math.isfinite(alt_m) or math.isnan(alt_m)))

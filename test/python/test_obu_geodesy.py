"""OBU GPS section: geodetic <-> local ENU, frame algebra (pure, no ROS master)."""

import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from v2x_perception.obu.geodesy import (LocalCartesian, RigidTransform, enu_to_enu,
                                        is_valid_fix, rotate_covariance)

# Datum just west of the UTM 31/32 border (6 deg E), in the Aachen/Maastricht area.
DATUM = (50.78, 5.99, 180.0)
GEOD = Geodesic.WGS84


def _geodetic_error_m(a, b):
    """Horizontal distance [m] between two (lat, lon) pairs, and the height difference [m]."""
    return GEOD.Inverse(a[0], a[1], b[0], b[1])["s12"], abs(a[2] - b[2])


def test_datum_maps_to_origin():
    lc = LocalCartesian(*DATUM)
    np.testing.assert_allclose(lc.forward(*DATUM), [0.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("point", [
    (50.78001, 5.99002, 181.0),      # about 1.5 m away
    (50.79, 6.01, 200.0),            # across the UTM zone border (zone 31 -> 32), ~1.7 km
    (50.3, 6.9, 400.0),              # ~80 km, zone 32
    (49.0, 8.5, 100.0),              # ~260 km
    (-33.9, 151.2, 20.0),            # the other side of the Earth
])
def test_round_trip_is_exact_to_millimetres(point):
    lc = LocalCartesian(*DATUM)
    enu = lc.forward(*point)
    back = lc.reverse(*enu)
    horiz, vert = _geodetic_error_m(point, back)
    assert horiz < 1e-3 and vert < 1e-3


def test_round_trip_enu_to_geodetic_to_enu():
    lc = LocalCartesian(*DATUM)
    rng = np.random.default_rng(7)
    enu = rng.uniform(-50000.0, 50000.0, size=(3, 200))
    enu[2] = rng.uniform(-100, 500, size=200)
    lat, lon, alt = lc.reverse(*enu)
    np.testing.assert_allclose(lc.forward(lat, lon, alt), enu, atol=1e-3)


def test_enu_is_metric_and_continuous_across_zone_border():
    """Two points 20 m apart on either side of 6 deg E are 20 m apart in ENU (UTM jumps there)."""
    lc = LocalCartesian(*DATUM)
    west = (50.79, 5.99986)
    east = GEOD.Direct(west[0], west[1], 90.0, 20.0)
    p_w = lc.forward(west[0], west[1], 0.0)
    p_e = lc.forward(east["lat2"], east["lon2"], 0.0)
    assert east["lon2"] > 6.0
    assert np.linalg.norm((p_e - p_w)[:2]) == pytest.approx(20.0, abs=2e-3)


def test_north_and_east_axes_at_datum():
    # Height 0: geodesic lengths are measured on the ellipsoid.
    lc = LocalCartesian(DATUM[0], DATUM[1], 0.0)
    north = GEOD.Direct(DATUM[0], DATUM[1], 0.0, 100.0)
    east = GEOD.Direct(DATUM[0], DATUM[1], 90.0, 100.0)
    pn = lc.forward(north["lat2"], north["lon2"], 0.0)
    pe = lc.forward(east["lat2"], east["lon2"], 0.0)
    assert pn[0] == pytest.approx(0.0, abs=1e-6) and pn[1] == pytest.approx(100.0, abs=1e-3)
    assert pe[1] == pytest.approx(0.0, abs=1e-3) and pe[0] == pytest.approx(100.0, abs=1e-3)


@pytest.mark.parametrize("lat, lon", [(50.78, 5.99), (50.9, 7.5), (48.0, 11.0)])
@pytest.mark.parametrize("azimuth_deg", [0.0, 45.0, 90.0, 200.0])
def test_yaw_in_datum_matches_geodesic_step(lat, lon, azimuth_deg):
    """A short step along a true azimuth at the vehicle points at yaw_in_datum in the datum ENU."""
    lc = LocalCartesian(*DATUM)
    step = GEOD.Direct(lat, lon, azimuth_deg, 1.0)
    d = lc.forward(step["lat2"], step["lon2"], 0.0) - lc.forward(lat, lon, 0.0)
    measured = math.atan2(d[1], d[0])
    yaw_local = math.radians(90.0 - azimuth_deg)     # azimuth (CW from north) -> ENU yaw
    err = math.remainder(lc.yaw_in_datum(lat, lon, yaw_local) - measured, math.tau)
    assert abs(err) < 2e-6


def test_heading_offset_is_the_convergence():
    lc = LocalCartesian(*DATUM)
    lat, lon = 50.9, 7.5
    approx = math.radians(lon - DATUM[1]) * math.sin(math.radians(lat))
    assert lc.heading_offset_rad(lat, lon) == pytest.approx(approx, rel=0.02)
    assert abs(lc.heading_offset_rad(lat, lon)) > math.radians(1.0)   # not negligible


def test_enu_to_enu_transform_is_exact_far_apart():
    local = LocalCartesian(50.6, 6.3, 120.0)     # vehicle datum, zone 32
    shared = LocalCartesian(*DATUM)              # shared datum, zone 31, ~30 km away
    t_shared_local = enu_to_enu(local, shared)
    for point in [(50.6, 6.3, 120.0), (50.65, 6.1, 150.0), (50.78, 5.99, 180.0)]:
        via_transform = t_shared_local.apply(local.forward(*point))
        np.testing.assert_allclose(via_transform, shared.forward(*point), atol=1e-3)
    assert np.allclose(t_shared_local.rotation @ t_shared_local.rotation.T, np.eye(3))
    inv = t_shared_local.inverse()
    np.testing.assert_allclose((inv @ t_shared_local).rotation, np.eye(3), atol=1e-12)


def test_rigid_transform_algebra():
    a = RigidTransform.from_yaw(1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(a.apply([1.0, 0.0, 0.0]), [1.0, 3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a.rotate([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)
    b = RigidTransform.from_quaternion([0, 0, 1], a.quaternion)
    assert b.yaw == pytest.approx(math.pi / 2)
    np.testing.assert_allclose((a @ a.inverse()).translation, 0.0, atol=1e-12)
    with pytest.raises(ValueError):
        RigidTransform.from_quaternion([0, 0, 0], [0, 0, 0, 0])


def test_rotate_covariance_swaps_axes():
    cov = np.diag([4.0, 1.0])
    rot = RigidTransform.from_yaw(0, 0, math.pi / 2).rotation[:2, :2]
    np.testing.assert_allclose(rotate_covariance(rot, cov), np.diag([1.0, 4.0]), atol=1e-12)


def test_invalid_inputs():
    with pytest.raises(ValueError):
        LocalCartesian(float("nan"), 6.0)
    with pytest.raises(ValueError):
        LocalCartesian(95.0, 6.0)
    assert not is_valid_fix(float("nan"), 6.0, 0.0)
    assert not is_valid_fix(50.0, 200.0, 0.0)
    assert is_valid_fix(50.0, 6.0, float("nan"))
    assert not is_valid_fix(50.0, 6.0, float("inf"))

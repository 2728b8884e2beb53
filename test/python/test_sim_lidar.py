"""Lidar model: beam layout, noise statistics, dropouts, range limits (v2x_perception.sim.lidar)."""

import math

import numpy as np
import pytest

from v2x_perception.sim.lidar import LidarModel, scan_to_points


def test_default_is_sick_lms1xx_like():
    lidar = LidarModel()
    assert lidar.num_beams == 541
    assert lidar.angle_min_rad == pytest.approx(-math.radians(135.0))
    assert lidar.angle_max_rad == pytest.approx(math.radians(135.0))
    assert lidar.scan_period_s == pytest.approx(0.04)
    assert lidar.time_increment_s == pytest.approx(0.04 / 720.0)
    angles = lidar.beam_angles()
    assert angles.shape == (541,) and angles[270] == pytest.approx(0.0, abs=1e-12)


def test_noise_mean_and_std_match_configuration():
    lidar = LidarModel(range_noise_std_m=0.02, dropout_rate=0.0)
    rng = np.random.default_rng(7)
    true = np.full(lidar.num_beams, 5.0)
    errors = np.concatenate([lidar.measure(true, rng) - 5.0 for _ in range(200)]).astype(float)
    n = errors.size                                    # 108200 samples
    # Mean within 5 standard errors; std within 5 standard errors of the sample std.
    assert abs(errors.mean()) < 5.0 * 0.02 / math.sqrt(n)
    assert abs(errors.std() - 0.02) < 5.0 * 0.02 / math.sqrt(2.0 * n)


def test_same_seed_reproduces_the_scan_and_other_seed_does_not():
    lidar = LidarModel()
    true = np.linspace(1.0, 15.0, lidar.num_beams)
    a = lidar.measure(true, np.random.default_rng(3))
    b = lidar.measure(true, np.random.default_rng(3))
    c = lidar.measure(true, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_dropout_fraction_matches_rate():
    lidar = LidarModel(dropout_rate=0.1, range_noise_std_m=0.0)
    rng = np.random.default_rng(11)
    true = np.full(lidar.num_beams, 3.0)
    dropped = np.mean([np.isinf(lidar.measure(true, rng)).mean() for _ in range(100)])
    n = 100 * lidar.num_beams
    assert abs(dropped - 0.1) < 5.0 * math.sqrt(0.1 * 0.9 / n)


def test_no_hit_and_beyond_range_max_return_inf_but_short_ranges_are_kept():
    lidar = LidarModel(range_noise_std_m=0.0, dropout_rate=0.0, range_max_m=20.0)
    true = np.full(lidar.num_beams, np.inf)
    true[0] = 25.0          # beyond range_max
    true[1] = 0.02          # below range_min: real drivers report it
    true[2] = 19.9
    r = lidar.measure(true, np.random.default_rng(0))
    assert r.dtype == np.float32
    assert np.isinf(r[0]) and r[1] == pytest.approx(0.02) and r[2] == pytest.approx(19.9)
    assert np.all(np.isinf(r[3:]))


def test_noise_never_makes_ranges_negative():
    lidar = LidarModel(range_noise_std_m=0.5, dropout_rate=0.0)
    r = lidar.measure(np.full(lidar.num_beams, 0.01), np.random.default_rng(5))
    assert np.all(r >= 0.0)


@pytest.mark.parametrize("field,value", [("rate_hz", 0.0), ("fov_deg", 400.0),
                                         ("range_min_m", 30.0), ("dropout_rate", 1.5),
                                         ("range_noise_std_m", -0.1)])
def test_invalid_configuration_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        LidarModel().with_overrides(**{field: value})


def test_scan_to_points_skips_inf_and_out_of_range():
    ranges = np.array([1.0, np.inf, 2.0, 0.01], dtype=np.float32)
    pts, index = scan_to_points(ranges, -math.pi / 2.0, math.pi / 2.0, range_min_m=0.05)
    assert list(index) == [0, 2]
    np.testing.assert_allclose(pts, [[0.0, -1.0], [0.0, 2.0]], atol=1e-6)   # beam 2 at +90 deg

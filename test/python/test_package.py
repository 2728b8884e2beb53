"""The Python package is importable from the workspace and its object model round-trips."""
import numpy as np

import v2x_perception
from v2x_perception.v2x.objects import ObjectClass, V2XObject, quaternion_to_yaw, yaw_to_quaternion


def test_package_has_a_version():
    assert v2x_perception.__version__.count(".") == 2


def test_yaw_quaternion_round_trip_across_pi():
    for yaw in np.linspace(-np.pi + 1e-9, np.pi - 1e-9, 17):
        assert abs(quaternion_to_yaw(*yaw_to_quaternion(yaw)) - yaw) < 1e-12


def test_constant_velocity_prediction_grows_covariance():
    obj = V2XObject(object_id=3, stamp_s=10.0, classification=ObjectClass.PEDESTRIAN,
                    position=(1.0, 2.0), velocity=(0.0, 0.1), velocity_cov=np.eye(2) * 0.01,
                    position_cov=np.eye(2) * 0.04)
    later = obj.predicted(12.0)
    np.testing.assert_allclose(later.position, [1.0, 2.2])
    np.testing.assert_allclose(later.position_cov, np.eye(2) * (0.04 + 0.01 * 4))
    assert obj.stamp_s == 10.0 and later.stamp_s == 12.0

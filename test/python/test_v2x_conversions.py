"""V2X dataclasses survive the round trip through the generated ROS messages and their wire bytes."""
import io

import numpy as np

from v2x_perception.msg import V2XObjectList as V2XObjectListMsg
from v2x_perception.v2x.conversions import object_list_from_msg, object_list_to_msg
from v2x_perception.v2x.objects import EgoState, ObjectClass, ObjectList, Sensor, V2XObject


def test_object_list_round_trip_through_serialization():
    obj = V2XObject(object_id=7, stamp_s=100.25, classification=ObjectClass.PEDESTRIAN,
                    classification_confidence=0.8, position=(3.0, -1.5),
                    position_cov=[[0.04, 0.01], [0.01, 0.09]], velocity=(0.0, 0.1),
                    velocity_cov=np.eye(2) * 0.0025, yaw=1.2, dimensions=(0.5, 0.5, 1.8),
                    source_sensors=Sensor.RADAR | Sensor.CAMERA, existence_confidence=0.9,
                    source_ids=["5:7"])
    olist = ObjectList(station_id=5, stamp_s=100.3, frame_id="map",
                       ego=EgoState(position=(1.0, 2.0), yaw=-3.0, velocity=(2.0, 0.5)),
                       objects=[obj])
    buf = io.BytesIO()
    object_list_to_msg(olist).serialize(buf)
    back = object_list_from_msg(V2XObjectListMsg().deserialize(buf.getvalue()))

    assert back.station_id == 5 and back.frame_id == "map"
    assert abs(back.stamp_s - 100.3) < 1e-8  # ROS time has ns resolution
    np.testing.assert_allclose(back.ego.position, [1.0, 2.0])
    assert abs(back.ego.yaw - -3.0) < 1e-9
    got = back.objects[0]
    assert got.classification == ObjectClass.PEDESTRIAN
    assert got.source_sensors == Sensor.RADAR | Sensor.CAMERA
    np.testing.assert_allclose(got.position, obj.position)
    np.testing.assert_allclose(got.position_cov, obj.position_cov)
    np.testing.assert_allclose(got.velocity_cov, obj.velocity_cov)
    assert abs(got.yaw - 1.2) < 1e-9
    assert got.source_ids == ["5:7"]
    assert abs(got.stamp_s - 100.25) < 1e-6

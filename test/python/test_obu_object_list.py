"""OBU object-list builder: radar -> global frame, camera-radar fusion, ids (pure)."""

import math

import numpy as np
import pytest

from v2x_perception.obu.ars408 import ObjClass
from v2x_perception.obu.geodesy import RigidTransform
from v2x_perception.obu.object_list_builder import (CAMERA_ID_BASE, CameraIdAssigner,
                                                    ObjectListBuilder, RadarDetection, fuse,
                                                    pedestrian_ids, radar_to_v2x)
from v2x_perception.v2x.objects import EgoState, ObjectClass, Sensor, V2XObject


def _radar(obj_id=3, pos=(10.0, 2.0, 0.0), vel=(1.0, 0.0), cls=ObjClass.PEDESTRIAN):
    return RadarDetection(obj_id, 5.0, pos, np.diag([0.04, 0.25]), vel, np.diag([0.09, 0.01]),
                          cls, 0.9, 0.1, (0.6, 0.6, 0.0))


def test_radar_to_global_position_velocity_covariance():
    # Vehicle at (100, 50) heading north (yaw 90 deg); radar 3.5 m ahead of base_link.
    t = RigidTransform.from_yaw(100.0, 50.0, math.pi / 2) @ RigidTransform.from_yaw(3.5, 0, 0)
    o = radar_to_v2x(_radar(), t)
    np.testing.assert_allclose(o.position, [100.0 - 2.0, 50.0 + 3.5 + 10.0], atol=1e-12)
    np.testing.assert_allclose(o.velocity, [0.0, 1.0], atol=1e-12)
    # x (DistLong) variance 0.04 now lies along global y.
    np.testing.assert_allclose(o.position_cov, np.diag([0.25, 0.04]), atol=1e-12)
    np.testing.assert_allclose(o.velocity_cov, np.diag([0.01, 0.09]), atol=1e-12)
    assert o.yaw == pytest.approx(0.1 + math.pi / 2)
    assert o.classification is ObjectClass.PEDESTRIAN and o.source_sensors == Sensor.RADAR
    assert o.object_id == 3 and o.stamp_s == 5.0 and o.existence_confidence == 0.9


def test_uncompensated_radar_velocity_is_marked_unknown():
    o = radar_to_v2x(_radar(vel=None, cls=ObjClass.POINT), RigidTransform())
    assert np.all(o.velocity == 0) and o.velocity_cov[0, 0] >= 100.0
    assert o.classification is ObjectClass.UNKNOWN and o.classification_confidence == 0.0


def _cam(x, y, cls=ObjectClass.PEDESTRIAN, oid=0):
    return V2XObject(oid, 5.0, cls, 0.8, (x, y), np.eye(2) * 0.3, source_sensors=Sensor.CAMERA,
                     existence_confidence=0.7)


def test_fusion_by_gate_and_class():
    radar = [radar_to_v2x(_radar(1, (10, 0, 0), cls=ObjClass.POINT), RigidTransform()),
             radar_to_v2x(_radar(2, (30, 0, 0), cls=ObjClass.CAR), RigidTransform())]
    camera = [_cam(10.8, 0.3), _cam(30.2, 0.0), _cam(50, 0)]
    out = fuse(radar, camera, gate_m=1.5)
    assert len(out) == 4      # radar 1 + person fused, radar 2 (car) not with a person, 2 camera
    fused = out[0]
    assert fused.object_id == 1 and fused.classification is ObjectClass.PEDESTRIAN
    assert fused.source_sensors == Sensor.RADAR | Sensor.CAMERA
    np.testing.assert_allclose(fused.position, [10.0, 0.0])    # radar kinematics
    assert out[1].classification is ObjectClass.VEHICLE and out[1].source_sensors == Sensor.RADAR
    assert [o.source_sensors for o in out[2:]] == [Sensor.CAMERA, Sensor.CAMERA]


def test_camera_ids_are_stable_across_frames():
    ids = CameraIdAssigner(gate_m=1.0)
    a = ids.assign([_cam(0, 0), _cam(5, 5)])
    b = ids.assign([_cam(5.3, 5.1), _cam(0.2, 0.0), _cam(20, 0)])
    assert [o.object_id for o in a] == [CAMERA_ID_BASE, CAMERA_ID_BASE + 1]
    assert [o.object_id for o in b] == [CAMERA_ID_BASE + 1, CAMERA_ID_BASE, CAMERA_ID_BASE + 2]


def test_builder_drops_stale_sections():
    b = ObjectListBuilder(station_id=42, frame_id="map", max_age_s=0.5)
    b.update_radar(10.0, [radar_to_v2x(_radar(), RigidTransform())])
    b.update_camera(10.2, [_cam(50, 0)])
    ol = b.build(10.4, EgoState((1, 2), 0.3, (4, 0)))
    assert ol.station_id == 42 and ol.frame_id == "map" and ol.stamp_s == 10.4
    assert len(ol.objects) == 2 and pedestrian_ids(ol) == [3, CAMERA_ID_BASE]
    assert len(b.build(10.6, EgoState()).objects) == 1       # radar too old now
    assert b.build(11.0, EgoState()).objects == []

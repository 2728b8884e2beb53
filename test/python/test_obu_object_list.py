"""OBU object-list builder: radar and lidar -> global frame, camera-radar and lidar fusion, ids
(pure)."""

import math

import numpy as np
import pytest

from v2x_perception.obu.ars408 import ObjClass
from v2x_perception.obu.geodesy import RigidTransform
from v2x_perception.obu.object_list_builder import (CAMERA_ID_BASE, COASTING_EXISTENCE,
                                                    LIDAR_ID_BASE, CameraIdAssigner, LidarTrack,
                                                    ObjectListBuilder, RadarDetection,
                                                    footprint_dimensions, fuse, fuse_lidar,
                                                    lidar_to_v2x, lidar_track_problem,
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


def _block(cx, cy, nx, ny, pitch=0.1):
    """Cell centres of an nx x ny block of grid cells centred on (cx, cy)."""
    xs = cx + pitch * (np.arange(nx) - (nx - 1) / 2.0)
    ys = cy + pitch * (np.arange(ny) - (ny - 1) / 2.0)
    return np.array([(x, y) for x in xs for y in ys])


def _track(tid=5, pos=(4.0, 1.0), vel=(1.0, 0.0), pcov=((0.04, 0.01), (0.01, 0.25)),
           vcov=((0.09, 0.0), (0.0, 0.01)), moving=True, footprint=None, coasting=False,
           stamp=5.0):
    fp = _block(pos[0], pos[1], 5, 3) if footprint is None else footprint
    return LidarTrack(tid, stamp, pos, np.asarray(pcov), vel, np.asarray(vcov), moving, fp,
                      coasting)


# The grid frame (e.g. odom) in map: rotated by 90 deg, offset (100, 50).
T_MAP_GRID = RigidTransform.from_yaw(100.0, 50.0, math.pi / 2)


def test_lidar_track_to_global_position_velocity_covariance():
    o = lidar_to_v2x(_track(), T_MAP_GRID)
    np.testing.assert_allclose(o.position, [100.0 - 1.0, 50.0 + 4.0], atol=1e-12)
    np.testing.assert_allclose(o.velocity, [0.0, 1.0], atol=1e-12)
    # R C R^T for R = rot(90 deg): the variances swap, the covariance changes sign.
    np.testing.assert_allclose(o.position_cov, [[0.25, -0.01], [-0.01, 0.04]], atol=1e-12)
    np.testing.assert_allclose(o.velocity_cov, np.diag([0.01, 0.09]), atol=1e-12)
    assert o.source_sensors == Sensor.LIDAR and o.object_id == LIDAR_ID_BASE + 5
    assert o.classification is ObjectClass.UNKNOWN and o.classification_confidence == 0.0
    assert o.stamp_s == 5.0 and o.existence_confidence == 1.0
    # Moving along the grid's x: yaw = the direction of motion in map.
    assert o.yaw == pytest.approx(math.pi / 2)
    # 5 x 3 cells of 0.1 m along / across the motion; height unknown.
    assert o.dimensions == pytest.approx((0.5, 0.3, 0.0))


def test_lidar_track_id_range_and_coasting_existence():
    o = lidar_to_v2x(_track(tid=2 ** 32 - 1, coasting=True), RigidTransform())
    assert LIDAR_ID_BASE <= o.object_id < 2 ** 32
    assert o.object_id > CAMERA_ID_BASE + 100000          # above the camera ids
    assert o.existence_confidence == COASTING_EXISTENCE < 1.0


def test_standing_lidar_track_yaw_zero_and_footprint_along_map_axes():
    # Not moving: yaw 0 (map x); the 5 x 3 block (grid axes) lies across map x after the 90 deg
    # rotation, so length (along map x) is 0.3 and width 0.5.
    o = lidar_to_v2x(_track(vel=(0.0, 0.0), moving=False), T_MAP_GRID)
    assert o.yaw == 0.0
    assert o.dimensions == pytest.approx((0.3, 0.5, 0.0))


def test_footprint_dimensions():
    assert footprint_dimensions(_block(0, 0, 4, 2, pitch=0.2), (1.0, 0.0)) == \
        pytest.approx((0.8, 0.4))
    # A 2 x 2 block seen along the diagonal: the union of the squares spans pitch * 2 sqrt(2).
    s = math.sqrt(0.5)
    assert footprint_dimensions(_block(0, 0, 2, 2, pitch=0.1), (s, s)) == \
        pytest.approx((0.2 * math.sqrt(2), 0.2 * math.sqrt(2)))
    # 8-connected diagonal cells still tell the pitch; a single cell does not: unknown.
    assert footprint_dimensions([(0, 0), (0.1, 0.1), (0.2, 0.2)], (1.0, 0.0)) == \
        pytest.approx((0.3, 0.3))
    assert footprint_dimensions([(1.0, 2.0)], (1.0, 0.0)) == (0.0, 0.0)
    assert footprint_dimensions(np.zeros((0, 2)), (1.0, 0.0)) == (0.0, 0.0)
    # Non-finite cells are ignored.
    assert footprint_dimensions([(0, 0), (0.1, 0), (math.nan, 0)], (1.0, 0.0)) == \
        pytest.approx((0.2, 0.1))


@pytest.mark.parametrize("field, value", [
    ("position", (math.nan, 1.0)), ("velocity", (0.0, math.inf)),
    ("position_cov", np.array([[math.nan, 0], [0, 1.0]])),
    ("velocity_cov", np.array([[1.0, 0], [0, math.inf]])),
    ("position_cov", np.array([[-0.1, 0], [0, 1.0]])),
])
def test_bad_lidar_tracks_are_named(field, value):
    tr = _track()
    assert lidar_track_problem(tr) is None
    setattr(tr, field, value)
    assert field in lidar_track_problem(tr)


def test_lidar_track_fused_into_radar_not_sent_twice():
    radar = [radar_to_v2x(_radar(3, (10, 2, 0)), RigidTransform())]       # pedestrian, cov 0.29
    lidar = [lidar_to_v2x(_track(7, pos=(10.5, 2.3), pcov=np.eye(2) * 0.01,
                                 vcov=np.eye(2) * 1.0, stamp=5.05), RigidTransform()),
             lidar_to_v2x(_track(8, pos=(20.0, 0.0)), RigidTransform())]
    out = fuse_lidar(radar, lidar, gate_m=1.5)
    assert len(out) == 2
    fused, alone = out
    assert fused.object_id == 3 and fused.source_sensors == Sensor.RADAR | Sensor.LIDAR
    assert fused.classification is ObjectClass.PEDESTRIAN        # the radar's class
    # The lidar's position is the more precise: kept whole, with its own measurement time ...
    np.testing.assert_allclose(fused.position, [10.5, 2.3])
    np.testing.assert_allclose(fused.position_cov, np.eye(2) * 0.01)
    assert fused.stamp_s == 5.05
    # ... the radar's velocity (covariance trace 0.1 < 2.0) is.
    np.testing.assert_allclose(fused.velocity, [1.0, 0.0])
    np.testing.assert_allclose(fused.velocity_cov, np.diag([0.09, 0.01]))
    assert fused.dimensions == (0.6, 0.6, 0.0)                   # the radar's box
    assert alone.object_id == LIDAR_ID_BASE + 8 and alone.source_sensors == Sensor.LIDAR
    # The inputs are not changed.
    assert radar[0].source_sensors == Sensor.RADAR and lidar[0].source_sensors == Sensor.LIDAR


def test_lidar_keeps_the_more_precise_radar_and_gives_camera_a_velocity():
    radar = [radar_to_v2x(_radar(3, (10, 2, 0)), RigidTransform())]
    camera = [_cam(30.0, 0.0)]                        # position cov 0.3 I, velocity unknown
    lidar = [lidar_to_v2x(_track(1, pos=(10.2, 2.0), pcov=np.eye(2), stamp=5.1),
                          RigidTransform()),
             lidar_to_v2x(_track(2, pos=(30.4, 0.2), pcov=np.eye(2), vel=(0.0, 1.2)),
                          RigidTransform())]
    out = fuse_lidar(fuse(radar, camera), lidar)
    assert len(out) == 2
    r, c = out
    np.testing.assert_allclose(r.position, [10.0, 2.0])          # radar's: more precise
    assert r.stamp_s == 5.0 and r.source_sensors == Sensor.RADAR | Sensor.LIDAR
    assert c.object_id == 0 and c.classification is ObjectClass.PEDESTRIAN   # the camera's
    assert c.source_sensors == Sensor.CAMERA | Sensor.LIDAR
    np.testing.assert_allclose(c.position, [30.0, 0.0])          # camera's: 0.6 < 2.0
    np.testing.assert_allclose(c.velocity, [0.0, 1.2])           # lidar's: known
    assert c.velocity_cov[0, 0] < 1.0
    # The camera object had no size: the lidar footprint's, with its yaw (motion along map y).
    assert c.yaw == pytest.approx(math.pi / 2) and c.dimensions == pytest.approx((0.3, 0.5, 0.0))


def test_lidar_fusion_is_one_to_one_and_nearest_first():
    radar = [radar_to_v2x(_radar(1, (10, 0, 0)), RigidTransform())]
    lidar = [lidar_to_v2x(_track(1, pos=(11.0, 0.0)), RigidTransform()),
             lidar_to_v2x(_track(2, pos=(10.3, 0.0)), RigidTransform())]
    out = fuse_lidar(radar, lidar, gate_m=1.5)
    assert [o.object_id for o in out] == [1, LIDAR_ID_BASE + 1]
    assert out[1].source_sensors == Sensor.LIDAR


def test_builder_lidar_section_fused_and_aged():
    b = ObjectListBuilder(station_id=42, frame_id="map", max_age_s=0.5, gate_m=1.5)
    b.update_radar(10.0, [radar_to_v2x(_radar(3, (10, 2, 0)), RigidTransform())])
    b.update_lidar(10.3, [lidar_to_v2x(_track(4, pos=(10.2, 2.1), stamp=10.3), RigidTransform()),
                          lidar_to_v2x(_track(9, pos=(40.0, 0.0), stamp=10.3),
                                       RigidTransform())])
    ol = b.build(10.4, EgoState())
    assert [(o.object_id, o.source_sensors) for o in ol.objects] == [
        (3, Sensor.RADAR | Sensor.LIDAR), (LIDAR_ID_BASE + 9, Sensor.LIDAR)]
    assert pedestrian_ids(ol) == [3]
    # Radar too old: the lidar tracks go alone, with their own ids.
    ol = b.build(10.7, EgoState())
    assert [(o.object_id, o.source_sensors) for o in ol.objects] == [
        (LIDAR_ID_BASE + 4, Sensor.LIDAR), (LIDAR_ID_BASE + 9, Sensor.LIDAR)]
    assert b.build(10.9, EgoState()).objects == []


def test_small_unclassified_objects_count_for_the_vru_send_rule():
    from v2x_perception.v2x.objects import ObjectList
    def lidar(oid, pos, dims=(0.0, 0.0, 0.0)):
        return V2XObject(oid, 5.0, ObjectClass.UNKNOWN, 0.0, pos, np.eye(2), dimensions=dims,
                         source_sensors=Sensor.LIDAR)
    small = lidar(LIDAR_ID_BASE + 1, (1.0, 1.0), (0.5, 0.4, 0.0))
    car = lidar(LIDAR_ID_BASE + 2, (9.0, 1.0), (4.0, 1.7, 0.0))
    unknown_size = lidar(LIDAR_ID_BASE + 3, (5.0, 1.0))
    radar_point = radar_to_v2x(_radar(obj_id=4, cls=ObjClass.POINT), RigidTransform())
    ped = _cam(2.0, 2.0, oid=7)
    ol = ObjectList(1, 5.0, "map", objects=[small, car, unknown_size, radar_point, ped])
    assert pedestrian_ids(ol) == [7]
    # Lidar-only, small or of unknown size: may be a person; the 4 m object is not, nor a radar
    # point target (the radar classified it).
    assert pedestrian_ids(ol, 1.2) == [LIDAR_ID_BASE + 1, LIDAR_ID_BASE + 3, 7]


def test_lidar_centroid_bias_widens_the_sent_position_covariance():
    plain = lidar_to_v2x(_track(), T_MAP_GRID)
    biased = lidar_to_v2x(_track(), T_MAP_GRID, centroid_bias_std_m=0.15)
    np.testing.assert_allclose(biased.position_cov, plain.position_cov + 0.0225 * np.eye(2))
    np.testing.assert_allclose(biased.position, plain.position)

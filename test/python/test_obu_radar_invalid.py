"""ARS408 edge values (issue 18, items 9-10): invalid rms / existence / MeasState stay invalid from
the CAN frame through the node's message to the V2X list; orientation wrap; MeasCounter resets.

Edge-value logs are written and replayed with python-can's own writer/reader and fed through the
node's reader and message conversion (needs the built messages: source devel/setup.bash)."""

import math

import numpy as np
import pytest

from v2x_perception.obu import can_io
from v2x_perception.obu.ars408 import (GENERAL_ID, QUALITY_ID, EXTENDED_ID, STATUS_ID,
                                       CycleAssembler, MeasState, decode_frame, encode_frame,
                                       wrap_deg)
from v2x_perception.obu.geodesy import RigidTransform
from v2x_perception.obu.object_list_builder import (INVALID_EXISTENCE, UNKNOWN_POSITION_VAR,
                                                    UNKNOWN_VELOCITY_VAR, fuse,
                                                    radar_position_unknown, radar_to_v2x)
from v2x_perception.v2x.objects import ObjectClass, Sensor, V2XObject
from v2x_perception.testing.can_log import write_log

ros_conversions = pytest.importorskip("v2x_perception.obu.ros_conversions",
                                      reason="needs the generated messages (devel/setup.bash)")

RMS_NAMES = ("Obj_DistLong_rms", "Obj_DistLat_rms", "Obj_VrelLong_rms", "Obj_VrelLat_rms",
             "Obj_ArelLong_rms", "Obj_ArelLat_rms", "Obj_Orientation_rms")


def _quality(obj_id=1, rms=None, meas_state=2, poe=7):
    values = {n: 10 for n in RMS_NAMES}
    values.update(rms or {})
    values.update({"Obj_ID": obj_id, "Obj_MeasState": meas_state, "Obj_ProbOfExist": poe})
    return encode_frame(QUALITY_ID, values)


def _cycle_frames(counter, quality_frame, orientation_raw=450):
    ext = encode_frame(EXTENDED_ID, {"Obj_ID": 1, "Obj_Class": 1, "Obj_Length": 4.0,
                                     "Obj_Width": 2.0})
    data = bytearray(ext[1])
    from v2x_perception.obu.ars408 import motorola_put
    motorola_put(data, 39, 10, orientation_raw)       # raw Obj_OrientationAngle
    return [encode_frame(STATUS_ID, {"NofObjects": 1, "MeasCounter": counter}),
            encode_frame(GENERAL_ID, {"Obj_ID": 1, "Obj_DistLong": 20.0, "Obj_DistLat": 1.0,
                                      "Obj_VrelLong": -2.0}),
            quality_frame, (ext[0], bytes(data))]


def _replay(tmp_path, frames_per_cycle):
    """Write an edge-value candump log and replay it through the node's reader path."""
    path = str(tmp_path / "edge.log")
    timed = [(100.0 + k * 0.072 + i * 1e-4, arb, data)
             for k, frames in enumerate(frames_per_cycle) for i, (arb, data) in enumerate(frames)]
    write_log(path, timed)
    cycles = []
    reader = can_io.RadarCanReader(CycleAssembler(), cycles.append)
    reader.run_replay(can_io.paced(can_io.read_log(path), 0.0, lambda: 5.0, lambda dt: None))
    return cycles, reader


def test_every_field_at_its_invalid_value_is_published_invalid(tmp_path):
    import rospy
    q = _quality(rms={n: 31 for n in RMS_NAMES}, meas_state=7, poe=0)
    cycles, reader = _replay(tmp_path, [_cycle_frames(5, q, orientation_raw=1023)])
    assert len(cycles) == 1 and cycles[0].complete
    obj = cycles[0].objects[0]
    dq = obj.quality
    for name in ("dist_long_rms_m", "dist_lat_rms_m", "vrel_long_rms_mps", "vrel_lat_rms_mps",
                 "arel_long_rms_mps2", "arel_lat_rms_mps2", "orientation_rms_deg"):
        assert math.isnan(getattr(dq, name)), name
    assert math.isnan(dq.prob_of_exist) and dq.prob_of_exist_raw == 0
    assert dq.meas_state == 7 and dq.meas_state is not MeasState.DELETED
    assert reader.assembler.stats["undefined_meas_states"] == 1
    assert np.all(np.isnan(np.diag(obj.position_covariance())))      # never a believable 1 m
    assert np.all(np.isnan(np.diag(obj.velocity_covariance())))
    assert obj.extended.orientation_deg == pytest.approx(-130.8)      # 229.2 wrapped

    msg = ros_conversions.radar_cycle_to_msg(cycles[0], "radar", rospy.Time(5))
    m = msg.objects[0]
    r = m.radar_return
    assert m.has_quality
    assert r.position_covariance[0] == -1.0 and r.position_covariance[4] == -1.0
    assert r.velocity_covariance[0] == -1.0 and r.velocity_covariance[4] == -1.0
    assert m.existence_probability == -1.0                   # not 0.0 = "< 25 %"
    assert ros_conversions.existence_class_raw(m) == 0
    assert m.orientation_std == -1.0 and m.measurement_state == 7
    assert m.orientation == pytest.approx(math.radians(-130.8), abs=1e-6)

    (det,) = ros_conversions.radar_msg_to_detections(msg)
    assert np.all(np.isnan(np.diag(det.position_cov))) and math.isnan(det.existence)
    o = radar_to_v2x(det, RigidTransform.from_yaw(3.0, 1.0, 0.7))     # rotated: trace kept
    assert np.trace(o.position_cov) == pytest.approx(2 * UNKNOWN_POSITION_VAR)
    assert radar_position_unknown(o)
    assert o.existence_confidence == INVALID_EXISTENCE


def test_one_invalid_axis_keeps_the_other(tmp_path):
    import rospy
    q = _quality(rms={"Obj_DistLong_rms": 31, "Obj_VrelLat_rms": 31}, poe=1)
    cycles, _ = _replay(tmp_path, [_cycle_frames(1, q)])
    msg = ros_conversions.radar_cycle_to_msg(cycles[0], "radar", rospy.Time(5))
    m = msg.objects[0]
    pc, vc = m.radar_return.position_covariance, m.radar_return.velocity_covariance
    assert pc[0] == -1.0 and pc[4] == pytest.approx(0.063 ** 2)
    assert vc[0] == pytest.approx(0.063 ** 2) and vc[4] == -1.0
    # Raw 1 ("< 25 %") is 0.0, told apart from invalid (raw 0, -1).
    assert m.existence_probability == 0.0 and ros_conversions.existence_class_raw(m) == 1
    (det,) = ros_conversions.radar_msg_to_detections(msg)
    det.ground_velocity = (1.0, 0.0)
    o = radar_to_v2x(det, RigidTransform())
    assert np.diag(o.position_cov) == pytest.approx([UNKNOWN_POSITION_VAR, 0.063 ** 2])
    assert np.diag(o.velocity_cov) == pytest.approx([0.063 ** 2, UNKNOWN_VELOCITY_VAR])
    assert o.existence_confidence == 0.0
    # Old callers can still ask for a fixed fill value.
    (det2,) = ros_conversions.radar_msg_to_detections(msg, default_position_std_m=2.0)
    assert np.diag(det2.position_cov) == pytest.approx([4.0, 0.063 ** 2])


def test_every_existence_class_round_trips(tmp_path):
    import rospy
    cycles, _ = _replay(tmp_path, [_cycle_frames(k, _quality(poe=k)) for k in range(8)])
    assert len(cycles) == 8
    got = [ros_conversions.existence_class_raw(
        ros_conversions.radar_cycle_to_msg(c, "radar", rospy.Time(5)).objects[0]) for c in cycles]
    assert got == list(range(8))


def test_without_quality_frames_existence_neutral_position_unknown():
    import rospy
    asm = CycleAssembler(expect_quality=False)
    frames = _cycle_frames(1, None)
    out = []
    for arb, data in [frames[0], frames[1], frames[3]]:
        out += asm.feed(arb, data, 1.0)
    msg = ros_conversions.radar_cycle_to_msg(out[0], "radar", rospy.Time(1))
    assert not msg.objects[0].has_quality
    assert ros_conversions.existence_class_raw(msg.objects[0]) is None
    (det,) = ros_conversions.radar_msg_to_detections(msg)
    assert det.existence == 0.5
    assert radar_position_unknown(radar_to_v2x(det, RigidTransform()))


def test_fusion_takes_the_camera_position_for_an_unknown_radar_position():
    cam = V2XObject(1000, 4.9, ObjectClass.PEDESTRIAN, 0.8, (10.5, 0.2), np.eye(2) * 0.3,
                    source_sensors=Sensor.CAMERA)
    unknown = V2XObject(3, 5.0, position=(10.0, 0.0),
                        position_cov=np.diag([UNKNOWN_POSITION_VAR, 0.01]),
                        source_sensors=Sensor.RADAR)
    known = V2XObject(3, 5.0, position=(10.0, 0.0), position_cov=np.diag([0.04, 0.01]),
                      source_sensors=Sensor.RADAR)
    (f,) = fuse([unknown], [cam])
    assert f.position == pytest.approx([10.5, 0.2]) and f.stamp_s == 4.9
    assert np.trace(f.position_cov) == pytest.approx(0.6)
    assert f.source_sensors == Sensor.RADAR | Sensor.CAMERA and f.object_id == 3
    (g,) = fuse([known], [cam])                         # a valid radar position is kept
    assert g.position == pytest.approx([10.0, 0.0]) and g.stamp_s == 5.0


@pytest.mark.parametrize("raw, deg", [(0, 180.0), (450, 0.0), (900, 180.0), (901, -179.6),
                                      (1023, -130.8), (449, -0.4)])
def test_orientation_wrapped(raw, deg):
    data = bytearray(8)
    from v2x_perception.obu.ars408 import motorola_put
    motorola_put(data, 39, 10, raw)
    assert decode_frame(EXTENDED_ID, bytes(data)).orientation_deg == pytest.approx(deg)
    assert wrap_deg(-180.0) == 180.0 and wrap_deg(540.0) == 180.0


@pytest.mark.parametrize("state", [6, 7])
def test_undefined_meas_state_not_deleted_and_counted(state):
    problems = []
    asm = CycleAssembler(expect_extended=False, on_problem=lambda k, d: problems.append(k))
    asm.feed(*encode_frame(STATUS_ID, {"NofObjects": 1, "MeasCounter": 1}), 0.0)
    asm.feed(*encode_frame(GENERAL_ID, {"Obj_ID": 1, "Obj_DistLong": 5.0}), 0.0)
    (cyc,) = asm.feed(*_quality(meas_state=state), 0.0)
    assert int(cyc.objects[0].quality.meas_state) == state
    assert cyc.objects[0].quality.meas_state != MeasState.DELETED
    assert asm.stats["undefined_meas_states"] == 1 and "undefined_meas_state" in problems


@pytest.mark.parametrize("first, second, lost, resets", [
    (500, 0, 0, 1),           # the sensor restarted its counter: backwards jump
    (3, 30000, 0, 1),         # forward jump far beyond any plausible loss
    (65000, 40000, 0, 1),
    (100, 1101, 1000, 0),     # exactly the threshold: still lost cycles
    (100, 1102, 0, 1),        # one more: a reset
    (65535, 0, 0, 0), (65000, 464, 999, 0)])   # wraps stay losses
def test_meas_counter_reset_is_not_lost_cycles(first, second, lost, resets):
    problems = []
    asm = CycleAssembler(on_problem=lambda k, d: problems.append(k))
    asm.feed(*encode_frame(STATUS_ID, {"NofObjects": 0, "MeasCounter": first}), 0.0)
    (cyc,) = asm.feed(*encode_frame(STATUS_ID, {"NofObjects": 0, "MeasCounter": second}), 0.1)
    assert cyc.lost_cycles == lost and asm.stats["lost_cycles"] == lost
    assert asm.stats["resets"] == resets
    assert ("sensor_reset" in problems) == bool(resets)
    (nxt,) = asm.feed(*encode_frame(STATUS_ID, {"NofObjects": 0,
                                                "MeasCounter": (second + 1) % 65536}), 0.2)
    assert nxt.lost_cycles == 0                          # counting resumes from the new value


def test_reset_threshold_is_configurable():
    asm = CycleAssembler(reset_jump_cycles=10)
    asm.feed(*encode_frame(STATUS_ID, {"MeasCounter": 0}), 0.0)
    (cyc,) = asm.feed(*encode_frame(STATUS_ID, {"MeasCounter": 12}), 0.1)
    assert cyc.lost_cycles == 0 and asm.stats["resets"] == 1
    with pytest.raises(ValueError):
        CycleAssembler(reset_jump_cycles=0)

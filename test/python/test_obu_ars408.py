"""OBU radar section: ARS408-21 decoding against hand-built golden frames (pure, no ROS master).

The frames here are built by an *independent* packer: it uses Continental's LSB start bits (the
"Conti" column of the layout table, typed in below, not derived from the decoder) and sets one bit
at a time, walking Motorola order. Three frames are also written out byte by byte by hand.
"""

import math
import random

import numpy as np
import pytest

from v2x_perception.obu import ars408
from v2x_perception.obu.ars408 import (CycleAssembler, DecodeError, DynProp, EgoMotion,
                                       MeasState, MountPose, ObjClass, decode_frame,
                                       encode_frame, ground_velocity)

# name: (Conti LSB start bit, length, scale, offset)
CONTI = {
    0x60A: {"NofObjects": (0, 8, 1, 0), "MeasCounter": (16, 16, 1, 0),
            "InterfaceVersion": (28, 4, 1, 0)},
    0x60B: {"Obj_ID": (0, 8, 1, 0), "Obj_DistLong": (19, 13, 0.2, -500.0),
            "Obj_DistLat": (24, 11, 0.2, -204.6), "Obj_VrelLong": (46, 10, 0.25, -128.0),
            "Obj_VrelLat": (53, 9, 0.25, -64.0), "Obj_DynProp": (48, 3, 1, 0),
            "Obj_RCS": (56, 8, 0.5, -64.0)},
    0x60C: {"Obj_ID": (0, 8, 1, 0), "Obj_DistLong_rms": (11, 5, 1, 0),
            "Obj_DistLat_rms": (22, 5, 1, 0), "Obj_VrelLong_rms": (17, 5, 1, 0),
            "Obj_VrelLat_rms": (28, 5, 1, 0), "Obj_ArelLong_rms": (39, 5, 1, 0),
            "Obj_ArelLat_rms": (34, 5, 1, 0), "Obj_Orientation_rms": (45, 5, 1, 0),
            "Obj_MeasState": (50, 3, 1, 0), "Obj_ProbOfExist": (53, 3, 1, 0)},
    0x60D: {"Obj_ID": (0, 8, 1, 0), "Obj_ArelLong": (21, 11, 0.01, -10.0),
            "Obj_ArelLat": (28, 9, 0.01, -2.5), "Obj_Class": (24, 3, 1, 0),
            "Obj_OrientationAngle": (46, 10, 0.4, -180.0), "Obj_Length": (48, 8, 0.2, 0),
            "Obj_Width": (56, 8, 0.2, 0)},
}
DLC = {0x60A: 4, 0x60B: 8, 0x60C: 7, 0x60D: 8}


def pack(frame_id, raws, dlc=None):
    """Independent Motorola packer: Conti LSB start, one bit at a time."""
    data = [0] * 8
    for name, raw in raws.items():
        pos, length = CONTI[frame_id][name][:2]
        assert 0 <= raw < (1 << length)
        for i in range(length):
            if (raw >> i) & 1:
                data[pos // 8] |= 1 << (pos % 8)
            pos = pos - 15 if pos % 8 == 7 else pos + 1   # next more significant bit
    return bytes(data[:DLC[frame_id] if dlc is None else dlc])


def raw_of(frame_id, name, value):
    _, _, scale, offset = CONTI[frame_id][name]
    return int(round((value - offset) / scale))


def general(obj_id, x, y, vx=0.0, vy=0.0, dyn=0, rcs=0.0):
    f = 0x60B
    return f, pack(f, {"Obj_ID": obj_id, "Obj_DistLong": raw_of(f, "Obj_DistLong", x),
                       "Obj_DistLat": raw_of(f, "Obj_DistLat", y),
                       "Obj_VrelLong": raw_of(f, "Obj_VrelLong", vx),
                       "Obj_VrelLat": raw_of(f, "Obj_VrelLat", vy), "Obj_DynProp": dyn,
                       "Obj_RCS": raw_of(f, "Obj_RCS", rcs)})


def status(n, counter):
    return 0x60A, pack(0x60A, {"NofObjects": n, "MeasCounter": counter, "InterfaceVersion": 1})


def quality(obj_id, dl=10, dt=12):
    return 0x60C, pack(0x60C, {"Obj_ID": obj_id, "Obj_DistLong_rms": dl, "Obj_DistLat_rms": dt,
                               "Obj_VrelLong_rms": 5, "Obj_VrelLat_rms": 6,
                               "Obj_MeasState": 2, "Obj_ProbOfExist": 7})


def extended(obj_id, cls=3):
    f = 0x60D
    return f, pack(f, {"Obj_ID": obj_id, "Obj_Class": cls,
                       "Obj_ArelLong": raw_of(f, "Obj_ArelLong", 0.0),
                       "Obj_ArelLat": raw_of(f, "Obj_ArelLat", 0.0),
                       "Obj_OrientationAngle": raw_of(f, "Obj_OrientationAngle", 0.0),
                       "Obj_Length": 3, "Obj_Width": 3})


# --- layout ---

def test_dbc_start_bits_match_continental_lsb_bits():
    for frame_id, signals in ars408.SIGNALS.items():
        for sig in signals:
            assert ars408.lsb_start_bit(sig.start, sig.length) == CONTI[frame_id][sig.name][0], sig
            assert (sig.length, sig.scale, sig.offset) == pytest.approx(
                CONTI[frame_id][sig.name][1:]), sig
    assert ars408.MIN_DLC == DLC


def test_rms_tables():
    assert len(ars408.RMS_TABLE) == 32 and math.isnan(ars408.RMS_TABLE[31])
    assert ars408.RMS_TABLE[0] == 0.005 and ars408.RMS_TABLE[30] == 10.0
    # Both tables follow a geometric law from 0.005 over 30 steps (to the printed 3 decimals).
    for table, top in ((ars408.RMS_TABLE, 10.0), (ars408.ORIENTATION_RMS_TABLE, 180.0)):
        law = 0.005 * (top / 0.005) ** (np.arange(31) / 30.0)
        np.testing.assert_allclose(table[:31], law, rtol=0.06, atol=6e-4)


# --- hand-written golden frames (bytes worked out on paper) ---

def test_golden_status_frame():
    st = decode_frame(0x60A, bytes.fromhex("03123410"))
    assert (st.n_objects, st.meas_counter, st.interface_version) == (3, 0x1234, 1)


def test_golden_general_frame():
    g = decode_frame(0x60B, bytes.fromhex("055013F07620C28B"))
    assert g.obj_id == 5
    assert g.dist_long_m == pytest.approx(12.4)
    assert g.dist_lat_m == pytest.approx(-3.0)     # negative: to the right
    assert g.vrel_long_mps == pytest.approx(-10.0)  # negative: approaching
    assert g.vrel_lat_mps == pytest.approx(1.5)
    assert g.dyn_prop is DynProp.ONCOMING
    assert g.rcs_dbsm == pytest.approx(5.5)


def test_golden_quality_frame():
    q = decode_frame(0x60C, bytes.fromhex("055507F385E0A8"))
    assert q.obj_id == 5
    assert q.dist_long_rms_m == 0.063 and q.dist_lat_rms_m == 0.794
    assert q.vrel_long_rms_mps == 0.011 and math.isnan(q.vrel_lat_rms_mps)
    assert q.arel_long_rms_mps2 == 0.029 and q.arel_lat_rms_mps2 == 0.006
    assert q.orientation_rms_deg == 0.949
    assert q.meas_state is MeasState.MEASURED
    assert q.prob_of_exist_raw == 5 and q.prob_of_exist == 0.9


def test_golden_extended_frame():
    e = decode_frame(0x60D, bytes.fromhex("058C6C838CC01709"))
    assert e.obj_id == 5
    assert e.arel_long_mps2 == pytest.approx(1.23)
    assert e.arel_lat_mps2 == pytest.approx(-0.5)
    assert e.obj_class is ObjClass.PEDESTRIAN
    assert e.orientation_deg == pytest.approx(45.2)
    assert e.length_m == pytest.approx(4.6) and e.width_m == pytest.approx(1.8)


def test_meas_counter_is_big_endian_and_poe_not_from_meas_state():
    st = decode_frame(0x60A, pack(0x60A, {"MeasCounter": 0x0102}))
    assert st.meas_counter == 0x0102
    q = decode_frame(0x60C, pack(0x60C, {"Obj_MeasState": 5, "Obj_ProbOfExist": 1}))
    assert q.meas_state is MeasState.NEW_FROM_MERGE and q.prob_of_exist_raw == 1


# --- every field against the independent packer, random values ---

@pytest.mark.parametrize("frame_id", sorted(CONTI))
def test_every_field_random_frames(frame_id):
    rng = random.Random(frame_id)
    names = {0x60A: ("n_objects", "meas_counter", "interface_version")}
    for _ in range(300):
        raws = {n: rng.randrange(1 << spec[1]) for n, spec in CONTI[frame_id].items()}
        data = pack(frame_id, raws)
        decoded = decode_frame(frame_id, data)
        for sig in ars408.SIGNALS[frame_id]:
            assert sig.raw(data) == raws[sig.name], sig.name
        if frame_id == 0x60A:
            assert [getattr(decoded, n) for n in names[0x60A]] == [
                raws["NofObjects"], raws["MeasCounter"], raws["InterfaceVersion"]]
        elif frame_id == 0x60B:
            assert decoded.dist_long_m == pytest.approx(raws["Obj_DistLong"] * 0.2 - 500.0)
            assert decoded.dist_lat_m == pytest.approx(raws["Obj_DistLat"] * 0.2 - 204.6)
            assert decoded.vrel_long_mps == pytest.approx(raws["Obj_VrelLong"] * 0.25 - 128.0)
            assert decoded.vrel_lat_mps == pytest.approx(raws["Obj_VrelLat"] * 0.25 - 64.0)
            assert decoded.dyn_prop == raws["Obj_DynProp"]
            assert decoded.rcs_dbsm == pytest.approx(raws["Obj_RCS"] * 0.5 - 64.0)
        elif frame_id == 0x60D:
            assert decoded.arel_long_mps2 == pytest.approx(raws["Obj_ArelLong"] * 0.01 - 10.0)
            assert decoded.arel_lat_mps2 == pytest.approx(raws["Obj_ArelLat"] * 0.01 - 2.5)
            assert decoded.obj_class == raws["Obj_Class"]
            # Raw reaches 229.2 deg: wrapped to (-180, 180].
            assert decoded.orientation_deg == pytest.approx(
                ars408.wrap_deg(raws["Obj_OrientationAngle"] * 0.4 - 180.0))
            assert -180.0 < decoded.orientation_deg <= 180.0
            assert decoded.length_m == pytest.approx(raws["Obj_Length"] * 0.2)
            assert decoded.width_m == pytest.approx(raws["Obj_Width"] * 0.2)
        # The module's encoder must produce the very same bytes.
        phys = {n: r * CONTI[frame_id][n][2] + CONTI[frame_id][n][3] for n, r in raws.items()}
        assert encode_frame(frame_id, phys)[1] == data


def test_scaling_extremes():
    lo = decode_frame(0x60B, pack(0x60B, {}))
    assert (lo.dist_long_m, lo.dist_lat_m, lo.vrel_long_mps, lo.vrel_lat_mps, lo.rcs_dbsm) == \
        pytest.approx((-500.0, -204.6, -128.0, -64.0, -64.0))
    hi = decode_frame(0x60B, pack(0x60B, {n: (1 << s[1]) - 1 for n, s in CONTI[0x60B].items()}))
    assert hi.dist_long_m == pytest.approx(8191 * 0.2 - 500.0)
    assert hi.dist_lat_m == pytest.approx(2047 * 0.2 - 204.6)
    assert hi.vrel_long_mps == pytest.approx(1023 * 0.25 - 128.0)
    assert hi.rcs_dbsm == pytest.approx(255 * 0.5 - 64.0)


# --- DLCs, ids ---

def test_real_dlcs_accepted_short_rejected_long_accepted():
    assert decode_frame(*status(2, 7)) is not None              # DLC 4
    assert len(quality(1)[1]) == 7 and decode_frame(*quality(1)) is not None
    with pytest.raises(DecodeError):
        decode_frame(0x60A, b"\x01\x02\x03")
    with pytest.raises(DecodeError):
        decode_frame(0x60B, general(1, 10, 0)[1][:7])
    with pytest.raises(DecodeError):
        decode_frame(0x60C, quality(1)[1][:6])
    assert decode_frame(0x60A, status(2, 7)[1] + b"\0" * 4).n_objects == 2


def test_unknown_ids_and_sensor_id_offset():
    assert decode_frame(0x600, bytes(8)) is None      # cluster status
    assert decode_frame(0x201, bytes(8)) is None      # radar state
    assert decode_frame(0x61B, general(1, 10, 0)[1]) is None
    assert decode_frame(0x61B, general(1, 10, 0)[1], sensor_id=1).dist_long_m == pytest.approx(10)
    assert encode_frame(0x60B, {}, sensor_id=2)[0] == 0x62B


# --- cycle assembly ---

def _feed(asm, frames, t0=0.0):
    out = []
    for i, (fid, data) in enumerate(frames):
        out.extend((i, c) for c in asm.feed(fid, data, t0 + 0.001 * i))
    return out


def test_frames_joined_by_id_not_arrival_order_and_published_when_complete():
    asm = CycleAssembler()
    frames = [status(3, 100),
              general(7, 70.0, 1.0), general(2, 20.0, -2.0), general(5, 50.0, 0.0),
              quality(5, dl=5), quality(7, dl=7), quality(2, dl=2),
              extended(2, cls=1), extended(5, cls=3), extended(7, cls=5)]
    out = _feed(asm, frames)
    assert len(out) == 1
    index, cyc = out[0]
    assert index == len(frames) - 1            # on the last expected frame, not one cycle late
    assert cyc.complete and cyc.meas_counter == 100 and cyc.lost_cycles == 0
    assert [o.obj_id for o in cyc.objects] == [2, 5, 7]
    by_id = {o.obj_id: o for o in cyc.objects}
    for oid, x, cls in ((2, 20.0, ObjClass.CAR), (5, 50.0, ObjClass.PEDESTRIAN),
                        (7, 70.0, ObjClass.BICYCLE)):
        assert by_id[oid].general.dist_long_m == pytest.approx(x)
        assert by_id[oid].quality.dist_long_rms_m == ars408.RMS_TABLE[oid]
        assert by_id[oid].extended.obj_class is cls
    assert cyc.stamp_s == 0.0


def test_without_extended_info_published_after_last_quality():
    asm = CycleAssembler(expect_extended=False)
    out = _feed(asm, [status(2, 1), general(1, 10, 0), general(3, 30, 0), quality(3), quality(1)])
    assert [i for i, _ in out] == [4] and out[0][1].complete


def test_general_only_published_after_all_generals():
    asm = CycleAssembler(expect_quality=False, expect_extended=False)
    out = _feed(asm, [status(2, 1), general(1, 10, 0), general(3, 30, 0)])
    assert [i for i, _ in out] == [2]


def test_empty_cycle_published_on_status():
    asm = CycleAssembler()
    out = _feed(asm, [status(0, 1), status(0, 2)])
    assert [(i, c.n_objects, c.complete) for i, c in out] == [(0, 0, True), (1, 0, True)]


def test_incomplete_cycle_closed_by_next_status_then_expectation_dropped():
    problems = []
    asm = CycleAssembler(on_problem=lambda k, d: problems.append(k))
    out = _feed(asm, [status(2, 1), general(1, 10, 0), general(2, 20, 0), quality(1), quality(2),
                      status(1, 2), general(4, 40, 0), quality(4)])
    assert [(i, c.meas_counter, c.complete) for i, c in out] == [(5, 1, False), (7, 2, True)]
    assert "incomplete_cycle" in problems and "not_expecting" in problems
    assert out[0][1].objects[0].extended is None and out[0][1].objects[0].quality is not None


def test_incomplete_cycle_flushed_by_timeout():
    asm = CycleAssembler()
    asm.feed(*status(1, 1), 10.0)
    assert asm.flush(10.05, 0.2) == []
    cycles = asm.flush(10.5, 0.2)
    assert len(cycles) == 1 and not cycles[0].complete and cycles[0].objects == []
    assert asm.flush(11.0, 0.2) == []


@pytest.mark.parametrize("first, second, lost", [(100, 101, 0), (100, 103, 2), (65535, 0, 0),
                                                 (65534, 1, 2), (7, 7, 0)])
def test_lost_cycles_by_meas_counter_with_wrap(first, second, lost):
    asm = CycleAssembler()
    asm.feed(*status(0, first), 0.0)
    (cyc,) = asm.feed(*status(0, second), 0.1)
    assert cyc.lost_cycles == lost and asm.stats["lost_cycles"] == lost


def test_orphan_duplicate_short_and_unknown_frames_are_counted_not_fatal():
    problems = []
    asm = CycleAssembler(expect_quality=False, expect_extended=False,
                         on_problem=lambda k, d: problems.append(k))
    out = _feed(asm, [general(1, 10, 0),                 # before any status frame
                      (0x60A, b"\x01"),                    # short
                      (0x123, b"\xff" * 8),                # unknown id
                      status(2, 5), general(1, 10, 0), general(1, 11, 0), general(2, 20, 0),
                      general(3, 30, 0)])                  # after publication
    assert len(out) == 1 and out[0][1].objects[0].general.dist_long_m == pytest.approx(11.0)
    assert asm.stats["orphan_frames"] == 2 and asm.stats["short_frames"] == 1
    assert asm.stats["unknown_ids"] == 1 and asm.stats["duplicate_ids"] == 1
    assert {"orphan_frame", "short_frame", "duplicate_id"} <= set(problems)


def test_garbage_never_raises():
    rng = random.Random(1)
    asm = CycleAssembler()
    for i in range(5000):
        fid = rng.choice([0x60A, 0x60B, 0x60C, 0x60D, 0x60E, 0x701, rng.randrange(0x800)])
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
        asm.feed(fid, data, i * 0.001)
    assert asm.stats["frames"] == 5000


def test_covariance_axes_x_is_dist_long():
    asm = CycleAssembler(expect_extended=False)
    asm.feed(*status(1, 1), 0.0)
    asm.feed(*general(1, 30.0, 2.0), 0.0)
    (cyc,) = asm.feed(*quality(1, dl=20, dt=5), 0.0)
    obj = cyc.objects[0]
    cov = obj.position_covariance()
    assert cov[0, 0] == pytest.approx(0.794 ** 2)   # DistLong_rms on x
    assert cov[1, 1] == pytest.approx(0.018 ** 2)   # DistLat_rms on y
    vcov = obj.velocity_covariance()
    assert vcov[0, 0] == pytest.approx(0.018 ** 2) and vcov[1, 1] == pytest.approx(0.023 ** 2)


def test_polar_quantities():
    obj = ars408.RadarObject(decode_frame(*general(1, 30.0, 40.0, vx=-3.0, vy=-4.0)))
    assert obj.range_m == pytest.approx(50.0)
    assert obj.azimuth_rad == pytest.approx(math.atan2(40, 30))
    assert obj.doppler_velocity_mps == pytest.approx(-5.0)   # approaching


# --- ego-motion compensation ---

def test_stationary_object_ego_driving_straight():
    v = ground_velocity([20.0, 3.0], [-10.0, 0.0], EgoMotion((10.0, 0.0), 0.0), MountPose(3.5, 0))
    np.testing.assert_allclose(v, [0.0, 0.0], atol=1e-12)


def test_stationary_object_ego_turning_with_mount_offset():
    """Turning at omega about base_link: a static object at p_base appears to move at -omega x p."""
    omega, v_ego = 0.3, np.array([8.0, 0.0])
    mount = MountPose(3.7, 0.4, 0.0)
    p_radar = np.array([25.0, -5.0])
    p_base = p_radar + [3.7, 0.4]
    v_rel = -v_ego - omega * np.array([-p_base[1], p_base[0]])
    np.testing.assert_allclose(ground_velocity(p_radar, v_rel, EgoMotion(v_ego, omega), mount),
                               [0.0, 0.0], atol=1e-12)
    # Ignoring the lever arm of the mount alone would leave omega * r_mount of error.
    wrong = ground_velocity(p_radar, v_rel, EgoMotion(v_ego, omega), MountPose(0, 0, 0))
    assert np.linalg.norm(wrong) == pytest.approx(omega * math.hypot(3.7, 0.4))


def test_side_mounted_radar_moving_object():
    """Radar looking left (yaw +90 deg); a pedestrian walking forward at 1.5 m/s, ego at 5 m/s."""
    mount = MountPose(1.0, 0.9, math.pi / 2)
    ego = EgoMotion((5.0, 0.0), 0.0)
    # In radar axes base-forward is -y; relative velocity = (1.5 - 5) m/s along base x.
    v = ground_velocity([6.0, 0.0], [0.0, 3.5], ego, mount)
    np.testing.assert_allclose(mount.rotation @ v, [1.5, 0.0], atol=1e-12)


def test_encoder_rms_index():
    assert ars408.rms_index(0.063) == 10
    assert ars408.rms_index(float("nan")) == 31
    assert ars408.rms_index(100.0) == 30

"""Continental ARS408-21 object list over CAN: decoder, cycle assembler, ego-motion compensation.

ROS-free (python-can is not even imported: frames are ``(arbitration_id, data)`` pairs), so the
decoder is tested against hand-built golden frames.

Layout (all signals Motorola / big-endian, unsigned raw, ``physical = raw * scale + offset``).
``start`` is the DBC (Vector) start bit, i.e. the signal's MSB in "sawtooth" numbering (bit 7 of
byte 0 = 7, bit 0 of byte 1 = 8); Continental's tables give the LSB instead (:func:`lsb_start_bit`).

========  ======================  =========  ========  ========================================
frame     signal                  DBC start  length    scale, offset / values
========  ======================  =========  ========  ========================================
0x60A     NofObjects              7          8         objects announced in this cycle
0x60A     MeasCounter             15         16        +1 per cycle, wraps at 65536
0x60A     InterfaceVersion        31         4         raw
0x60B     Obj_ID                  7          8         raw
0x60B     Obj_DistLong            15         13        0.2 m, -500 (x, forward)
0x60B     Obj_DistLat             18         11        0.2 m, -204.6 (y, left)
0x60B     Obj_VrelLong            39         10        0.25 m/s, -128 (relative)
0x60B     Obj_VrelLat             45         9         0.25 m/s, -64 (relative)
0x60B     Obj_DynProp             50         3         :class:`DynProp`
0x60B     Obj_RCS                 63         8         0.5 dBm^2, -64
0x60C     Obj_DistLong_rms        15         5         :data:`RMS_TABLE` [m]
0x60C     Obj_DistLat_rms         10         5         :data:`RMS_TABLE` [m]
0x60C     Obj_VrelLong_rms        21         5         :data:`RMS_TABLE` [m/s]
0x60C     Obj_VrelLat_rms         16         5         :data:`RMS_TABLE` [m/s]
0x60C     Obj_ArelLong_rms        27         5         :data:`RMS_TABLE` [m/s^2]
0x60C     Obj_ArelLat_rms         38         5         :data:`RMS_TABLE` [m/s^2]
0x60C     Obj_Orientation_rms     33         5         :data:`ORIENTATION_RMS_TABLE` [deg]
0x60C     Obj_MeasState           52         3         :class:`MeasState`
0x60C     Obj_ProbOfExist         55         3         :data:`PROB_OF_EXIST_MIN`
0x60D     Obj_ArelLong            15         11        0.01 m/s^2, -10
0x60D     Obj_ArelLat             20         9         0.01 m/s^2, -2.5
0x60D     Obj_Class               26         3         :class:`ObjClass`
0x60D     Obj_OrientationAngle    39         10        0.4 deg, -180
0x60D     Obj_Length              55         8         0.2 m
0x60D     Obj_Width               63         8         0.2 m
========  ======================  =========  ========  ========================================

DLCs of a real sensor: 0x60A 4, 0x60B 8, 0x60C 7, 0x60D 8 (shorter frames are rejected, longer
ones accepted). With ``RadarCfg_SensorID = n`` every id is offset by ``0x10 * n``.

Radar frame (REP-103): x forward (DistLong), y left (DistLat), z up; origin at the sensor.

Cycle: 0x60A (NofObjects, MeasCounter), then NofObjects 0x60B, then the 0x60C and 0x60D frames
(if the sensor is configured to send them). :class:`CycleAssembler` joins the frames of one object
by Obj_ID (never by arrival order), publishes a cycle as soon as every expected frame has arrived
and otherwise when the next 0x60A (or a timeout) closes it, and counts lost cycles from the
MeasCounter (a jump of more than :data:`RESET_JUMP_CYCLES` is a sensor reset, not a loss).
Invalid values stay invalid: rms raw 31 -> NaN, ProbOfExist raw 0 -> NaN, MeasState 6/7 kept as
undefined (counted), orientation wrapped to (-180, 180]. Known bugs of other drivers avoided here: covariance axes swapped (x is DistLong),
0x60C/0x60D matched by arrival index, publishing one cycle late, MeasCounter read little-endian,
ProbOfExist read from MeasState's bits, no ego-motion compensation.
"""

import dataclasses
import enum
import math
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

STATUS_ID = 0x60A
GENERAL_ID = 0x60B
QUALITY_ID = 0x60C
EXTENDED_ID = 0x60D
#: Minimum data length [bytes] per frame, as a real ARS408 sends them.
MIN_DLC = {STATUS_ID: 4, GENERAL_ID: 8, QUALITY_ID: 7, EXTENDED_ID: 8}
MEAS_COUNTER_MODULO = 1 << 16

#: Distance / velocity / acceleration rms by raw index 0..31 (31 = invalid -> NaN).
RMS_TABLE = (0.005, 0.006, 0.008, 0.011, 0.014, 0.018, 0.023, 0.029, 0.038, 0.049, 0.063, 0.081,
             0.105, 0.135, 0.174, 0.224, 0.288, 0.371, 0.478, 0.616, 0.794, 1.023, 1.317, 1.697,
             2.187, 2.817, 3.630, 4.676, 6.025, 7.762, 10.000, float("nan"))
#: Orientation rms [deg] by raw index: the same geometric law from 0.005 to 180 deg (31 = invalid).
ORIENTATION_RMS_TABLE = (0.005, 0.007, 0.010, 0.014, 0.020, 0.029, 0.041, 0.058, 0.082, 0.116,
                         0.165, 0.234, 0.332, 0.471, 0.669, 0.949, 1.346, 1.909, 2.709, 3.843,
                         5.451, 7.734, 10.971, 15.565, 22.081, 31.325, 44.439, 63.044, 89.437,
                         126.881, 180.000, float("nan"))
#: Obj_ProbOfExist raw -> lower bound of its probability class (1 <25 %, ..., 7 <=100 %); raw 0
#: is "invalid" -> NaN (never 0.0, which is the "< 25 %" class).
PROB_OF_EXIST_MIN = (float("nan"), 0.0, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999)
#: A MeasCounter jump that would mean more lost cycles than this is a sensor reset (the counter
#: restarted), not a loss: 1000 cycles are 72 s of the ARS408's nominal 72 ms cycle. A backwards
#: jump (the counter restarting at 0 from anything above 1000) always exceeds it: modulo 2^16 it
#: is a forward step of more than 64,535.
RESET_JUMP_CYCLES = 1000


def wrap_deg(angle_deg: float) -> float:
    """``angle_deg`` wrapped to (-180, 180] (Obj_OrientationAngle's raw range reaches 229.2)."""
    return 180.0 - (180.0 - angle_deg) % 360.0


class DynProp(enum.IntEnum):
    """Obj_DynProp: dynamic property (needs ego speed/yaw rate on 0x300/0x301 to be meaningful)."""

    MOVING = 0
    STATIONARY = 1
    ONCOMING = 2
    STATIONARY_CANDIDATE = 3
    UNKNOWN = 4
    CROSSING_STATIONARY = 5
    CROSSING_MOVING = 6
    STOPPED = 7


class MeasState(enum.IntEnum):
    """Obj_MeasState. Continental defines 0..5; 6 and 7 are undefined: decoded as themselves
    (``RESERVED_6``/``RESERVED_7``, never as DELETED) and counted by :class:`CycleAssembler`
    (``undefined_meas_states``)."""

    DELETED = 0
    NEW = 1
    MEASURED = 2
    PREDICTED = 3
    DELETED_FOR_MERGE = 4
    NEW_FROM_MERGE = 5
    RESERVED_6 = 6
    RESERVED_7 = 7


class ObjClass(enum.IntEnum):
    """Obj_Class (3 = pedestrian per ars_40X; Continental's docs mark it "not used" on some
    firmware: check on the hardware)."""

    POINT = 0
    CAR = 1
    TRUCK = 2
    PEDESTRIAN = 3
    MOTORCYCLE = 4
    BICYCLE = 5
    WIDE = 6
    RESERVED = 7


@dataclasses.dataclass(frozen=True)
class Signal:
    """One CAN signal: Motorola, unsigned raw, ``physical = raw * scale + offset``.

    :param start: DBC start bit (MSB, sawtooth numbering).
    :param length: number of bits.
    """

    name: str
    start: int
    length: int
    scale: float = 1.0
    offset: float = 0.0

    @property
    def last_byte(self) -> int:
        """Index of the byte that holds the LSB (the frame must be at least this long + 1)."""
        return lsb_start_bit(self.start, self.length) // 8

    def raw(self, data: bytes) -> int:
        return motorola_raw(data, self.start, self.length)

    def physical(self, data: bytes) -> float:
        return self.raw(data) * self.scale + self.offset

    def to_raw(self, value: float) -> int:
        """Inverse scaling, rounded and clamped to the raw range (for the encoder)."""
        raw = int(round((value - self.offset) / self.scale))
        return min(max(raw, 0), (1 << self.length) - 1)


def _sawtooth_to_be_index(bit: int) -> int:
    """Position (LSB = 0) of a sawtooth bit in the frame read as one 64-bit big-endian integer."""
    return (7 - bit // 8) * 8 + bit % 8


def lsb_start_bit(msb_start: int, length: int) -> int:
    """Continental's start bit (the LSB, sawtooth numbering) of a Motorola signal."""
    lsb = _sawtooth_to_be_index(msb_start) - length + 1
    return (7 - lsb // 8) * 8 + lsb % 8


def motorola_raw(data: bytes, msb_start: int, length: int) -> int:
    """Raw unsigned value of a Motorola signal; ``data`` is zero-padded to 8 bytes."""
    word = int.from_bytes(bytes(data[:8]).ljust(8, b"\0"), "big")
    lsb = _sawtooth_to_be_index(msb_start) - length + 1
    return (word >> lsb) & ((1 << length) - 1)


def motorola_put(buffer: bytearray, msb_start: int, length: int, raw: int) -> None:
    """Write a raw Motorola signal into an 8-byte ``buffer`` in place (the encoder's primitive)."""
    word = int.from_bytes(bytes(buffer), "big")
    lsb = _sawtooth_to_be_index(msb_start) - length + 1
    mask = ((1 << length) - 1) << lsb
    word = (word & ~mask) | ((int(raw) << lsb) & mask)
    buffer[:] = word.to_bytes(8, "big")


STATUS_SIGNALS = (Signal("NofObjects", 7, 8), Signal("MeasCounter", 15, 16),
                  Signal("InterfaceVersion", 31, 4))
GENERAL_SIGNALS = (Signal("Obj_ID", 7, 8), Signal("Obj_DistLong", 15, 13, 0.2, -500.0),
                   Signal("Obj_DistLat", 18, 11, 0.2, -204.6),
                   Signal("Obj_VrelLong", 39, 10, 0.25, -128.0),
                   Signal("Obj_VrelLat", 45, 9, 0.25, -64.0), Signal("Obj_DynProp", 50, 3),
                   Signal("Obj_RCS", 63, 8, 0.5, -64.0))
QUALITY_SIGNALS = (Signal("Obj_ID", 7, 8), Signal("Obj_DistLong_rms", 15, 5),
                   Signal("Obj_DistLat_rms", 10, 5), Signal("Obj_VrelLong_rms", 21, 5),
                   Signal("Obj_VrelLat_rms", 16, 5), Signal("Obj_ArelLong_rms", 27, 5),
                   Signal("Obj_ArelLat_rms", 38, 5), Signal("Obj_Orientation_rms", 33, 5),
                   Signal("Obj_MeasState", 52, 3), Signal("Obj_ProbOfExist", 55, 3))
EXTENDED_SIGNALS = (Signal("Obj_ID", 7, 8), Signal("Obj_ArelLong", 15, 11, 0.01, -10.0),
                    Signal("Obj_ArelLat", 20, 9, 0.01, -2.5), Signal("Obj_Class", 26, 3),
                    Signal("Obj_OrientationAngle", 39, 10, 0.4, -180.0),
                    Signal("Obj_Length", 55, 8, 0.2), Signal("Obj_Width", 63, 8, 0.2))
SIGNALS = {STATUS_ID: STATUS_SIGNALS, GENERAL_ID: GENERAL_SIGNALS, QUALITY_ID: QUALITY_SIGNALS,
           EXTENDED_ID: EXTENDED_SIGNALS}


class DecodeError(ValueError):
    """A frame of a known id that cannot be decoded (too short)."""


@dataclasses.dataclass(frozen=True)
class ObjectStatus:
    """0x60A Obj_0_Status."""

    n_objects: int
    meas_counter: int
    interface_version: int


@dataclasses.dataclass(frozen=True)
class ObjectGeneral:
    """0x60B Obj_1_General: position [m] and *relative* velocity [m/s] in the radar frame."""

    obj_id: int
    dist_long_m: float
    dist_lat_m: float
    vrel_long_mps: float
    vrel_lat_mps: float
    dyn_prop: DynProp
    rcs_dbsm: float


@dataclasses.dataclass(frozen=True)
class ObjectQuality:
    """0x60C Obj_2_Quality: standard deviations (NaN where the radar says invalid, rms raw 31);
    ``prob_of_exist`` NaN for raw 0 ("invalid"), ``prob_of_exist_raw`` the raw class 0..7."""

    obj_id: int
    dist_long_rms_m: float
    dist_lat_rms_m: float
    vrel_long_rms_mps: float
    vrel_lat_rms_mps: float
    arel_long_rms_mps2: float
    arel_lat_rms_mps2: float
    orientation_rms_deg: float
    meas_state: MeasState
    prob_of_exist: float     # lower bound of the class, [0, 1]; NaN = invalid (raw 0)
    prob_of_exist_raw: int


@dataclasses.dataclass(frozen=True)
class ObjectExtended:
    """0x60D Obj_3_Extended (``orientation_deg`` wrapped to (-180, 180])."""

    obj_id: int
    arel_long_mps2: float
    arel_lat_mps2: float
    obj_class: ObjClass
    orientation_deg: float
    length_m: float
    width_m: float


def _values(signals, data) -> Dict[str, float]:
    return {s.name: s.physical(data) for s in signals}


def decode_frame(arbitration_id: int, data: bytes, sensor_id: int = 0):
    """Decode one object-list frame.

    :param sensor_id: the radar's RadarCfg_SensorID (ids are offset by ``0x10 * sensor_id``).
    :returns: an :class:`ObjectStatus`, :class:`ObjectGeneral`, :class:`ObjectQuality` or
        :class:`ObjectExtended`; ``None`` for any other id (clusters, warnings, other nodes).
    :raises DecodeError: for a known id whose frame is shorter than its DLC.
    """
    base = arbitration_id - 0x10 * sensor_id
    if base not in SIGNALS:
        return None
    data = bytes(data)
    if len(data) < MIN_DLC[base]:
        raise DecodeError("frame 0x%03X has %d bytes, needs %d" % (arbitration_id, len(data),
                                                                  MIN_DLC[base]))
    v = _values(SIGNALS[base], data)
    if base == STATUS_ID:
        return ObjectStatus(int(v["NofObjects"]), int(v["MeasCounter"]), int(v["InterfaceVersion"]))
    if base == GENERAL_ID:
        return ObjectGeneral(int(v["Obj_ID"]), v["Obj_DistLong"], v["Obj_DistLat"],
                             v["Obj_VrelLong"], v["Obj_VrelLat"], DynProp(int(v["Obj_DynProp"])),
                             v["Obj_RCS"])
    if base == QUALITY_ID:
        poe = int(v["Obj_ProbOfExist"])
        state = int(v["Obj_MeasState"])
        return ObjectQuality(
            int(v["Obj_ID"]), RMS_TABLE[int(v["Obj_DistLong_rms"])],
            RMS_TABLE[int(v["Obj_DistLat_rms"])], RMS_TABLE[int(v["Obj_VrelLong_rms"])],
            RMS_TABLE[int(v["Obj_VrelLat_rms"])], RMS_TABLE[int(v["Obj_ArelLong_rms"])],
            RMS_TABLE[int(v["Obj_ArelLat_rms"])],
            ORIENTATION_RMS_TABLE[int(v["Obj_Orientation_rms"])],
            MeasState(state),
            PROB_OF_EXIST_MIN[poe], poe)
    return ObjectExtended(int(v["Obj_ID"]), v["Obj_ArelLong"], v["Obj_ArelLat"],
                          ObjClass(int(v["Obj_Class"])), wrap_deg(v["Obj_OrientationAngle"]),
                          v["Obj_Length"], v["Obj_Width"])


# --- encoder (log generation, simulation; the tests check it against an independent packer) ---

def encode_frame(base_id: int, values: Dict[str, float], sensor_id: int = 0) -> Tuple[int, bytes]:
    """Encode physical ``values`` (missing signals are 0 raw) into ``(arbitration_id, data)``.

    Rms and ProbOfExist signals take raw indices. Data length is the real sensor's DLC.
    """
    buf = bytearray(8)
    for sig in SIGNALS[base_id]:
        if sig.name in values:
            motorola_put(buf, sig.start, sig.length, sig.to_raw(values[sig.name]))
    return base_id + 0x10 * sensor_id, bytes(buf[:MIN_DLC[base_id]])


def rms_index(value: float, table=RMS_TABLE) -> int:
    """Index of the table entry nearest to ``value`` (in log scale); NaN -> invalid (31)."""
    if not math.isfinite(value):
        return len(table) - 1
    finite = np.log(np.asarray(table[:-1]))
    return int(np.argmin(np.abs(finite - math.log(max(value, 1e-9)))))


# --- joined objects and cycles ---

@dataclasses.dataclass
class RadarObject:
    """One object of a cycle, its frames joined by Obj_ID."""

    general: ObjectGeneral
    quality: Optional[ObjectQuality] = None
    extended: Optional[ObjectExtended] = None

    @property
    def obj_id(self) -> int:
        return self.general.obj_id

    @property
    def position(self) -> np.ndarray:
        """(x, y) [m] in the radar frame: x = DistLong, y = DistLat."""
        return np.array([self.general.dist_long_m, self.general.dist_lat_m])

    @property
    def relative_velocity(self) -> np.ndarray:
        """(VrelLong, VrelLat) [m/s] in the radar frame."""
        return np.array([self.general.vrel_long_mps, self.general.vrel_lat_mps])

    @property
    def range_m(self) -> float:
        return float(math.hypot(*self.position))

    @property
    def azimuth_rad(self) -> float:
        """CCW from the radar's x axis."""
        return float(math.atan2(self.general.dist_lat_m, self.general.dist_long_m))

    @property
    def doppler_velocity_mps(self) -> float:
        """Radial (line-of-sight) component of the relative velocity, positive receding."""
        r = self.range_m
        if r < 1e-6:
            return 0.0
        return float(np.dot(self.position, self.relative_velocity) / r)

    def position_covariance(self, default_std_m: Optional[float] = None) -> np.ndarray:
        """2x2 [m^2] in the radar frame: [0,0] = DistLong_rms^2 (x), [1,1] = DistLat_rms^2 (y).

        An axis whose rms is invalid (raw 31) or unknown (no 0x60C frame) is NaN, unless the
        caller names a ``default_std_m`` to put there: invalid is never a believable 1 m.
        """
        q = self.quality
        return _diag_cov(q.dist_long_rms_m if q else math.nan,
                         q.dist_lat_rms_m if q else math.nan, default_std_m)

    def velocity_covariance(self, default_std_mps: Optional[float] = None) -> np.ndarray:
        """2x2 [(m/s)^2] in the radar frame: [0,0] = VrelLong_rms^2, [1,1] = VrelLat_rms^2;
        NaN (or ``default_std_mps``^2) per invalid/unknown axis as :meth:`position_covariance`."""
        q = self.quality
        return _diag_cov(q.vrel_long_rms_mps if q else math.nan,
                         q.vrel_lat_rms_mps if q else math.nan, default_std_mps)


def _diag_cov(sx: float, sy: float, default_std: Optional[float]) -> np.ndarray:
    fill = math.nan if default_std is None else float(default_std)
    sx = sx if math.isfinite(sx) else fill
    sy = sy if math.isfinite(sy) else fill
    return np.diag([sx * sx, sy * sy])


@dataclasses.dataclass
class RadarCycle:
    """One measurement cycle of the object list.

    :param stamp_s: time of the cycle's 0x60A frame [s].
    :param complete: every expected frame arrived (else closed by the next 0x60A or a timeout).
    :param lost_cycles: cycles missing between the previous cycle and this one (MeasCounter gap).
    """

    meas_counter: int
    n_objects: int
    interface_version: int
    stamp_s: float
    objects: List[RadarObject]
    complete: bool
    lost_cycles: int = 0


class _OpenCycle:
    def __init__(self, status: ObjectStatus, stamp_s: float, lost: int):
        self.status = status
        self.stamp_s = stamp_s
        self.lost = lost
        self.frames: Dict[int, Dict[int, object]] = {GENERAL_ID: {}, QUALITY_ID: {},
                                                      EXTENDED_ID: {}}
        self.published = False


ProblemCallback = Callable[[str, str], None]


class CycleAssembler:
    """Turns a stream of CAN frames into :class:`RadarCycle` objects.

    :param expect_quality: wait for the 0x60C frames before publishing a cycle (RadarCfg
        SendQuality). Dropped automatically (with a problem report) when a cycle with objects had
        none, re-enabled when one arrives.
    :param expect_extended: the same for 0x60D (RadarCfg SendExtInfo).
    :param sensor_id: RadarCfg_SensorID (0..7).
    :param on_problem: called as ``on_problem(kind, detail)`` for every anomaly (short frame,
        lost cycles, sensor reset, orphan or duplicate frames, undefined MeasState, ...); the node
        logs these throttled.
    :param reset_jump_cycles: a MeasCounter step implying more lost cycles than this (forward, or
        backward = a step above ``65536 - reset_jump_cycles``) is a sensor reset: counted in
        ``stats["resets"]``, not in ``lost_cycles`` (:data:`RESET_JUMP_CYCLES`).
    """

    def __init__(self, expect_quality: bool = True, expect_extended: bool = True,
                 sensor_id: int = 0, on_problem: Optional[ProblemCallback] = None,
                 reset_jump_cycles: int = RESET_JUMP_CYCLES):
        if not 0 <= sensor_id <= 7:
            raise ValueError("sensor_id must be in 0..7, got %r" % sensor_id)
        if not 0 < reset_jump_cycles < MEAS_COUNTER_MODULO - 1:
            raise ValueError("reset_jump_cycles must be in 1..65534, got %r" % reset_jump_cycles)
        self.sensor_id = sensor_id
        self.reset_jump_cycles = int(reset_jump_cycles)
        self.expected = {QUALITY_ID: bool(expect_quality), EXTENDED_ID: bool(expect_extended)}
        self._on_problem = on_problem or (lambda kind, detail: None)
        self._open: Optional[_OpenCycle] = None
        self._last_counter: Optional[int] = None
        self.stats = {"frames": 0, "unknown_ids": 0, "short_frames": 0, "orphan_frames": 0,
                      "duplicate_ids": 0, "lost_cycles": 0, "resets": 0,
                      "undefined_meas_states": 0, "incomplete_cycles": 0, "cycles": 0}

    def _problem(self, kind: str, detail: str):
        self._on_problem(kind, detail)

    def feed(self, arbitration_id: int, data: bytes, stamp_s: float) -> List[RadarCycle]:
        """Process one frame received at ``stamp_s`` [s]; returns the cycles it completed."""
        self.stats["frames"] += 1
        try:
            decoded = decode_frame(arbitration_id, data, self.sensor_id)
        except DecodeError as exc:
            self.stats["short_frames"] += 1
            self._problem("short_frame", str(exc))
            return []
        if decoded is None:
            self.stats["unknown_ids"] += 1
            return []
        if isinstance(decoded, ObjectStatus):
            return self._on_status(decoded, stamp_s)
        return self._on_object_frame(arbitration_id - 0x10 * self.sensor_id, decoded)

    def flush(self, now_s: float, timeout_s: float) -> List[RadarCycle]:
        """Close an unpublished cycle whose status frame is older than ``timeout_s``."""
        if self._open and not self._open.published and now_s - self._open.stamp_s > timeout_s:
            return [self._close(complete=False)]
        return []

    def _on_status(self, status: ObjectStatus, stamp_s: float) -> List[RadarCycle]:
        out = []
        if self._open is not None and not self._open.published:
            out.append(self._close(complete=False))
        lost = 0
        if self._last_counter is not None:
            step = (status.meas_counter - self._last_counter) % MEAS_COUNTER_MODULO
            if step == 0:
                self._problem("repeated_counter", "MeasCounter %d repeated" % status.meas_counter)
            elif step - 1 > self.reset_jump_cycles:
                self.stats["resets"] += 1
                self._problem("sensor_reset", "MeasCounter jumped %d -> %d: sensor reset, not "
                              "counted as lost cycles" % (self._last_counter,
                                                          status.meas_counter))
            else:
                lost = step - 1
            if lost:
                self.stats["lost_cycles"] += lost
                self._problem("lost_cycles", "%d cycle(s) lost before MeasCounter %d"
                              % (lost, status.meas_counter))
        self._last_counter = status.meas_counter
        self._open = _OpenCycle(status, stamp_s, lost)
        if self._is_complete():
            out.append(self._close(complete=True))
        return out

    def _on_object_frame(self, base_id: int, frame) -> List[RadarCycle]:
        if base_id != GENERAL_ID and not self.expected[base_id]:
            self.expected[base_id] = True
            self._problem("expecting", "0x%03X frames seen: waiting for them from now on" % base_id)
        if base_id == QUALITY_ID and frame.meas_state >= MeasState.RESERVED_6:
            self.stats["undefined_meas_states"] += 1
            self._problem("undefined_meas_state", "object %d has Obj_MeasState %d (undefined)"
                          % (frame.obj_id, int(frame.meas_state)))
        cyc = self._open
        if cyc is None or cyc.published:
            self.stats["orphan_frames"] += 1
            self._problem("orphan_frame", "0x%03X for object %d outside an open cycle"
                          % (base_id, frame.obj_id))
            return []
        frames = cyc.frames[base_id]
        if frame.obj_id in frames:
            self.stats["duplicate_ids"] += 1
            self._problem("duplicate_id", "0x%03X for object %d twice in cycle %d"
                          % (base_id, frame.obj_id, cyc.status.meas_counter))
        frames[frame.obj_id] = frame
        if base_id == GENERAL_ID and len(frames) > cyc.status.n_objects:
            self._problem("too_many_objects", "cycle %d announced %d objects, got %d"
                          % (cyc.status.meas_counter, cyc.status.n_objects, len(frames)))
        if self._is_complete():
            return [self._close(complete=True)]
        return []

    def _is_complete(self) -> bool:
        cyc = self._open
        general_ids = set(cyc.frames[GENERAL_ID])
        if len(general_ids) < cyc.status.n_objects:
            return False
        return all(general_ids <= set(cyc.frames[k]) for k, on in self.expected.items() if on)

    def _close(self, complete: bool) -> RadarCycle:
        cyc = self._open
        cyc.published = True
        self.stats["cycles"] += 1
        if not complete:
            self.stats["incomplete_cycles"] += 1
            got = {k: len(v) for k, v in cyc.frames.items()}
            self._problem("incomplete_cycle", "cycle %d closed incomplete: %d objects announced, "
                          "frames 0x60B/0x60C/0x60D = %d/%d/%d"
                          % (cyc.status.meas_counter, cyc.status.n_objects, got[GENERAL_ID],
                             got[QUALITY_ID], got[EXTENDED_ID]))
            if got[GENERAL_ID] > 0:
                for kind, on in self.expected.items():
                    if on and got[kind] == 0:
                        self.expected[kind] = False
                        self._problem("not_expecting", "no 0x%03X frames in a cycle with objects:"
                                      " not waiting for them any more" % kind)
        quality, extended = cyc.frames[QUALITY_ID], cyc.frames[EXTENDED_ID]
        objects = [RadarObject(g, quality.get(i), extended.get(i))
                   for i, g in sorted(cyc.frames[GENERAL_ID].items())]
        return RadarCycle(cyc.status.meas_counter, cyc.status.n_objects,
                          cyc.status.interface_version, cyc.stamp_s, objects, complete, cyc.lost)


# --- ego-motion compensation ---

@dataclasses.dataclass
class EgoMotion:
    """Vehicle motion in base_link (REP-103 body axes).

    :param velocity_mps: (vx forward, vy left) of base_link's origin over ground [m/s].
    :param yaw_rate_rps: rotation rate about z [rad/s], CCW positive.
    """

    velocity_mps: Tuple[float, float] = (0.0, 0.0)
    yaw_rate_rps: float = 0.0


@dataclasses.dataclass
class MountPose:
    """Radar pose in base_link: position (x, y) [m] and yaw [rad]."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0

    @property
    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s], [s, c]])


def ground_velocity(position_radar, relative_velocity_radar, ego: EgoMotion,
                    mount: MountPose) -> np.ndarray:
    """Object velocity over ground, expressed in the radar axes [m/s].

    The radar's relative velocity is the rate of change of the object's position in the (moving,
    rotating) radar frame. With ``p`` the object position in base_link, the inertial velocity is
    ``v = R_mount v_rel + v_ego + omega x p``: the translation of base_link plus the rotation of the
    whole frame about it, which covers both the mount offset (``omega x r_mount``) and the
    object's own lever arm (``omega x R_mount p_radar``).
    """
    rot = mount.rotation
    p_base = np.array([mount.x_m, mount.y_m]) + rot @ np.asarray(position_radar, dtype=float)
    omega_cross_p = ego.yaw_rate_rps * np.array([-p_base[1], p_base[0]])
    v_base = rot @ np.asarray(relative_velocity_radar, dtype=float) + np.asarray(
        ego.velocity_mps, dtype=float) + omega_cross_p
    return rot.T @ v_base


@dataclasses.dataclass
class SimObject:
    """A simulated object for :func:`cycle_frames` (radar frame, relative velocity)."""

    obj_id: int
    x_m: float
    y_m: float
    vx_rel_mps: float = 0.0
    vy_rel_mps: float = 0.0
    obj_class: ObjClass = ObjClass.POINT
    dyn_prop: DynProp = DynProp.MOVING
    rcs_dbsm: float = 0.0
    dist_rms_m: Tuple[float, float] = (0.2, 0.2)
    vel_rms_mps: Tuple[float, float] = (0.3, 0.3)
    length_m: float = 0.6
    width_m: float = 0.6
    prob_of_exist_raw: int = 7


def cycle_frames(meas_counter: int, objects: List[SimObject], quality: bool = True,
                 extended: bool = True, sensor_id: int = 0) -> List[Tuple[int, bytes]]:
    """The frames a real ARS408 sends for one cycle, in its order (status, general*, quality*,
    extended*)."""
    frames = [encode_frame(STATUS_ID, {"NofObjects": len(objects),
                                       "MeasCounter": meas_counter % MEAS_COUNTER_MODULO,
                                       "InterfaceVersion": 1}, sensor_id)]
    for o in objects:
        frames.append(encode_frame(GENERAL_ID, {
            "Obj_ID": o.obj_id, "Obj_DistLong": o.x_m, "Obj_DistLat": o.y_m,
            "Obj_VrelLong": o.vx_rel_mps, "Obj_VrelLat": o.vy_rel_mps,
            "Obj_DynProp": int(o.dyn_prop), "Obj_RCS": o.rcs_dbsm}, sensor_id))
    if quality:
        for o in objects:
            frames.append(encode_frame(QUALITY_ID, {
                "Obj_ID": o.obj_id, "Obj_DistLong_rms": rms_index(o.dist_rms_m[0]),
                "Obj_DistLat_rms": rms_index(o.dist_rms_m[1]),
                "Obj_VrelLong_rms": rms_index(o.vel_rms_mps[0]),
                "Obj_VrelLat_rms": rms_index(o.vel_rms_mps[1]),
                "Obj_ArelLong_rms": 30, "Obj_ArelLat_rms": 30, "Obj_Orientation_rms": 30,
                "Obj_MeasState": int(MeasState.MEASURED),
                "Obj_ProbOfExist": o.prob_of_exist_raw}, sensor_id))
    if extended:
        for o in objects:
            frames.append(encode_frame(EXTENDED_ID, {
                "Obj_ID": o.obj_id, "Obj_ArelLong": 0.0, "Obj_ArelLat": 0.0,
                "Obj_Class": int(o.obj_class), "Obj_OrientationAngle": 0.0,
                "Obj_Length": o.length_m, "Obj_Width": o.width_m}, sensor_id))
    return frames

"""Merge the OBU's sections into one V2X object list in the shared global frame (ROS-free).

Radar objects arrive in the radar frame and are moved to the global frame with the rigid
transform ``T_global_radar`` at the cycle's stamp (the caller looks it up in tf); camera objects
arrive already in the global frame. A camera object within ``gate_m`` of a radar object (and of
a compatible class) is fused into it: the radar's position and velocity (more precise in range,
and ego-compensated) with the camera's class (radars classify poorly), ``source_sensors`` =
RADAR | CAMERA.

Lidar tracks (the occupancy prediction nodelet's ``tracked_objects``) arrive in the grid frame
and are moved to the global frame with ``T_global_grid`` (:func:`lidar_to_v2x`). A track within
``gate_m`` of a radar or camera object (after the camera-radar fusion) is fused into that object
(:func:`fuse_lidar`): it is sent once, with ``source_sensors`` OR-ed.

Object ids in the list: radar objects keep their Obj_ID (0..255, stable while the radar tracks);
camera-only objects get ids from ``CAMERA_ID_BASE`` up, kept across frames by nearest-neighbour
association (:class:`CameraIdAssigner`), because the CPM pedestrian rule needs stable ids;
lidar-only objects are ``LIDAR_ID_BASE`` + the track id (stable and never reused by the tracker).
A fused object keeps the radar's (or camera's) id.
Objects keep their own measurement time (CPM measurementDeltaTime): nothing is predicted.
"""

import dataclasses
import itertools
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from v2x_perception.obu.ars408 import ObjClass
from v2x_perception.obu.geodesy import RigidTransform, rotate_covariance
from v2x_perception.v2x.objects import EgoState, ObjectClass, ObjectList, Sensor, V2XObject

CAMERA_ID_BASE = 1000
#: Lidar-only objects: ``LIDAR_ID_BASE + track_id % LIDAR_ID_SPAN`` (above the camera ids'
#: ``CAMERA_ID_BASE .. CAMERA_ID_BASE + 100000`` range, within V2XObject's uint32 object_id).
LIDAR_ID_BASE = 1000000
LIDAR_ID_SPAN = 2 ** 32 - LIDAR_ID_BASE
#: Existence confidence of a coasting lidar track (confirmed, but not seen in this update); the
#: tracker gives no probability, so a fixed, modest value like the radar's class confidence.
COASTING_EXISTENCE = 0.5
#: Velocity variance [(m/s)^2] of an object whose velocity is unknown (e.g. camera-only), and per
#: axis of a radar object whose velocity rms is invalid or unknown.
UNKNOWN_VELOCITY_VAR = 100.0
#: Position variance [m^2] per axis of a radar object whose position rms is invalid (raw 31) or
#: unknown (no 0x60C frame): 20 m std, twice the largest valid rms (10 m), so such an object is
#: kept but never trusted, and a covariance trace >= this value marks it (rotation-invariant: the
#: largest valid trace is 2 * 10^2 = 200 m^2). A matched camera object's position replaces it.
UNKNOWN_POSITION_VAR = 400.0
#: Existence confidence of a radar object whose Obj_ProbOfExist is "invalid" (raw 0): nothing
#: above the lowest class (< 25 %, 0.0), so any ``~min_existence`` > 0 drops it.
INVALID_EXISTENCE = 0.0

#: ARS408 Obj_Class -> V2X class.
RADAR_CLASS_TO_V2X = {ObjClass.POINT: ObjectClass.UNKNOWN, ObjClass.CAR: ObjectClass.VEHICLE,
                      ObjClass.TRUCK: ObjectClass.VEHICLE,
                      ObjClass.PEDESTRIAN: ObjectClass.PEDESTRIAN,
                      ObjClass.MOTORCYCLE: ObjectClass.VEHICLE,
                      ObjClass.BICYCLE: ObjectClass.BICYCLE, ObjClass.WIDE: ObjectClass.UNKNOWN,
                      ObjClass.RESERVED: ObjectClass.UNKNOWN}


@dataclasses.dataclass
class RadarDetection:
    """A radar object in the radar frame, as the radar node publishes it.

    :param position: (x, y, z) [m] in the radar frame.
    :param position_cov: 2x2 [m^2], radar axes (x = DistLong).
    :param ground_velocity: (vx, vy) [m/s] over ground in radar axes, None if not compensated.
    :param velocity_cov: 2x2 [(m/s)^2], radar axes.
    :param existence: probability of existence [0, 1]; NaN = the radar says invalid.
    :param yaw: orientation [rad] in the radar frame.

    NaN on a covariance axis (its row and column) = that rms is invalid or unknown.
    """

    obj_id: int
    stamp_s: float
    position: Tuple[float, float, float]
    position_cov: np.ndarray
    ground_velocity: Optional[Tuple[float, float]]
    velocity_cov: np.ndarray
    radar_class: ObjClass = ObjClass.POINT
    existence: float = 1.0
    yaw: float = 0.0
    dimensions: Tuple[float, float, float] = (0.0, 0.0, 0.0)


def _known_cov(cov, unknown_var: float) -> np.ndarray:
    """2x2 covariance with each NaN axis (diagonal NaN) replaced by ``unknown_var``, uncorrelated."""
    c = np.array(cov, dtype=float).reshape(2, 2)
    for k in (0, 1):
        if not math.isfinite(c[k, k]):
            c[k, :], c[:, k] = 0.0, 0.0
            c[k, k] = unknown_var
    c[~np.isfinite(c)] = 0.0
    return c


def radar_position_unknown(obj: V2XObject) -> bool:
    """The object's position covariance carries an invalid/unknown radar rms
    (:data:`UNKNOWN_POSITION_VAR`)."""
    return float(np.trace(obj.position_cov)) >= UNKNOWN_POSITION_VAR


def radar_to_v2x(det: RadarDetection, t_global_radar: RigidTransform) -> V2XObject:
    """One radar detection moved into the global frame.

    Invalid is down-weighted, never made believable: an unknown position rms axis gets
    :data:`UNKNOWN_POSITION_VAR`, an unknown velocity rms axis :data:`UNKNOWN_VELOCITY_VAR`, an
    invalid existence :data:`INVALID_EXISTENCE`.
    """
    p = t_global_radar.apply(np.asarray(det.position, dtype=float))
    rot2 = t_global_radar.rotation[:2, :2]
    if det.ground_velocity is not None:
        vel = t_global_radar.rotate([det.ground_velocity[0], det.ground_velocity[1], 0.0])[:2]
        vel_cov = rotate_covariance(rot2, _known_cov(det.velocity_cov, UNKNOWN_VELOCITY_VAR))
    else:
        vel, vel_cov = np.zeros(2), np.eye(2) * UNKNOWN_VELOCITY_VAR
    cls = RADAR_CLASS_TO_V2X.get(ObjClass(det.radar_class), ObjectClass.UNKNOWN)
    return V2XObject(
        object_id=int(det.obj_id), stamp_s=det.stamp_s, classification=cls,
        # The ARS408 gives no class confidence: a fixed, modest one when it names a class.
        classification_confidence=0.5 if cls != ObjectClass.UNKNOWN else 0.0,
        position=p[:2], z=float(p[2]),
        position_cov=rotate_covariance(rot2, _known_cov(det.position_cov, UNKNOWN_POSITION_VAR)),
        velocity=vel, velocity_cov=vel_cov,
        yaw=math.remainder(det.yaw + t_global_radar.yaw, math.tau),
        dimensions=tuple(float(d) for d in det.dimensions), source_sensors=Sensor.RADAR,
        existence_confidence=(float(min(max(det.existence, 0.0), 1.0))
                              if math.isfinite(det.existence) else INVALID_EXISTENCE))


class CameraIdAssigner:
    """Stable ids for camera-only objects: nearest previous object within ``gate_m``, same class."""

    def __init__(self, gate_m: float = 1.5, base: int = CAMERA_ID_BASE, span: int = 100000):
        self.gate_m = gate_m
        self._previous: List[V2XObject] = []
        self._ids = itertools.cycle(range(base, base + span))

    def assign(self, objects: Sequence[V2XObject]) -> List[V2XObject]:
        free = list(self._previous)
        out = []
        for obj in objects:
            best, best_d = None, self.gate_m
            for prev in free:
                d = float(np.linalg.norm(prev.position - obj.position))
                if prev.classification == obj.classification and d <= best_d:
                    best, best_d = prev, d
            o = dataclasses.replace(obj, source_ids=list(obj.source_ids))
            if best is not None:
                free.remove(best)
                o.object_id = best.object_id
            else:
                o.object_id = next(self._ids)
            out.append(o)
        self._previous = out
        return out


def _compatible(a: ObjectClass, b: ObjectClass) -> bool:
    return a == ObjectClass.UNKNOWN or b == ObjectClass.UNKNOWN or a == b


def _greedy_matches(a: Sequence[V2XObject], b: Sequence[V2XObject], gate_m: float,
                    compatible=lambda x, y: True) -> Dict[int, int]:
    """{index in a: index in b}: nearest pairs first, each object used once, within ``gate_m``."""
    pairs = sorted((float(np.linalg.norm(x.position - y.position)), i, j)
                   for i, x in enumerate(a) for j, y in enumerate(b) if compatible(x, y))
    used_b, matches = set(), {}
    for d, i, j in pairs:
        if d > gate_m:
            break
        if i in matches or j in used_b:
            continue
        used_b.add(j)
        matches[i] = j
    return matches


def fuse(radar: Sequence[V2XObject], camera: Sequence[V2XObject],
         gate_m: float = 1.5) -> List[V2XObject]:
    """Greedy nearest-neighbour fusion of camera objects into radar objects (global frame).

    A radar object whose position rms is invalid/unknown (:func:`radar_position_unknown`) takes
    the matched camera object's position, covariance and measurement time."""
    matches = _greedy_matches(radar, camera, gate_m,
                              lambda r, c: _compatible(r.classification, c.classification))
    used_c = set(matches.values())
    out = []
    for i, r in enumerate(radar):
        o = dataclasses.replace(r, source_ids=list(r.source_ids))
        if i in matches:
            c = camera[matches[i]]
            if c.classification != ObjectClass.UNKNOWN:
                o.classification = c.classification
                o.classification_confidence = max(c.classification_confidence,
                                                  r.classification_confidence
                                                  if r.classification == c.classification else 0)
            o.source_sensors = Sensor(int(r.source_sensors) | int(c.source_sensors))
            o.existence_confidence = max(r.existence_confidence, c.existence_confidence)
            if radar_position_unknown(r) and np.trace(c.position_cov) < np.trace(r.position_cov):
                o.stamp_s, o.position, o.position_cov = (c.stamp_s, c.position.copy(),
                                                         c.position_cov.copy())
            if all(v == 0 for v in o.dimensions[2:]) and c.dimensions[2] > 0:
                o.dimensions = (o.dimensions[0], o.dimensions[1], c.dimensions[2])
        out.append(o)
    out.extend(dataclasses.replace(c, source_ids=list(c.source_ids))
               for j, c in enumerate(camera) if j not in used_c)
    return out


@dataclasses.dataclass
class LidarTrack:
    """A lidar track (``TrackedObject``) in the grid frame of its ``TrackedObjectArray``.

    :param position: (x, y) [m] in the grid frame (the grid plane, z = 0).
    :param position_cov: 2x2 [m^2], grid axes.
    :param velocity: (vx, vy) over ground [m/s] in the grid frame.
    :param velocity_cov: 2x2 [(m/s)^2], grid axes.
    :param moving: the tracker's ``moving`` flag (the heading of the velocity means something).
    :param footprint: (N, 2) centres [m] of the last associated detection's cells, grid frame.
    :param coasting: confirmed but not associated in this update (position predicted).
    """

    track_id: int
    stamp_s: float
    position: Tuple[float, float]
    position_cov: np.ndarray
    velocity: Tuple[float, float]
    velocity_cov: np.ndarray
    moving: bool = False
    footprint: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    coasting: bool = False


def lidar_track_problem(track: LidarTrack) -> Optional[str]:
    """Why ``track`` cannot be sent (non-finite state or covariance, negative variance), or None."""
    for name in ("position", "velocity", "position_cov", "velocity_cov"):
        v = np.asarray(getattr(track, name), dtype=float)
        if v.size != (2 if name in ("position", "velocity") else 4):
            return "%s has %d values" % (name, v.size)
        if not np.all(np.isfinite(v)):
            return "non-finite %s %s" % (name, v.ravel().tolist())
        if name.endswith("_cov") and (v.reshape(2, 2)[0, 0] < 0 or v.reshape(2, 2)[1, 1] < 0):
            return "negative variance in %s %s" % (name, v.ravel().tolist())
    return None


def _cell_pitch(cells: np.ndarray) -> Optional[float]:
    """The grid's cell size [m] seen in a footprint: the smallest step between distinct cell
    centre coordinates along a grid axis. Exact for a connected (4- or 8-) cluster of >= 2 cells,
    which the nodelet's connected components are; None for a single cell."""
    steps = [np.diff(np.unique(np.round(cells[:, k], 6))) for k in (0, 1)]
    steps = np.concatenate(steps)
    steps = steps[steps > 1e-6]
    return float(steps.min()) if steps.size else None


def footprint_dimensions(cells, axis_grid) -> Tuple[float, float]:
    """(length along ``axis_grid``, width across it) [m] of the union of a footprint's cells.

    ``cells``: (N, 2) cell centres in the grid frame; ``axis_grid``: unit 2-vector (grid frame).
    This is what the lidar saw of the object (often one side only): a lower bound of its size.
    (0, 0) = unknown when the cell size cannot be told (fewer than two cells).
    """
    cells = np.asarray(cells, dtype=float).reshape(-1, 2)
    cells = cells[np.all(np.isfinite(cells), axis=1)]
    pitch = _cell_pitch(cells) if len(cells) >= 2 else None
    if pitch is None:
        return 0.0, 0.0
    u = np.asarray(axis_grid, dtype=float).reshape(2)
    out = []
    for a in (u, np.array([-u[1], u[0]])):
        proj = cells @ a
        # A cell square projects onto the axis a as an interval of pitch * (|a_x| + |a_y|).
        out.append(float(np.ptp(proj) + pitch * (abs(a[0]) + abs(a[1]))))
    return out[0], out[1]


def lidar_to_v2x(track: LidarTrack, t_global_grid: RigidTransform,
                 centroid_bias_std_m: float = 0.0) -> V2XObject:
    """One lidar track moved into the global frame (call :func:`lidar_track_problem` first).

    Yaw: the direction of motion when the tracker calls the track moving, else 0 (the global x
    axis; unknown). Dimensions: the footprint's extent along and across that yaw, height 0
    (unknown: the grid is planar). Class unknown: tracks carry none. ``centroid_bias_std_m``
    [m] is added per axis to the position covariance: a lidar sees an object's near side, so the
    track's centre sits toward this sensor (for a 0.25 m pedestrian by ~0.16 m), which the
    tracker's covariance does not hold; another vehicle sees the other side, and without it the
    RSU would not fuse the two.
    """
    rot3 = t_global_grid.rotation
    rot2 = rot3[:2, :2]
    p = t_global_grid.apply([track.position[0], track.position[1], 0.0])
    vel = t_global_grid.rotate([track.velocity[0], track.velocity[1], 0.0])[:2]
    yaw = math.atan2(vel[1], vel[0]) if track.moving and np.any(vel != 0) else 0.0
    axis_grid = (rot3.T @ np.array([math.cos(yaw), math.sin(yaw), 0.0]))[:2]
    norm = float(np.linalg.norm(axis_grid))
    length, width = (footprint_dimensions(track.footprint, axis_grid / norm) if norm > 1e-9
                     else (0.0, 0.0))
    return V2XObject(
        object_id=LIDAR_ID_BASE + int(track.track_id) % LIDAR_ID_SPAN, stamp_s=track.stamp_s,
        classification=ObjectClass.UNKNOWN, classification_confidence=0.0,
        position=p[:2], z=float(p[2]),
        position_cov=rotate_covariance(rot2, track.position_cov) + centroid_bias_std_m ** 2 * np.eye(2),
        velocity=vel, velocity_cov=rotate_covariance(rot2, track.velocity_cov), yaw=yaw,
        dimensions=(length, width, 0.0), source_sensors=Sensor.LIDAR,
        existence_confidence=COASTING_EXISTENCE if track.coasting else 1.0)


def _merge_lidar(obj: V2XObject, lidar: V2XObject) -> V2XObject:
    """``lidar`` fused into ``obj`` (a radar and/or camera object).

    Kinematics: no covariance-weighted average. The two estimates have different measurement
    times (nothing is predicted here) and tracks of one object are correlated (a weighted mean
    that ignores that is overconfident, and the RSU fuses the lists again). So the position
    estimate with the smaller covariance trace is kept whole, with its own measurement time;
    the velocity (and its covariance) likewise from the one with the smaller velocity covariance
    trace (a camera object's velocity is unknown). Id, class, z: ``obj``'s. Size: the lidar
    footprint (with its yaw) only where ``obj`` has none.
    """
    o = dataclasses.replace(obj, source_ids=list(obj.source_ids))
    if np.trace(lidar.position_cov) < np.trace(obj.position_cov):
        o.stamp_s, o.position, o.position_cov = (lidar.stamp_s, lidar.position.copy(),
                                                 lidar.position_cov.copy())
    if np.trace(lidar.velocity_cov) < np.trace(obj.velocity_cov):
        o.velocity, o.velocity_cov = lidar.velocity.copy(), lidar.velocity_cov.copy()
    if obj.dimensions[0] == 0 and obj.dimensions[1] == 0 and lidar.dimensions[0] > 0:
        o.dimensions = (lidar.dimensions[0], lidar.dimensions[1], obj.dimensions[2])
        o.yaw = lidar.yaw
    o.source_sensors = Sensor(int(obj.source_sensors) | int(lidar.source_sensors))
    o.existence_confidence = max(obj.existence_confidence, lidar.existence_confidence)
    return o


def fuse_lidar(objects: Sequence[V2XObject], lidar: Sequence[V2XObject],
               gate_m: float = 1.5) -> List[V2XObject]:
    """Greedy nearest-neighbour fusion of lidar objects into radar/camera objects (global frame);
    unmatched lidar objects are appended. Lidar objects are unclassified: any class matches."""
    matches = _greedy_matches(objects, lidar, gate_m)
    used_l = set(matches.values())
    out = [_merge_lidar(o, lidar[matches[i]]) if i in matches
           else dataclasses.replace(o, source_ids=list(o.source_ids))
           for i, o in enumerate(objects)]
    out.extend(dataclasses.replace(l, source_ids=list(l.source_ids))
               for j, l in enumerate(lidar) if j not in used_l)
    return out


class ObjectListBuilder:
    """Keeps the latest output of each section and builds the list to send.

    :param max_age_s: a section's objects older than this at build time are left out [s].
    :param gate_m: camera-radar and lidar-(radar/camera) fusion gate [m].
    """

    def __init__(self, station_id: int, frame_id: str = "map", max_age_s: float = 0.5,
                 gate_m: float = 1.5):
        self.station_id = int(station_id)
        self.frame_id = frame_id
        self.max_age_s = float(max_age_s)
        self.gate_m = float(gate_m)
        self._sections: Dict[str, Tuple[float, List[V2XObject]]] = {}
        self._camera_ids = CameraIdAssigner(gate_m)

    def update_radar(self, stamp_s: float, objects: Sequence[V2XObject]) -> None:
        self._sections["radar"] = (stamp_s, list(objects))

    def update_camera(self, stamp_s: float, objects: Sequence[V2XObject]) -> None:
        self._sections["camera"] = (stamp_s, self._camera_ids.assign(objects))

    def update_lidar(self, stamp_s: float, objects: Sequence[V2XObject]) -> None:
        """Lidar objects in the global frame (:func:`lidar_to_v2x`), ids already assigned."""
        self._sections["lidar"] = (stamp_s, list(objects))

    def current(self, now_s: float, section: str) -> List[V2XObject]:
        stamp, objs = self._sections.get(section, (None, []))
        if stamp is None or now_s - stamp > self.max_age_s:
            return []
        return objs

    def build(self, now_s: float, ego: EgoState) -> ObjectList:
        objects = fuse(self.current(now_s, "radar"), self.current(now_s, "camera"), self.gate_m)
        objects = fuse_lidar(objects, self.current(now_s, "lidar"), self.gate_m)
        return ObjectList(station_id=self.station_id, stamp_s=now_s, frame_id=self.frame_id,
                          ego=ego, objects=objects)


def pedestrian_ids(olist: ObjectList, vru_max_size_m: float = 0.0) -> List[int]:
    """Ids of the objects the CPM VRU rule covers: pedestrians, and (``vru_max_size_m`` > 0)
    lidar-only objects that may be a person: no larger than that in length and width, or of
    unknown size (0; a track's first footprint may be one cell). A lidar track has no class at
    all, unlike a radar or camera object whose "unknown" is a verdict. Their class stays unknown
    in the list; only the send rate follows (a false "person" costs bandwidth, a missed one up to
    T_GenCamMax of latency)."""
    out = []
    for o in olist.objects:
        if o.classification == ObjectClass.PEDESTRIAN:
            out.append(o.object_id)
        elif (vru_max_size_m > 0.0 and o.classification == ObjectClass.UNKNOWN
              and o.source_sensors == Sensor.LIDAR
              and max(o.dimensions[0], o.dimensions[1]) <= vru_max_size_m):
            out.append(o.object_id)
    return out

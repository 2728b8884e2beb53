"""Merge the OBU's sections into one V2X object list in the shared global frame (ROS-free).

Radar objects arrive in the radar frame and are moved to the global frame with the rigid
transform ``T_global_radar`` at the cycle's stamp (the caller looks it up in tf); camera objects
arrive already in the global frame. A camera object within ``gate_m`` of a radar object (and of
a compatible class) is fused into it: the radar's position and velocity (more precise in range,
and ego-compensated) with the camera's class (radars classify poorly), ``source_sensors`` =
RADAR | CAMERA.

Object ids in the list: radar objects keep their Obj_ID (0..255, stable while the radar tracks);
camera-only objects get ids from ``CAMERA_ID_BASE`` up, kept across frames by nearest-neighbour
association (:class:`CameraIdAssigner`), because the CPM pedestrian rule needs stable ids.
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
#: Velocity variance [(m/s)^2] of an object whose velocity is unknown (e.g. camera-only).
UNKNOWN_VELOCITY_VAR = 100.0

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
    :param yaw: orientation [rad] in the radar frame.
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


def radar_to_v2x(det: RadarDetection, t_global_radar: RigidTransform) -> V2XObject:
    """One radar detection moved into the global frame."""
    p = t_global_radar.apply(np.asarray(det.position, dtype=float))
    rot2 = t_global_radar.rotation[:2, :2]
    if det.ground_velocity is not None:
        vel = t_global_radar.rotate([det.ground_velocity[0], det.ground_velocity[1], 0.0])[:2]
        vel_cov = rotate_covariance(rot2, det.velocity_cov)
    else:
        vel, vel_cov = np.zeros(2), np.eye(2) * UNKNOWN_VELOCITY_VAR
    cls = RADAR_CLASS_TO_V2X.get(ObjClass(det.radar_class), ObjectClass.UNKNOWN)
    return V2XObject(
        object_id=int(det.obj_id), stamp_s=det.stamp_s, classification=cls,
        # The ARS408 gives no class confidence: a fixed, modest one when it names a class.
        classification_confidence=0.5 if cls != ObjectClass.UNKNOWN else 0.0,
        position=p[:2], position_cov=rotate_covariance(rot2, det.position_cov), z=float(p[2]),
        velocity=vel, velocity_cov=vel_cov,
        yaw=math.remainder(det.yaw + t_global_radar.yaw, math.tau),
        dimensions=tuple(float(d) for d in det.dimensions), source_sensors=Sensor.RADAR,
        existence_confidence=float(min(max(det.existence, 0.0), 1.0)))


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


def fuse(radar: Sequence[V2XObject], camera: Sequence[V2XObject],
         gate_m: float = 1.5) -> List[V2XObject]:
    """Greedy nearest-neighbour fusion of camera objects into radar objects (global frame)."""
    pairs = sorted(((float(np.linalg.norm(r.position - c.position)), i, j)
                    for i, r in enumerate(radar) for j, c in enumerate(camera)
                    if _compatible(r.classification, c.classification)), key=lambda p: p[0])
    used_r, used_c, matches = set(), set(), {}
    for d, i, j in pairs:
        if d > gate_m:
            break
        if i in used_r or j in used_c:
            continue
        used_r.add(i)
        used_c.add(j)
        matches[i] = j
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
            if all(v == 0 for v in o.dimensions[2:]) and c.dimensions[2] > 0:
                o.dimensions = (o.dimensions[0], o.dimensions[1], c.dimensions[2])
        out.append(o)
    out.extend(dataclasses.replace(c, source_ids=list(c.source_ids))
               for j, c in enumerate(camera) if j not in used_c)
    return out


class ObjectListBuilder:
    """Keeps the latest output of each section and builds the list to send.

    :param max_age_s: a section's objects older than this at build time are left out [s].
    :param gate_m: camera-radar fusion gate [m].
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

    def current(self, now_s: float, section: str) -> List[V2XObject]:
        stamp, objs = self._sections.get(section, (None, []))
        if stamp is None or now_s - stamp > self.max_age_s:
            return []
        return objs

    def build(self, now_s: float, ego: EgoState) -> ObjectList:
        objects = fuse(self.current(now_s, "radar"), self.current(now_s, "camera"), self.gate_m)
        return ObjectList(station_id=self.station_id, stamp_s=now_s, frame_id=self.frame_id,
                          ego=ego, objects=objects)


def pedestrian_ids(olist: ObjectList) -> List[int]:
    return [o.object_id for o in olist.objects if o.classification == ObjectClass.PEDESTRIAN]

"""Struct-of-arrays object batches: the representation the vectorised RSU core works on.

Converting between :class:`~v2x_perception.v2x.objects.V2XObject` lists and batches happens at
the edges (one list per received message); fusion and filtering then run in numpy on all
objects of all stations at once, which is what lets one RSU keep up with 100 vehicles.
"""

import dataclasses
from typing import List, Optional, Sequence

import numpy as np

from v2x_perception.v2x.objects import ObjectClass, Sensor, V2XObject

#: ``object_id`` under which a station's own ego state enters fusion (uint32 max).
EGO_OBJECT_ID = 0xFFFFFFFF


def source_key(station, object_id):
    """One int64 per (station, object): station in the high 32 bits (vectorised)."""
    return (np.asarray(station, dtype=np.int64) << 32) | np.asarray(object_id, dtype=np.int64)


def argsort_pairs(major: np.ndarray, minor: np.ndarray) -> np.ndarray:
    """``np.lexsort((minor, major))``: rows ordered by (major, minor), stably. Two linear-time
    radix passes when both are non-negative and fit 16 bits (a stable sort is unique, so the
    permutation is the same)."""
    if len(major) and major.max() < 2 ** 16 and minor.max() < 2 ** 16 and \
            major.min() >= 0 and minor.min() >= 0:
        o = np.argsort(minor.astype(np.uint16), kind='stable')
        return o[np.argsort(major.astype(np.uint16)[o], kind='stable')]
    return np.lexsort((minor, major))


def source_id_string(station: int, object_id: int) -> str:
    """``"station_id:object_id"`` as in ``V2XObject.source_ids`` (ego: ``"station_id:ego"``)."""
    return '%d:%s' % (station, 'ego' if object_id == EGO_OBJECT_ID else object_id)


@dataclasses.dataclass
class ObjectBatch:
    """N objects as parallel arrays (positions and velocities 2D, in one frame)."""

    station: np.ndarray  # (N,) int64, reporting station
    object_id: np.ndarray  # (N,) int64, the station's object id
    stamp: np.ndarray  # (N,) measurement time [s]
    cls: np.ndarray  # (N,) int64, ObjectClass
    cls_conf: np.ndarray  # (N,)
    pos: np.ndarray  # (N, 2) [m]
    pos_cov: np.ndarray  # (N, 2, 2) [m^2]
    vel: np.ndarray  # (N, 2) [m/s]
    vel_cov: np.ndarray  # (N, 2, 2) [(m/s)^2]
    yaw: np.ndarray  # (N,) [rad]
    z: np.ndarray  # (N,) [m]
    dims: np.ndarray  # (N, 3) [m]
    sensors: np.ndarray  # (N,) int64, Sensor bits
    existence: np.ndarray  # (N,)
    #: Fused output only: the source ids of each object (list of "station:object" strings).
    source_ids: Optional[List[List[str]]] = None

    def __len__(self) -> int:
        return int(self.pos.shape[0])

    @classmethod
    def empty(cls) -> 'ObjectBatch':
        return cls.from_objects([], 0)

    @classmethod
    def from_objects(cls, objects: Sequence[V2XObject], station_id: int) -> 'ObjectBatch':
        n = len(objects)
        return cls(
            station=np.full(n, station_id, dtype=np.int64),
            object_id=np.array([o.object_id for o in objects], dtype=np.int64).reshape(n),
            stamp=np.array([o.stamp_s for o in objects], dtype=float).reshape(n),
            cls=np.array([int(o.classification) for o in objects], dtype=np.int64).reshape(n),
            cls_conf=np.array([o.classification_confidence for o in objects],
                              dtype=float).reshape(n),
            pos=np.array([o.position for o in objects], dtype=float).reshape(n, 2),
            pos_cov=np.array([o.position_cov for o in objects], dtype=float).reshape(n, 2, 2),
            vel=np.array([o.velocity for o in objects], dtype=float).reshape(n, 2),
            vel_cov=np.array([o.velocity_cov for o in objects], dtype=float).reshape(n, 2, 2),
            yaw=np.array([o.yaw for o in objects], dtype=float).reshape(n),
            z=np.array([o.z for o in objects], dtype=float).reshape(n),
            dims=np.array([o.dimensions for o in objects], dtype=float).reshape(n, 3),
            sensors=np.array([int(o.source_sensors) for o in objects], dtype=np.int64).reshape(n),
            existence=np.array([o.existence_confidence for o in objects], dtype=float).reshape(n),
            source_ids=[list(o.source_ids) for o in objects] if any(
                o.source_ids for o in objects) else None,
        )

    def to_objects(self) -> List[V2XObject]:
        out = []
        for i in range(len(self)):
            out.append(V2XObject(
                object_id=int(self.object_id[i]), stamp_s=float(self.stamp[i]),
                classification=ObjectClass(int(self.cls[i])),
                classification_confidence=float(self.cls_conf[i]),
                position=self.pos[i].copy(), position_cov=self.pos_cov[i].copy(),
                z=float(self.z[i]), velocity=self.vel[i].copy(),
                velocity_cov=self.vel_cov[i].copy(), yaw=float(self.yaw[i]),
                dimensions=tuple(float(v) for v in self.dims[i]),
                source_sensors=Sensor(int(self.sensors[i])),
                existence_confidence=float(self.existence[i]),
                source_ids=list(self.source_ids[i]) if self.source_ids is not None else []))
        return out

    def take(self, index) -> 'ObjectBatch':
        """The objects at ``index`` (integer array or boolean mask)."""
        index = np.asarray(index)
        if index.dtype == bool:
            index = np.flatnonzero(index)
        # np.take along axis 0: several times faster than fancy indexing for (N, 2, 2) arrays.
        fields = {f.name: np.take(getattr(self, f.name), index, axis=0)
                  for f in dataclasses.fields(self) if f.name != 'source_ids'}
        ids = [self.source_ids[i] for i in index] if self.source_ids is not None else None
        return ObjectBatch(source_ids=ids, **fields)

    @staticmethod
    def concat(batches: Sequence['ObjectBatch']) -> 'ObjectBatch':
        batches = [b for b in batches if len(b)]
        if not batches:
            return ObjectBatch.empty()
        fields = {f.name: np.concatenate([getattr(b, f.name) for b in batches])
                  for f in dataclasses.fields(ObjectBatch) if f.name != 'source_ids'}
        ids = None
        if any(b.source_ids is not None for b in batches):
            ids = [s for b in batches for s in (b.source_ids or [[] for _ in range(len(b))])]
        return ObjectBatch(source_ids=ids, **fields)

    def predicted(self, stamp_s: float) -> 'ObjectBatch':
        """Constant-velocity prediction to ``stamp_s`` (same model as ``V2XObject.predicted``)."""
        dt = stamp_s - self.stamp
        out = dataclasses.replace(self)
        out.stamp = np.full(len(self), stamp_s)
        out.pos = self.pos + self.vel * dt[:, None]
        out.pos_cov = self.pos_cov + self.vel_cov * (dt * dt)[:, None, None]
        return out

    def keys(self) -> np.ndarray:
        return source_key(self.station, self.object_id)

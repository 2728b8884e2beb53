"""What the RSU keeps of each station: the latest list and ego state, expired when silent
(:class:`StationStore`), and the stations' ego states as objects."""

import dataclasses
from typing import Dict, List, Optional, Tuple

import numpy as np

from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.objects import EgoState, ObjectClass, Sensor


def ego_batch(station_id: int, ego: EgoState, stamp_s: float,
              velocity_var: float = 0.25) -> ObjectBatch:
    """A station's own ego state as one VEHICLE object (object id :data:`EGO_OBJECT_ID`), so
    that other vehicles' detections of it fuse with its self-report."""
    return ObjectBatch(
        station=np.array([station_id], dtype=np.int64),
        object_id=np.array([EGO_OBJECT_ID], dtype=np.int64), stamp=np.array([stamp_s]),
        cls=np.array([int(ObjectClass.VEHICLE)], dtype=np.int64), cls_conf=np.array([1.0]),
        pos=ego.position.reshape(1, 2).copy(), pos_cov=ego.position_cov.reshape(1, 2, 2).copy(),
        vel=ego.velocity.reshape(1, 2).copy(), vel_cov=np.eye(2)[None] * velocity_var,
        yaw=np.array([ego.yaw]), z=np.zeros(1), dims=np.array([[4.5, 1.8, 1.5]]),
        sensors=np.array([int(Sensor.V2X)], dtype=np.int64), existence=np.array([1.0]))


@dataclasses.dataclass
class StationEntry:
    """The latest list of one station as the RSU keeps it."""

    station_id: int
    stamp_s: float  # the list's reference time (sender clock)
    received_s: float  # RSU clock when it arrived (used for expiry)
    ego: EgoState
    objects: ObjectBatch
    address: Optional[Tuple[str, int]] = None
    #: Link sequence of the datagram that set ``address`` (-1: none).
    address_sequence: int = -1


class StationStore:
    """Latest object list per station; a station silent for ``expiry_s`` is dropped with its
    objects. Lists older than the one held (reordered datagrams) are ignored.

    :param expiry_s: silence after which a station's objects expire [s] (RSU clock).
    """

    def __init__(self, expiry_s: float = 1.0):
        self.expiry_s = expiry_s
        self.entries: Dict[int, StationEntry] = {}
        self.expired = 0
        self.out_of_order = 0
        self.address_kept = 0  # a list from another address with an older sequence: address kept
        self._cache = None  # (include_ego, entries, batch) of the last all_objects()

    def update(self, station_id: int, stamp_s: float, ego: EgoState, objects: ObjectBatch,
               received_s: float, address=None, sequence: int = -1) -> bool:
        """Store a list; False if it is older than the one held.

        The station's reply address moves only with a datagram of a newer link ``sequence`` than
        the one that set it: an older datagram (an uplink whose original was lost, captured and
        re-sent from elsewhere) passes the replay window, but must not redirect the station's
        advisories."""
        old = self.entries.get(station_id)
        if old is not None and stamp_s < old.stamp_s:
            self.out_of_order += 1
            return False
        addr, addr_seq = (old.address, old.address_sequence) if old else (None, -1)
        if address is not None and (addr is None or sequence > addr_seq):
            addr, addr_seq = address, sequence
        elif address is not None and address != addr:
            self.address_kept += 1
        self.entries[station_id] = StationEntry(station_id, stamp_s, received_s, ego, objects,
                                                addr, addr_seq)
        return True

    def expire(self, now_s: float) -> List[int]:
        """Drop silent stations; returns their ids."""
        gone = [s for s, e in self.entries.items() if now_s - e.received_s > self.expiry_s]
        for s in gone:
            del self.entries[s]
        self.expired += len(gone)
        return gone

    def all_objects(self, include_ego: bool = True) -> ObjectBatch:
        """Every stored object (and optionally each station's ego state), sorted by station.

        Same rows as concatenating, per station, its objects then :func:`ego_batch`; the ego
        rows are built for all stations at once, and the result is reused while no station's
        list changed (treat it as read-only)."""
        sids = sorted(self.entries)
        entries = [self.entries[sid] for sid in sids]
        cached = self._cache
        if cached is not None and cached[0] == include_ego and len(cached[1]) == len(entries) \
                and all(a is b for a, b in zip(cached[1], entries)):
            return cached[2]
        parts = [e.objects for e in entries]
        if include_ego and entries:
            egos = ego_batches(sids, [e.ego for e in entries], [e.stamp_s for e in entries])
            fields = [f.name for f in dataclasses.fields(ObjectBatch) if f.name != 'source_ids']
            full = [len(b) > 0 for b in parts]
            out = {}
            for f in fields:
                col = getattr(egos, f)
                pieces = []
                for k, b in enumerate(parts):
                    if full[k]:
                        pieces.append(getattr(b, f))
                    pieces.append(col[k:k + 1])
                out[f] = np.concatenate(pieces)
            ids = None
            if any(f and b.source_ids is not None for f, b in zip(full, parts)):
                ids = []
                for f, b in zip(full, parts):
                    if f:
                        ids.extend(b.source_ids or [[] for _ in range(len(b))])
                    ids.append([])
            result = ObjectBatch(source_ids=ids, **out)
        else:
            result = ObjectBatch.concat(parts)
        self._cache = (include_ego, entries, result)
        return result


def ego_batches(station_ids, egos, stamps, velocity_var: float = 0.25) -> ObjectBatch:
    """:func:`ego_batch` of many stations as one batch (row k: ``station_ids[k]``)."""
    n = len(station_ids)
    return ObjectBatch(
        station=np.array(station_ids, dtype=np.int64).reshape(n),
        object_id=np.full(n, EGO_OBJECT_ID, dtype=np.int64),
        stamp=np.array(stamps, dtype=float).reshape(n),
        cls=np.full(n, int(ObjectClass.VEHICLE), dtype=np.int64), cls_conf=np.ones(n),
        pos=np.array([e.position for e in egos], dtype=float).reshape(n, 2),
        pos_cov=np.array([e.position_cov for e in egos], dtype=float).reshape(n, 2, 2),
        vel=np.array([e.velocity for e in egos], dtype=float).reshape(n, 2),
        vel_cov=np.repeat(np.eye(2)[None] * velocity_var, n, axis=0),
        yaw=np.array([e.yaw for e in egos], dtype=float).reshape(n), z=np.zeros(n),
        dims=np.repeat(np.array([[4.5, 1.8, 1.5]]), n, axis=0),
        sensors=np.full(n, int(Sensor.V2X), dtype=np.int64), existence=np.ones(n))

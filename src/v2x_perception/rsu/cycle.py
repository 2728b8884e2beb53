"""One RSU cycle without ROS (the node's ``_run_cycle`` calls it; unit tests drive it directly):
fuse the stations' lists, step the signal, and plan what each vehicle gets: the fused objects in
its range (the paper's polar filter) in its local frame, without the object that is the vehicle
itself, and an advisory. The node turns the plan into messages and datagrams."""

import dataclasses
from typing import Callable, List, Sequence, Tuple

import numpy as np

from v2x_perception.link import compact_codec
from v2x_perception.rsu.fusion import FusedObjects, Fuser, StationEntry
from v2x_perception.rsu.polar_filter import RangeModel, localise_flat, select_flat
from v2x_perception.rsu.recommender import Recommender
from v2x_perception.rsu.traffic_optimizer import TrafficOptimizer
from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch


@dataclasses.dataclass
class CyclePlan:
    """What one cycle sends: vehicle ``k`` (``entries[k]``) gets the rows
    ``offsets[k]:offsets[k + 1]`` of ``local`` / ``records`` (its objects in its frame) and
    ``advice[k]``; ``vehicles[k]`` is its pose at the fusion stamp ``(position, yaw, range)``."""

    entries: List[StationEntry]
    vehicles: List[Tuple[np.ndarray, float, RangeModel]]
    offsets: np.ndarray
    local: ObjectBatch
    sources: compact_codec.Sources
    records: np.ndarray
    advice: list


class RsuCycle:
    """The fusion, signal, filter and recommender of one RSU, cycle after cycle.

    :param range_of: a station id's detection range (:class:`RangeModel`).
    :param include_ego: each station's ego state takes part in the fusion as a VEHICLE.
    :param exclude_self: a vehicle's list leaves out the fused object that is the vehicle.
    :param expiry_s: bound of the time a vehicle's pose is predicted forward [s].
    """

    def __init__(self, fuser: Fuser, optimizer: TrafficOptimizer, recommender: Recommender,
                 range_of: Callable[[int], RangeModel], include_ego: bool = True, exclude_self: bool = True,
                 expiry_s: float = 1.0):
        self.fuser, self.optimizer, self.recommender = fuser, optimizer, recommender
        self.range_of = range_of
        self.include_ego, self.exclude_self, self.expiry_s = include_ego, exclude_self, expiry_s

    def fuse(self, objects: ObjectBatch, t: float) -> FusedObjects:
        return self.fuser.fuse(objects, t)

    def plan(self, t: float, entries: Sequence[StationEntry], fused: FusedObjects, signal) -> CyclePlan:
        """Each vehicle's list and advisory at fusion stamp ``t`` (``signal``: the optimizer's
        state for ``t``)."""
        entries = list(entries)
        # Vehicle poses predicted to the fusion stamp: the local frame of the sent lists.
        vehicles = []
        for e in entries:
            dt = min(max(t - e.stamp_s, 0.0), self.expiry_s)
            vehicles.append((e.ego.position + e.ego.velocity * dt, e.ego.yaw, self.range_of(e.station_id)))
        idx, offsets = select_flat(fused.batch.pos, vehicles)
        if self.exclude_self and self.include_ego and len(idx):
            # Drop the fused object that is the vehicle itself from the vehicle's own list.
            own = fused.fused_with_source(EGO_OBJECT_ID)  # one fused object per station
            own_k = np.array([own[e.station_id][0] if e.station_id in own else -1
                              for e in entries], dtype=np.int64)
            owner = np.repeat(np.arange(len(entries)), np.diff(offsets))
            keep = idx != own_k[owner]
            idx, owner = idx[keep], owner[keep]
            offsets = np.r_[0, np.cumsum(np.bincount(owner, minlength=len(entries)))]
        local = localise_flat(fused.batch, idx, offsets, vehicles)
        # The downlink lists (compact_codec): the records of all vehicles in one array.
        sources = compact_codec.Sources.from_groups(fused.station, fused.object_id, fused.order,
                                                    fused.starts).take(idx)
        records = compact_codec.object_records(local, sources.count)
        advice = self.recommender.advise_many([v[0] for v in vehicles], [e.ego.yaw for e in entries],
                                              [e.ego.speed_mps for e in entries], signal, fused.batch)
        return CyclePlan(entries, vehicles, offsets, local, sources, records, advice)

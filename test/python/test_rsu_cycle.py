"""One RSU cycle without ROS (v2x_perception.rsu.cycle): two vehicles see one pedestrian; the
pedestrian is fused once, each vehicle gets it in its own frame, the other vehicle but not itself,
and nothing beyond its range."""
import math

import numpy as np

from v2x_perception.rsu.cycle import RsuCycle
from v2x_perception.rsu.fusion import Fuser, FusionConfig, StationStore
from v2x_perception.rsu.polar_filter import RangeModel
from v2x_perception.rsu.recommender import Recommender, RecommenderConfig
from v2x_perception.rsu.traffic_optimizer import SignalConfig, TrafficOptimizer
from v2x_perception.v2x.batch import EGO_OBJECT_ID, ObjectBatch
from v2x_perception.v2x.objects import EgoState, ObjectClass, V2XObject

PED = ObjectClass.PEDESTRIAN


def ped(oid, xy, stamp=10.0):
    return V2XObject(oid, stamp, PED, 0.9, np.array(xy, float), np.eye(2) * 0.04, 0.0, np.zeros(2), np.eye(2) * 0.01)


def make_cycle(ranges, exclude_self=True):
    polygon = list(SignalConfig.crossing_polygon)
    return RsuCycle(Fuser(FusionConfig()), TrafficOptimizer(SignalConfig(), start_s=0.0),
                    Recommender(polygon, RecommenderConfig()), lambda sid: ranges[sid],
                    include_ego=True, exclude_self=exclude_self)


def test_one_pedestrian_fused_once_and_sent_in_each_local_frame():
    store = StationStore(expiry_s=1.0)
    a = EgoState(position=(0.0, 0.0), yaw=0.0)
    b = EgoState(position=(20.0, 0.0), yaw=math.pi)                # facing A
    store.update(1, 10.0, a, ObjectBatch.from_objects([ped(5, (10.0, 2.0)), ped(6, (-40.0, 0.0))], 1),
                 received_s=10.0)
    store.update(2, 10.0, b, ObjectBatch.from_objects([ped(9, (10.05, 1.95))], 2), received_s=10.0)
    ranges = {1: RangeModel.from_degrees(30.0, 360.0), 2: RangeModel.from_degrees(30.0, 360.0)}
    cycle = make_cycle(ranges)
    entries = [store.entries[s] for s in sorted(store.entries)]
    fused = cycle.fuse(store.all_objects(include_ego=True), 10.0)
    peds = fused.batch.cls == int(PED)
    assert peds.sum() == 2          # the shared pedestrian once, the far one once
    plan = cycle.plan(10.0, entries, fused, cycle.optimizer.step(10.0, fused.batch))
    for k, (sid, ego, other_xy) in enumerate(((1, a, (20.0, 0.0)), (2, b, (0.0, 0.0)))):
        rows = slice(plan.offsets[k], plan.offsets[k + 1])
        local = plan.local.pos[rows]
        cls = plan.local.cls[rows]
        # The shared pedestrian in this vehicle's frame (x ahead, y left).
        c, s = math.cos(ego.yaw), math.sin(ego.yaw)
        d = np.array([10.0, 2.0]) - ego.position
        want = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        near = [p for p, q in zip(local, cls) if q == int(PED) and np.linalg.norm(p - want) < 0.2]
        assert len(near) == 1, (sid, local, want)
        # The other vehicle is in the list (as a VEHICLE), the vehicle itself is not.
        vehicles = local[cls == int(ObjectClass.VEHICLE)]
        d = np.array(other_xy) - ego.position
        other = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        assert len(vehicles) == 1 and np.linalg.norm(vehicles[0] - other) < 0.2
        # The pedestrian 40 m behind A is beyond both ranges.
        assert not any(np.linalg.norm(p) > 30.0 for p in local)
    assert len(plan.advice) == 2


def test_without_exclude_self_each_vehicle_also_gets_itself():
    store = StationStore(expiry_s=1.0)
    store.update(1, 10.0, EgoState(position=(0.0, 0.0)), ObjectBatch.from_objects([], 1), received_s=10.0)
    cycle = make_cycle({1: RangeModel.from_degrees(30.0, 360.0)}, exclude_self=False)
    entries = [store.entries[1]]
    fused = cycle.fuse(store.all_objects(include_ego=True), 10.0)
    plan = cycle.plan(10.0, entries, fused, cycle.optimizer.step(10.0, fused.batch))
    assert plan.offsets[1] - plan.offsets[0] == 1 and np.allclose(plan.local.pos[0], 0.0)
    assert EGO_OBJECT_ID in fused.object_id

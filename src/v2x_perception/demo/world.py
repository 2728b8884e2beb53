"""A small synthetic crossing world for the RSU demo and integration test (ROS-free).

The road runs along x; the zebra crossing is x in [-2, 2], y in [-4, 4]. A truck parked on the
south kerb (an occluder rectangle) hides a pedestrian waiting at the kerb from vehicle 1, which
approaches from the west; vehicles 2 (from the east) and 3 (waiting on the side road to the
south-east) see the pedestrian. Each vehicle "detects" the pedestrian and the other vehicles
within its sensor radius when the line of sight misses every occluder, with seeded Gaussian
position noise, and reports them in the global frame "map".

Every process that evaluates :meth:`DemoWorld.object_list` for the same time gets the same
truth, so separate OBU processes (each with its own ROS master) agree on the world.
"""

import dataclasses
import math
from typing import List, Sequence, Tuple

import numpy as np

from v2x_perception.v2x.objects import (EgoState, ObjectClass, ObjectList, Sensor,
                                        StationType, V2XObject)

CROSSING = ((-2.0, -4.0), (2.0, -4.0), (2.0, 4.0), (-2.0, 4.0))


@dataclasses.dataclass
class Mover:
    """Constant-velocity motion from ``start`` after ``delay_s``, looping every ``loop_s``."""

    start: Tuple[float, float]
    velocity: Tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    delay_s: float = 0.0
    loop_s: float = 0.0  # 0: no loop

    def state(self, t: float):
        if self.loop_s > 0:
            t = math.fmod(max(t, 0.0), self.loop_s)
        moving = max(t - self.delay_s, 0.0)
        v = np.asarray(self.velocity, float) if t >= self.delay_s else np.zeros(2)
        return np.asarray(self.start, float) + np.asarray(self.velocity, float) * moving, v


@dataclasses.dataclass
class DemoWorld:
    vehicles: List[Mover] = dataclasses.field(default_factory=lambda: [
        Mover((-30.0, -2.0), heading=0.0),  # 1: west, the occluded one
        Mover((25.0, 2.0), heading=math.pi),  # 2: east, oncoming
        Mover((6.0, -16.0), heading=math.pi / 2),  # 3: side road, south-east
    ])
    pedestrian: Mover = dataclasses.field(default_factory=lambda: Mover((0.0, -5.0)))
    #: Axis-aligned rectangles (xmin, ymin, xmax, ymax) [m] that block line of sight.
    occluders: Sequence[Tuple[float, float, float, float]] = ((-12.0, -6.5, -3.0, -4.3),)
    sensor_radius_m: float = 45.0
    noise_std_m: float = 0.15
    seed: int = 1

    def visible(self, a, b) -> bool:
        """True if the segment a-b misses every occluder rectangle (slab test)."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        d = b - a
        for xmin, ymin, xmax, ymax in self.occluders:
            t0, t1 = 0.0, 1.0
            hit = True
            for k, lo, hi in ((0, xmin, xmax), (1, ymin, ymax)):
                if abs(d[k]) < 1e-12:
                    if not lo <= a[k] <= hi:
                        hit = False
                        break
                    continue
                u0, u1 = sorted(((lo - a[k]) / d[k], (hi - a[k]) / d[k]))
                t0, t1 = max(t0, u0), min(t1, u1)
                if t0 > t1:
                    hit = False
                    break
            if hit:
                return False
        return True

    def object_list(self, vehicle_index: int, station_id: int, t: float,
                    stamp_s: float) -> ObjectList:
        """What vehicle ``vehicle_index`` (0-based) reports at world time ``t``."""
        rng = np.random.default_rng([self.seed, vehicle_index, int(round(t * 1000))])
        me = self.vehicles[vehicle_index]
        ego_pos, ego_vel = me.state(t)
        cov = np.eye(2) * self.noise_std_m ** 2 + np.eye(2) * 0.01
        objects = []
        truths = [(1, ObjectClass.PEDESTRIAN, self.pedestrian, (0.5, 0.5, 1.7))]
        truths += [(100 + k, ObjectClass.VEHICLE, v, (4.5, 1.8, 1.5))
                   for k, v in enumerate(self.vehicles) if k != vehicle_index]
        for oid, cls, mover, dims in truths:
            pos, vel = mover.state(t)
            if np.hypot(*(pos - ego_pos)) > self.sensor_radius_m or not self.visible(ego_pos,
                                                                                    pos):
                continue
            objects.append(V2XObject(
                object_id=oid, stamp_s=stamp_s, classification=cls,
                classification_confidence=0.9,
                position=pos + rng.normal(0.0, self.noise_std_m, 2), position_cov=cov,
                velocity=vel + rng.normal(0.0, 0.05, 2), velocity_cov=np.eye(2) * 0.04,
                yaw=mover.heading, dimensions=dims, source_sensors=Sensor.LIDAR,
                existence_confidence=0.95))
        return ObjectList(station_id=station_id, stamp_s=stamp_s, frame_id='map',
                          station_type=StationType.PASSENGER_CAR,
                          ego=EgoState(position=ego_pos, yaw=me.heading, velocity=ego_vel,
                                       position_cov=np.eye(2) * 0.04),
                          objects=objects)

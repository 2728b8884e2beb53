"""Steps a :class:`~.scenario.Scenario` and produces one :class:`Frame` per lidar scan (ROS-free).

The node, the benchmark, the top-view renderer and the tests all drive this class, so what the
node publishes is exactly what the unit tests check.
"""

import math
from dataclasses import dataclass
from typing import List, Tuple

import numpy as np

from .geometry import Pose2D, cast_rays, directions_from_angles
from .scenario import PedestrianState, Scenario


@dataclass(frozen=True)
class LaserMount:
    """Where the lidar sits on the ego vehicle (the paper's Pioneer 3DX, SICK on a top bracket).

    ``base_link -> laser_mount_link`` is ``(x_m, y_m, z_m, yaw_rad)``; ``laser_mount_link ->
    laser`` is a pure height offset ``laser_z_m`` (the scan plane above the bracket). Both are
    static. Only the planar part matters for the 2D ray casting.
    """

    x_m: float = 0.16
    y_m: float = 0.0
    z_m: float = 0.25
    yaw_rad: float = 0.0
    laser_z_m: float = 0.07

    def base_to_laser(self):
        """Planar ``base_link -> laser`` transform."""
        return Pose2D(self.x_m, self.y_m, self.yaw_rad)


@dataclass
class Frame:
    """Everything that happens at one scan time."""

    #: Scenario time of the scan [s] (the node maps it to ROS time).
    t_s: float
    #: map -> base_link.
    ego_pose: Pose2D
    #: map -> laser (planar).
    laser_pose: Pose2D
    #: Exact ray-cast distances [m] per beam, inf for no hit.
    true_ranges_m: np.ndarray
    #: Measured ranges [m] (noise, dropouts, range limits applied), float32.
    ranges_m: np.ndarray
    #: Index into :attr:`primitive_labels` of the primitive each beam hit (-1: none).
    hit_index: np.ndarray
    #: One label per primitive: ``"segment:<name>"``, ``"pole:<name>"``, ``"pedestrian:<id>"``.
    primitive_labels: List[str]
    #: Ground truth of every pedestrian at :attr:`t_s`.
    pedestrians: List[PedestrianState]


def pedestrian_primitives(states):
    """Split pedestrian states into ray-casting arrays.

    :return: ``(circles (K, 3), circle_ids, ellipses (E, 5), ellipse_ids)``.
    """
    circles, circle_ids, ellipses, ellipse_ids = [], [], [], []
    for s in states:
        if s.shape.kind == "circle":
            circles.append((s.position[0], s.position[1], s.shape.semi_axis_x_m))
            circle_ids.append(s.id)
        else:
            ellipses.append((s.position[0], s.position[1], s.shape.semi_axis_x_m,
                             s.shape.semi_axis_y_m, s.yaw_rad))
            ellipse_ids.append(s.id)
    return (np.array(circles, dtype=float).reshape(-1, 3), circle_ids,
            np.array(ellipses, dtype=float).reshape(-1, 5), ellipse_ids)


class Simulator:
    """Generates the scans of a scenario in time order.

    :param scenario: the validated scenario.
    :param mount: lidar mounting on the ego vehicle.
    :param seed: overrides ``scenario.seed`` for the noise generator.
    """

    def __init__(self, scenario: Scenario, mount: LaserMount = LaserMount(), seed=None):
        self.scenario = scenario
        self.lidar = scenario.lidar
        self.mount = mount
        self.rng = np.random.default_rng(scenario.seed if seed is None else seed)
        self._beam_angles = self.lidar.beam_angles()
        self._segments = scenario.world.segment_array()
        self._poles = scenario.world.pole_array()
        self._static_labels = (["segment:%s" % s.name for s in scenario.world.segments]
                               + ["pole:%s" % p.name for p in scenario.world.poles])
        self._base_to_laser = mount.base_to_laser()

    @property
    def num_scans(self):
        """Scans at ``t = 0, 1/rate, ...`` up to and including ``duration_s``."""
        return int(math.floor(self.scenario.duration_s * self.lidar.rate_hz + 1e-9)) + 1

    def scan_time(self, index):
        """Scenario time [s] of scan ``index``."""
        return index * self.lidar.scan_period_s

    def laser_pose(self, t_s):
        """map -> laser at ``t_s`` (planar)."""
        return self.scenario.ego.pose(t_s).compose(self._base_to_laser)

    def cast(self, laser_pose: Pose2D, states) -> Tuple[np.ndarray, np.ndarray, List[str]]:
        """Exact ranges from ``laser_pose`` against the static world and ``states``.

        :return: ``(distances, hit_index, primitive_labels)``.
        """
        circles, circle_ids, ellipses, ellipse_ids = pedestrian_primitives(states)
        all_circles = np.concatenate((self._poles, circles), axis=0)
        directions = directions_from_angles(self._beam_angles + laser_pose.yaw_rad)
        dist, index = cast_rays((laser_pose.x_m, laser_pose.y_m), directions,
                                self._segments, all_circles, ellipses)
        labels = (self._static_labels + ["pedestrian:%d" % i for i in circle_ids]
                  + ["pedestrian:%d" % i for i in ellipse_ids])
        return dist, index, labels

    def frame(self, t_s) -> Frame:
        """Simulate the scan at ``t_s``. Call in increasing time order: it draws the noise."""
        ego = self.scenario.ego.pose(t_s)
        laser = ego.compose(self._base_to_laser)
        states = self.scenario.pedestrian_states(t_s)
        true_ranges, index, labels = self.cast(laser, states)
        ranges = self.lidar.measure(true_ranges, self.rng)
        return Frame(t_s, ego, laser, true_ranges, ranges, index, labels, states)

    def frames(self):
        """Iterate over every scan of the scenario."""
        for i in range(self.num_scans):
            yield self.frame(self.scan_time(i))

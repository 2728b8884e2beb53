"""ROS-free V2X object model (mirrors ``msg/V2XObject.msg`` and ``msg/V2XObjectList.msg``).

Everything is planar: positions and velocities are 2D in the list's frame, as the paper's object
lists are. Times are float seconds (ROS time ``to_sec()``), so the model needs no rospy.
"""

import dataclasses
import enum
import math
from typing import List, Tuple

import numpy as np


class ObjectClass(enum.IntEnum):
    """Object classification; values equal the ``V2XObject.CLASS_*`` constants."""

    UNKNOWN = 0
    PEDESTRIAN = 1
    BICYCLE = 2
    VEHICLE = 3


class Sensor(enum.IntFlag):
    """Source sensor bits; values equal the ``V2XObject.SENSOR_*`` constants."""

    RADAR = 1
    CAMERA = 2
    LIDAR = 4
    V2X = 8


class StationType(enum.IntEnum):
    """ETSI station types used here; values equal ``V2XObjectList.STATION_*``."""

    UNKNOWN = 0
    PASSENGER_CAR = 5
    ROADSIDE_UNIT = 15


def _cov2(value) -> np.ndarray:
    cov = np.asarray(value, dtype=float).reshape(2, 2)
    return cov


@dataclasses.dataclass
class V2XObject:
    """One perceived object.

    :param object_id: sender-local id, stable while tracked.
    :param stamp_s: measurement time [s].
    :param position: (x, y) [m] in the list's frame.
    :param position_cov: 2x2 covariance of the position [m^2].
    :param velocity: (vx, vy) over ground [m/s] in the list's frame.
    :param velocity_cov: 2x2 covariance of the velocity [(m/s)^2].
    :param yaw: orientation [rad] in the list's frame.
    :param dimensions: (length, width, height) [m], 0 where unknown.
    """

    object_id: int
    stamp_s: float
    classification: ObjectClass = ObjectClass.UNKNOWN
    classification_confidence: float = 0.0
    position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    position_cov: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(2))
    z: float = 0.0
    velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    velocity_cov: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(2))
    yaw: float = 0.0
    dimensions: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    source_sensors: Sensor = Sensor(0)
    existence_confidence: float = 1.0
    source_ids: List[str] = dataclasses.field(default_factory=list)

    def __post_init__(self):
        self.classification = ObjectClass(self.classification)
        self.source_sensors = Sensor(int(self.source_sensors))
        self.position = np.asarray(self.position, dtype=float).reshape(2)
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(2)
        self.position_cov = _cov2(self.position_cov)
        self.velocity_cov = _cov2(self.velocity_cov)

    @property
    def speed_mps(self) -> float:
        return float(math.hypot(self.velocity[0], self.velocity[1]))

    def predicted(self, stamp_s: float) -> "V2XObject":
        """The object moved to ``stamp_s`` at constant velocity, its position covariance grown."""
        dt = stamp_s - self.stamp_s
        out = dataclasses.replace(self, source_ids=list(self.source_ids))
        out.stamp_s = stamp_s
        out.position = self.position + self.velocity * dt
        out.position_cov = self.position_cov + self.velocity_cov * dt * dt
        return out


@dataclasses.dataclass
class EgoState:
    """The sending station's own state in the list's frame."""

    position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    yaw: float = 0.0
    velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    position_cov: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(2) * 0.01)

    def __post_init__(self):
        self.position = np.asarray(self.position, dtype=float).reshape(2)
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(2)
        self.position_cov = _cov2(self.position_cov)

    @property
    def speed_mps(self) -> float:
        return float(math.hypot(self.velocity[0], self.velocity[1]))


@dataclasses.dataclass
class ObjectList:
    """An object list as one station sends it."""

    station_id: int
    stamp_s: float
    frame_id: str
    station_type: StationType = StationType.PASSENGER_CAR
    ego: EgoState = dataclasses.field(default_factory=EgoState)
    objects: List[V2XObject] = dataclasses.field(default_factory=list)


def yaw_to_quaternion(yaw: float) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a quaternion (rotation about z; roll and pitch ignored)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

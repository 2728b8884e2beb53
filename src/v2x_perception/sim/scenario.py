"""Scenario model: dataclasses, YAML loading with validation, and motion models.

A scenario file (``scenarios/<name>.yaml``) looks like this; every key is documented in
``scenarios/README.md`` and the shipped files are commented::

    name: single_pedestrian
    description: free text
    duration_s: 30.0          # simulated time [s]
    seed: 1                   # seeds the lidar noise
    lidar: {range_noise_std_m: 0.012}          # overrides of LidarModel fields
    ego:
      motion: {type: standing, pose: [0.0, 0.0, 0.0]}      # x [m], y [m], yaw [deg]
    world:
      segments: [{name: kerb_south, kind: kerb, points: [[-5, -3.5], [25, -3.5]]}]
      poles: [{name: sign, center: [6.0, -3.8], radius_m: 0.04}]
    pedestrians:
      - id: 1
        group: crossing
        shape: {type: circle, radius_m: 0.25}
        motion: {type: constant_velocity, start: [7.5, -1.0], velocity_mps: [0.0, 0.1]}

Validation is strict: unknown keys, wrong types, non-positive sizes and implausible speeds raise
:class:`ScenarioError`, whose message names the file and the key path
(``mixed.yaml: pedestrians[2].shape.radius_m: must be > 0, got -0.2``).

Motion models (``motion.type``):

* ``standing`` -- ``position`` [m], optional ``heading_deg``.
* ``constant_velocity`` -- ``start`` [m], ``velocity_mps`` [m/s], optional ``start_delay_s``.
* ``waypoints`` -- ``waypoints`` (>= 2 points) walked at ``speed_mps``; stops at the last one.
* ``stop_and_go`` -- like ``waypoints`` but alternates ``walk_s`` walking and ``stop_s`` standing.

Times are scenario times ``t`` [s] from 0 (the node maps them to ROS time).
"""

import math
import os
from dataclasses import dataclass, field
from typing import Tuple

import numpy as np
import yaml

from .geometry import Pose2D, normalize_angle
from .lidar import LidarModel

#: Pedestrians faster than this are rejected as a typo (a sprint is about 6 m/s; a walk 1.4 m/s).
MAX_PEDESTRIAN_SPEED_MPS = 6.0
#: Ego vehicles faster than this are rejected (urban scene) [m/s].
MAX_EGO_SPEED_MPS = 20.0


class ScenarioError(ValueError):
    """A scenario file is invalid. ``str()`` is ``"<source>: <key path>: <problem>"``."""

    def __init__(self, source, key_path, problem):
        self.source = source
        self.key_path = key_path
        self.problem = problem
        super().__init__("%s: %s: %s" % (source, key_path or "<top level>", problem))


# --------------------------------------------------------------------------------------------
# Validating reader
# --------------------------------------------------------------------------------------------

_REQUIRED = object()


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Section:
    """A YAML mapping being read; remembers which keys the parser asked for, to reject others."""

    def __init__(self, data, path, source):
        self.path = path
        self.source = source
        if not isinstance(data, dict):
            raise ScenarioError(source, path, "must be a mapping, got %s" % _kind(data))
        self.data = data
        self.known = []

    def key_path(self, key):
        return "%s.%s" % (self.path, key) if self.path else str(key)

    def error(self, key, problem):
        return ScenarioError(self.source, self.key_path(key), problem)

    def has(self, key):
        if key not in self.known:
            self.known.append(key)
        return key in self.data

    def raw(self, key):
        """The value of a required key."""
        if not self.has(key):
            raise self.error(key, "required key is missing")
        return self.data[key]

    def number(self, key, default=_REQUIRED, minimum=None, exclusive=False, maximum=None):
        if default is not _REQUIRED and not self.has(key):
            return default
        value = self.raw(key)
        if not _is_number(value) or not math.isfinite(value):
            raise self.error(key, "must be a finite number, got %r" % (value,))
        if minimum is not None:
            if exclusive and not value > minimum:
                raise self.error(key, "must be > %g, got %r" % (minimum, value))
            if not exclusive and not value >= minimum:
                raise self.error(key, "must be >= %g, got %r" % (minimum, value))
        if maximum is not None and value > maximum:
            raise self.error(key, "must be <= %g, got %r" % (maximum, value))
        return float(value)

    def integer(self, key, default=_REQUIRED, minimum=None):
        if default is not _REQUIRED and not self.has(key):
            return default
        value = self.raw(key)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(key, "must be an integer, got %r" % (value,))
        if minimum is not None and value < minimum:
            raise self.error(key, "must be >= %d, got %r" % (minimum, value))
        return value

    def string(self, key, default=_REQUIRED, choices=None):
        if default is not _REQUIRED and not self.has(key):
            return default
        value = self.raw(key)
        if not isinstance(value, str):
            raise self.error(key, "must be a string, got %r" % (value,))
        if choices is not None and value not in choices:
            raise self.error(key, "must be one of %s, got %r" % (", ".join(choices), value))
        return value

    def boolean(self, key, default=_REQUIRED):
        if default is not _REQUIRED and not self.has(key):
            return default
        value = self.raw(key)
        if not isinstance(value, bool):
            raise self.error(key, "must be true or false, got %r" % (value,))
        return value

    def vector(self, key, length=2):
        return _vector(self.raw(key), length, self.source, self.key_path(key))

    def points(self, key, minimum=2):
        value = self.raw(key)
        path = self.key_path(key)
        if not isinstance(value, list) or len(value) < minimum:
            raise ScenarioError(self.source, path,
                                "must be a list of at least %d [x, y] points" % minimum)
        pts = [_vector(p, 2, self.source, "%s[%d]" % (path, i)) for i, p in enumerate(value)]
        return np.array(pts, dtype=float)

    def section(self, key, required=True):
        if not required and not self.has(key):
            return None
        return _Section(self.raw(key), self.key_path(key), self.source)

    def items(self, key):
        """Sections of a list of mappings (empty if the key is absent)."""
        if not self.has(key):
            return []
        value = self.data[key]
        path = self.key_path(key)
        if not isinstance(value, list):
            raise ScenarioError(self.source, path, "must be a list, got %s" % _kind(value))
        return [_Section(item, "%s[%d]" % (path, i), self.source) for i, item in enumerate(value)]

    def done(self):
        """Raise on keys the parser never asked for (unknown keys, usually typos)."""
        unknown = [k for k in self.data if k not in self.known]
        if unknown:
            allowed = ", ".join(str(k) for k in self.known) or "none"
            raise self.error(unknown[0], "unknown key (allowed here: %s)" % allowed)


def _kind(value):
    return "null" if value is None else type(value).__name__


def _vector(value, length, source, path):
    if (not isinstance(value, list) or len(value) != length
            or not all(_is_number(v) and math.isfinite(v) for v in value)):
        raise ScenarioError(source, path, "must be a list of %d numbers, got %r" % (length, value))
    return np.array(value, dtype=float)


# --------------------------------------------------------------------------------------------
# Motion models
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MotionState:
    """Kinematic state at one time: position [m], velocity [m/s], heading [rad], all in map."""

    position: np.ndarray
    velocity: np.ndarray
    heading_rad: float

    @property
    def moving(self):
        """True while the speed is above zero."""
        return bool(np.hypot(self.velocity[0], self.velocity[1]) > 0.0)


class StandingMotion:
    """Stands at ``position`` [m] facing ``heading_rad`` [rad]."""

    def __init__(self, position, heading_rad=0.0):
        self.position = np.asarray(position, dtype=float)
        self.heading_rad = float(heading_rad)

    def state(self, t_s):
        return MotionState(self.position.copy(), np.zeros(2), self.heading_rad)


class ConstantVelocityMotion:
    """Stands at ``start`` until ``start_delay_s``, then moves with ``velocity_mps`` forever."""

    def __init__(self, start, velocity_mps, start_delay_s=0.0):
        self.start = np.asarray(start, dtype=float)
        self.velocity_mps = np.asarray(velocity_mps, dtype=float)
        self.start_delay_s = float(start_delay_s)
        self.heading_rad = math.atan2(self.velocity_mps[1], self.velocity_mps[0])

    def state(self, t_s):
        moving_s = max(0.0, t_s - self.start_delay_s)
        velocity = self.velocity_mps.copy() if t_s >= self.start_delay_s else np.zeros(2)
        return MotionState(self.start + self.velocity_mps * moving_s, velocity, self.heading_rad)


class PathMotion:
    """Walks a polyline at ``speed_mps``, optionally alternating walking and standing.

    Before ``start_delay_s`` it stands at the first waypoint. Then, if ``walk_s``/``stop_s`` are
    given (stop-and-go), it walks for ``walk_s``, stands for ``stop_s``, and repeats; a phase
    boundary belongs to the following phase (at exactly ``walk_s`` it is standing). After the
    last waypoint it stands there facing along the last segment.
    """

    def __init__(self, waypoints, speed_mps, start_delay_s=0.0, walk_s=None, stop_s=None):
        self.waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        self.speed_mps = float(speed_mps)
        self.start_delay_s = float(start_delay_s)
        self.walk_s = walk_s
        self.stop_s = stop_s
        steps = np.diff(self.waypoints, axis=0)
        lengths = np.hypot(steps[:, 0], steps[:, 1])
        keep = lengths > 0.0                       # repeated waypoints carry no direction
        self._steps = steps[keep]
        self._lengths = lengths[keep]
        self._starts = self.waypoints[:-1][keep]
        self._cumulative = np.concatenate(([0.0], np.cumsum(self._lengths)))
        self.length_m = float(self._cumulative[-1])

    def walking_time(self, t_s):
        """Time spent walking up to ``t_s`` [s] and whether it is in a walking phase at ``t_s``."""
        t = t_s - self.start_delay_s
        if t < 0.0:
            return 0.0, False
        if self.walk_s is None:
            return t, True
        period = self.walk_s + self.stop_s
        cycles = math.floor(t / period)
        in_cycle = t - cycles * period
        return cycles * self.walk_s + min(in_cycle, self.walk_s), in_cycle < self.walk_s

    def state(self, t_s):
        if self._lengths.size == 0:
            return MotionState(self.waypoints[0].copy(), np.zeros(2), 0.0)
        walked_s, walking = self.walking_time(t_s)
        arc_m = min(walked_s * self.speed_mps, self.length_m)
        i = int(np.searchsorted(self._cumulative, arc_m, side="right")) - 1
        i = min(max(i, 0), self._lengths.size - 1)
        direction = self._steps[i] / self._lengths[i]
        position = self._starts[i] + direction * (arc_m - self._cumulative[i])
        walking = walking and arc_m < self.length_m
        velocity = direction * self.speed_mps if walking else np.zeros(2)
        return MotionState(position, velocity, math.atan2(direction[1], direction[0]))


# --------------------------------------------------------------------------------------------
# Scenario dataclasses
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Shape:
    """Pedestrian footprint: a circle or an ellipse.

    For an ellipse ``semi_axis_x_m`` lies along the body's x axis: the walking direction if
    ``follow_heading`` (then ``yaw_offset_rad`` is added to the heading), otherwise the map x
    axis rotated by ``yaw_offset_rad``. For a circle both semi-axes equal ``radius_m``.
    """

    kind: str
    semi_axis_x_m: float
    semi_axis_y_m: float
    yaw_offset_rad: float = 0.0
    follow_heading: bool = False

    @property
    def radius_m(self):
        """Radius of a circle; for an ellipse, of its bounding circle."""
        return max(self.semi_axis_x_m, self.semi_axis_y_m)


@dataclass(frozen=True)
class PedestrianState:
    """Ground truth of one pedestrian at one time (map frame)."""

    id: int
    group: str
    position: np.ndarray        # [m]
    velocity: np.ndarray        # [m/s]
    shape: Shape
    yaw_rad: float              # ellipse x axis in map; 0 for circles [rad]
    moving: bool


@dataclass(frozen=True)
class Pedestrian:
    """One scripted pedestrian."""

    id: int
    group: str
    shape: Shape
    motion: object

    def state(self, t_s):
        """:class:`PedestrianState` at scenario time ``t_s`` [s]."""
        m = self.motion.state(t_s)
        yaw = 0.0
        if self.shape.kind == "ellipse":
            base = m.heading_rad if self.shape.follow_heading else 0.0
            yaw = float(normalize_angle(base + self.shape.yaw_offset_rad))
        return PedestrianState(self.id, self.group, m.position, m.velocity, self.shape, yaw,
                               m.moving)


@dataclass(frozen=True)
class StaticSegment:
    """A straight piece of static world (kerb, wall, fence) [m]."""

    name: str
    kind: str
    x1_m: float
    y1_m: float
    x2_m: float
    y2_m: float


@dataclass(frozen=True)
class Pole:
    """A thin round static obstacle (sign post, bollard) [m]."""

    name: str
    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class World:
    """The static world."""

    segments: Tuple[StaticSegment, ...] = ()
    poles: Tuple[Pole, ...] = ()

    def segment_array(self):
        """``(M, 4)`` array ``x1, y1, x2, y2`` [m] for :func:`~.geometry.cast_rays`."""
        return np.array([[s.x1_m, s.y1_m, s.x2_m, s.y2_m] for s in self.segments],
                        dtype=float).reshape(-1, 4)

    def pole_array(self):
        """``(K, 3)`` array ``cx, cy, radius`` [m]."""
        return np.array([[p.x_m, p.y_m, p.radius_m] for p in self.poles],
                        dtype=float).reshape(-1, 3)


class EgoMotion:
    """Pose of the ego vehicle's ``base_link`` in ``map`` over time."""

    def __init__(self, motion, map_to_odom=None):
        self.motion = motion
        #: Fixed map->odom transform (identity unless the scenario sets ``ego.map_to_odom``).
        self.map_to_odom = map_to_odom or Pose2D()

    def pose(self, t_s):
        """:class:`~.geometry.Pose2D` of base_link in map at ``t_s`` [s]."""
        m = self.motion.state(t_s)
        return Pose2D(m.position[0], m.position[1], m.heading_rad)

    def velocity(self, t_s):
        """Velocity of base_link in map [m/s]."""
        return self.motion.state(t_s).velocity


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build with :func:`load_scenario` or :func:`parse_scenario`."""

    name: str
    description: str
    source: str
    duration_s: float
    seed: int
    lidar: LidarModel
    ego: EgoMotion
    world: World
    pedestrians: Tuple[Pedestrian, ...] = field(default_factory=tuple)

    def pedestrian_states(self, t_s):
        """Ground truth of every pedestrian at ``t_s`` [s]."""
        return [p.state(t_s) for p in self.pedestrians]


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------

_SEGMENT_KINDS = ("kerb", "wall", "fence", "other")
_MOTION_TYPES = ("standing", "constant_velocity", "waypoints", "stop_and_go")


def _parse_motion(sec, max_speed_mps, allowed=_MOTION_TYPES):
    kind = sec.string("type", choices=allowed)
    if kind == "standing":
        if sec.has("pose"):
            pose = sec.vector("pose", 3)
            motion = StandingMotion(pose[:2], math.radians(pose[2]))
        else:
            motion = StandingMotion(sec.vector("position"),
                                    math.radians(sec.number("heading_deg", 0.0)))
    elif kind == "constant_velocity":
        start = sec.vector("start")
        velocity = sec.vector("velocity_mps")
        speed = float(np.hypot(*velocity))
        if speed > max_speed_mps:
            raise sec.error("velocity_mps", "speed %.3g m/s exceeds the plausible maximum %g m/s"
                            % (speed, max_speed_mps))
        if speed == 0.0:
            raise sec.error("velocity_mps", "must not be zero (use type: standing)")
        motion = ConstantVelocityMotion(start, velocity,
                                        sec.number("start_delay_s", 0.0, minimum=0.0))
    else:
        waypoints = sec.points("waypoints")
        speed = sec.number("speed_mps", minimum=0.0, exclusive=True, maximum=max_speed_mps)
        delay = sec.number("start_delay_s", 0.0, minimum=0.0)
        walk_s = stop_s = None
        if kind == "stop_and_go":
            walk_s = sec.number("walk_s", minimum=0.0, exclusive=True)
            stop_s = sec.number("stop_s", minimum=0.0, exclusive=True)
        motion = PathMotion(waypoints, speed, delay, walk_s, stop_s)
        if motion.length_m == 0.0:
            raise sec.error("waypoints", "all waypoints coincide; the path has no length")
    sec.done()
    return motion


def _parse_shape(sec):
    kind = sec.string("type", choices=("circle", "ellipse"))
    if kind == "circle":
        radius = sec.number("radius_m", minimum=0.0, exclusive=True)
        shape = Shape("circle", radius, radius)
    else:
        axes = sec.vector("semi_axes_m")
        for i, value in enumerate(axes):
            if not value > 0.0:
                raise ScenarioError(sec.source, "%s[%d]" % (sec.key_path("semi_axes_m"), i),
                                    "must be > 0, got %r" % float(value))
        shape = Shape("ellipse", float(axes[0]), float(axes[1]),
                      math.radians(sec.number("yaw_deg", 0.0)),
                      sec.boolean("follow_heading", True))
    sec.done()
    return shape


def _parse_world(sec):
    segments = []
    poles = []
    if sec is None:
        return World()
    for item in sec.items("segments"):
        name = item.string("name")
        kind = item.string("kind", "other", choices=_SEGMENT_KINDS)
        pts = item.points("points")
        item.done()
        for a, b in zip(pts[:-1], pts[1:]):
            segments.append(StaticSegment(name, kind, a[0], a[1], b[0], b[1]))
    for item in sec.items("poles"):
        center = item.vector("center")
        poles.append(Pole(item.string("name"), center[0], center[1],
                          item.number("radius_m", minimum=0.0, exclusive=True)))
        item.done()
    sec.done()
    return World(tuple(segments), tuple(poles))


def _parse_lidar(sec, source):
    if sec is None:
        return LidarModel()
    overrides = {}
    for key in LidarModel.field_names():
        if sec.has(key):
            overrides[key] = sec.number(key)
    sec.done()
    try:
        return LidarModel().with_overrides(**overrides)
    except ValueError as err:
        key, _, problem = str(err).partition(": ")
        raise ScenarioError(source, sec.key_path(key), problem) from None


def parse_scenario(data, source="<scenario>"):
    """Validate a scenario mapping (as loaded from YAML) and build a :class:`Scenario`.

    :param data: the mapping.
    :param source: file name used in error messages.
    :raise ScenarioError: on the first problem, naming ``source`` and the key path.
    """
    top = _Section(data, "", source)
    name = top.string("name")
    description = top.string("description", "")
    duration_s = top.number("duration_s", minimum=0.0, exclusive=True)
    seed = top.integer("seed", 0, minimum=0)
    lidar = _parse_lidar(top.section("lidar", required=False), source)

    ego_sec = top.section("ego", required=False)
    if ego_sec is None:
        ego = EgoMotion(StandingMotion([0.0, 0.0]))
    else:
        motion = _parse_motion(ego_sec.section("motion"), MAX_EGO_SPEED_MPS,
                               ("standing", "constant_velocity", "waypoints", "stop_and_go"))
        map_to_odom = None
        if ego_sec.has("map_to_odom"):
            v = ego_sec.vector("map_to_odom", 3)
            map_to_odom = Pose2D(v[0], v[1], math.radians(v[2]))
        ego_sec.done()
        ego = EgoMotion(motion, map_to_odom)

    world = _parse_world(top.section("world", required=False))

    pedestrians = []
    seen_ids = set()
    for item in top.items("pedestrians"):
        pid = item.integer("id", minimum=0)
        if pid in seen_ids:
            raise item.error("id", "duplicate pedestrian id %d" % pid)
        seen_ids.add(pid)
        group = item.string("group", "")
        shape = _parse_shape(item.section("shape"))
        motion = _parse_motion(item.section("motion"), MAX_PEDESTRIAN_SPEED_MPS)
        item.done()
        pedestrians.append(Pedestrian(pid, group, shape, motion))
    top.done()
    return Scenario(name, description, source, duration_s, seed, lidar, ego, world,
                    tuple(pedestrians))


def scenarios_dir():
    """Directory of the shipped scenario files (``<package>/scenarios``)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidate = os.path.normpath(os.path.join(here, "..", "..", "..", "scenarios"))
    if os.path.isdir(candidate):
        return candidate
    try:  # installed package: ask rospkg (ROS-free; does not import rospy)
        import rospkg
        return os.path.join(rospkg.RosPack().get_path("v2x_perception"), "scenarios")
    except Exception:  # noqa: BLE001 -- any failure means "not found" here
        return candidate


def shipped_scenarios():
    """Names of the shipped scenarios, sorted."""
    directory = scenarios_dir()
    if not os.path.isdir(directory):
        return []
    return sorted(f[:-5] for f in os.listdir(directory) if f.endswith(".yaml"))


def resolve_scenario_path(name_or_path):
    """Path of a scenario given as a file path or as the name of a shipped scenario."""
    if os.path.isfile(name_or_path):
        return name_or_path
    candidate = os.path.join(scenarios_dir(), name_or_path + ".yaml")
    if os.path.isfile(candidate):
        return candidate
    raise ScenarioError(name_or_path, "", "no such file and no shipped scenario of that name "
                        "(shipped: %s)" % ", ".join(shipped_scenarios()))


def load_scenario(name_or_path):
    """Load and validate a scenario file or a shipped scenario by name.

    :raise ScenarioError: if the file is missing, is not YAML, or fails validation.
    """
    path = resolve_scenario_path(name_or_path)
    # A path the user gave is quoted as given; a shipped scenario by its file name.
    source = name_or_path if path == name_or_path else os.path.basename(path)
    try:
        with open(path, "r", encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except yaml.YAMLError as err:
        raise ScenarioError(source, "", "not valid YAML: %s" % err) from None
    return parse_scenario(data, source)


def with_overrides(scenario, duration_s=None, seed=None):
    """Copy of ``scenario`` with a different duration [s] and/or seed (node parameters)."""
    from dataclasses import replace
    changes = {}
    if duration_s is not None:
        if not duration_s > 0.0:
            raise ValueError("duration_s must be > 0, got %r" % duration_s)
        changes["duration_s"] = float(duration_s)
    if seed is not None:
        changes["seed"] = int(seed)
    return replace(scenario, **changes)


def with_ego_pose(scenario, pose):
    """Copy of ``scenario`` whose ego stands at ``pose`` = ``[x_m, y_m, yaw_deg]`` (the same
    scene seen from another vehicle)."""
    from dataclasses import replace
    try:
        x, y, yaw_deg = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise ScenarioError(scenario.source, "ego_pose", "must be [x_m, y_m, yaw_deg], got %r"
                            % (pose,))
    if not all(math.isfinite(v) for v in (x, y, yaw_deg)):
        raise ScenarioError(scenario.source, "ego_pose", "must be finite, got %r" % (pose,))
    ego = EgoMotion(StandingMotion((x, y), math.radians(yaw_deg)), scenario.ego.map_to_odom)
    return replace(scenario, ego=ego)


__all__ = ["ScenarioError", "Scenario", "Pedestrian", "PedestrianState", "Shape", "World",
           "StaticSegment", "Pole", "EgoMotion", "StandingMotion", "ConstantVelocityMotion",
           "PathMotion", "MotionState", "parse_scenario", "load_scenario", "shipped_scenarios",
           "scenarios_dir", "resolve_scenario_path", "with_overrides", "with_ego_pose"]

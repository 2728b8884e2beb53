"""The paper's scene on a Carla server (carla Python API 0.9.x; written against 0.9.16's
client, the version on PyPI for Python 3.11; the client must match the server's version).

Ego vehicle waiting (hand brake) ``ego_distance_m`` before a zebra crossing of the loaded map,
a group of standing pedestrians at the far kerb and a group of walkers (``controller.ai.walker``)
crossing back and forth, a 64-channel ``sensor.lidar.ray_cast`` and a ``sensor.camera.dvs`` on
the ego. Synchronous mode with a fixed step; :meth:`CarlaScene.tick` advances one step and returns
that step's sensor data. :meth:`CarlaScene.close` destroys every actor it spawned and restores the
world settings.
"""

import dataclasses
import queue
import random
from typing import Dict, List, Optional

from v2x_perception.carla_bridge.conversions import crossing_layout, split_closed_polygons


class CarlaUnavailable(RuntimeError):
    """No carla module, or no server reachable: the bridge cannot run."""


def import_carla():
    try:
        import carla  # noqa: F401  (the Carla client, PyPI package "carla")
    except ImportError as exc:
        raise CarlaUnavailable(
            "the carla Python module is not installed (%s); install the client matching the "
            "server, e.g. pip install carla==0.9.16" % exc)
    return carla


@dataclasses.dataclass
class SceneOptions:
    host: str = "127.0.0.1"
    port: int = 2000
    timeout_s: float = 10.0             #: client RPC timeout [s]
    map: str = ""                       #: "" keeps the loaded map (e.g. "Town10HD_Opt")
    fixed_delta_s: float = 0.05         #: simulation step [s]
    seed: int = 1
    crosswalk_index: int = 0            #: which polygon of Map.get_crosswalks()
    ego_blueprint: str = "vehicle.tesla.model3"
    ego_distance_m: float = 8.0         #: ego stands this far before the crossing centre [m]
    standing_pedestrians: int = 3
    walking_pedestrians: int = 3
    walker_speed_mps: float = 1.4
    lidar_channels: int = 64
    lidar_range_m: float = 60.0
    lidar_points_per_second: int = 1300000
    lidar_upper_fov_deg: float = 2.0
    lidar_lower_fov_deg: float = -24.8
    lidar_mount_xyz_m: tuple = (0.0, 0.0, 1.9)
    dvs_width_px: int = 640
    dvs_height_px: int = 480
    dvs_fov_deg: float = 90.0
    dvs_positive_threshold: float = 0.3
    dvs_negative_threshold: float = 0.3
    dvs_mount_xyz_m: tuple = (1.5, 0.0, 1.5)

    def validated(self) -> "SceneOptions":
        if not 0 < self.port < 65536:
            raise ValueError("port must be in 1..65535, got %r" % self.port)
        for name in ("timeout_s", "fixed_delta_s", "lidar_range_m", "walker_speed_mps",
                     "dvs_fov_deg", "dvs_positive_threshold", "dvs_negative_threshold"):
            if not getattr(self, name) > 0:
                raise ValueError("%s must be > 0, got %r" % (name, getattr(self, name)))
        if self.fixed_delta_s > 0.1:
            raise ValueError("fixed_delta_s above 0.1 s breaks Carla's physics, got %r"
                             % self.fixed_delta_s)
        if self.lidar_channels < 1 or self.lidar_points_per_second < 1:
            raise ValueError("lidar_channels and lidar_points_per_second must be >= 1")
        if self.standing_pedestrians < 0 or self.walking_pedestrians < 0:
            raise ValueError("pedestrian counts must be >= 0")
        return self


@dataclasses.dataclass
class TickData:
    frame: int
    sim_time_s: float
    ego_location_m: tuple       #: Carla frame
    ego_rotation_deg: tuple     #: (roll, pitch, yaw), Carla frame
    lidar_raw: Optional[bytes]
    dvs_raw: Optional[bytes]


class CarlaScene:
    def __init__(self, options: SceneOptions):
        self.opt = options.validated()
        self.carla = import_carla()
        self.actors: List = []          # every actor we spawned, destroyed in close()
        self.controllers: List = []
        self.walk_targets: Dict[int, tuple] = {}
        self._original_settings = None
        self._queues = {}
        self.client = self.carla.Client(self.opt.host, int(self.opt.port))
        self.client.set_timeout(float(self.opt.timeout_s))
        try:
            self.world = (self.client.load_world(self.opt.map) if self.opt.map
                          else self.client.get_world())
        except RuntimeError as exc:
            raise CarlaUnavailable("no Carla server at %s:%d (%s)"
                                   % (self.opt.host, self.opt.port, exc))

    # -- set-up ---------------------------------------------------------------------------------
    def setup(self) -> None:
        carla, opt, world = self.carla, self.opt, self.world
        self._original_settings = world.get_settings()
        settings = world.get_settings()
        settings.synchronous_mode = True
        settings.fixed_delta_seconds = opt.fixed_delta_s
        world.apply_settings(settings)
        rng = random.Random(opt.seed)
        world.set_pedestrians_seed(opt.seed)
        cmap = world.get_map()
        polygons = split_closed_polygons([(p.x, p.y) for p in cmap.get_crosswalks()])
        if not polygons:
            raise CarlaUnavailable("map %s has no crosswalks" % cmap.name)
        poly = polygons[opt.crosswalk_index % len(polygons)]
        layout = crossing_layout(poly, opt.standing_pedestrians, opt.walking_pedestrians)
        lib = world.get_blueprint_library()

        # Ego on the driving lane through the crossing, ego_distance_m before it, waiting.
        wp = cmap.get_waypoint(carla.Location(x=float(layout.centre[0]), y=float(layout.centre[1])),
                               project_to_road=True, lane_type=carla.LaneType.Driving)
        before = wp.previous(opt.ego_distance_m)
        ego_tf = (before[0] if before else wp).transform
        ego_tf.location.z += 0.3
        ego_bps = lib.filter(opt.ego_blueprint) or lib.filter("vehicle.*")
        ego_bp = ego_bps[0]
        ego_bp.set_attribute("role_name", "ego")
        self.ego = world.spawn_actor(ego_bp, ego_tf)
        self.actors.append(self.ego)
        self.ego.apply_control(carla.VehicleControl(hand_brake=True, brake=1.0))

        lidar_bp = lib.find("sensor.lidar.ray_cast")
        for key, value in (("channels", opt.lidar_channels), ("range", opt.lidar_range_m),
                           ("points_per_second", opt.lidar_points_per_second),
                           ("rotation_frequency", 1.0 / opt.fixed_delta_s),
                           ("upper_fov", opt.lidar_upper_fov_deg),
                           ("lower_fov", opt.lidar_lower_fov_deg)):
            lidar_bp.set_attribute(key, str(value))
        dvs_bp = lib.find("sensor.camera.dvs")
        for key, value in (("image_size_x", opt.dvs_width_px), ("image_size_y", opt.dvs_height_px),
                           ("fov", opt.dvs_fov_deg),
                           ("positive_threshold", opt.dvs_positive_threshold),
                           ("negative_threshold", opt.dvs_negative_threshold)):
            dvs_bp.set_attribute(key, str(value))
        for name, bp, xyz in (("lidar", lidar_bp, opt.lidar_mount_xyz_m),
                              ("dvs", dvs_bp, opt.dvs_mount_xyz_m)):
            sensor = world.spawn_actor(bp, carla.Transform(carla.Location(*map(float, xyz))),
                                       attach_to=self.ego)
            self.actors.append(sensor)
            q = queue.Queue()
            sensor.listen(q.put)
            self._queues[name] = q

        walker_bps = lib.filter("walker.pedestrian.*")
        controller_bp = lib.find("controller.ai.walker")
        ground_z = wp.transform.location.z + 1.0
        for p in layout.standing:
            w = self._spawn_walker(rng.choice(walker_bps), p, ground_z)
            if w is not None:
                w.apply_control(carla.WalkerControl(speed=0.0))
        walkers = [(self._spawn_walker(rng.choice(walker_bps), s, ground_z), s, g)
                   for s, g in zip(layout.walker_starts, layout.walker_goals)]
        world.tick()   # controllers need their walker on the server first
        for w, start, goal in walkers:
            if w is None:
                continue
            c = world.spawn_actor(controller_bp, carla.Transform(), attach_to=w)
            self.actors.append(c)
            self.controllers.append(c)
            c.start()
            c.set_max_speed(opt.walker_speed_mps)
            self.walk_targets[c.id] = (tuple(goal), tuple(start))
            c.go_to_location(carla.Location(x=float(goal[0]), y=float(goal[1]), z=ground_z))

    def _spawn_walker(self, bp, xy, z):
        if bp.has_attribute("is_invincible"):
            bp.set_attribute("is_invincible", "false")
        tf = self.carla.Transform(self.carla.Location(x=float(xy[0]), y=float(xy[1]), z=z))
        walker = self.world.try_spawn_actor(bp, tf)
        if walker is not None:
            self.actors.append(walker)
        return walker

    # -- running ----------------------------------------------------------------------------------
    def tick(self) -> TickData:
        """One synchronous step; sensor data of that frame (None where it did not arrive
        within timeout_s)."""
        frame = self.world.tick()
        snapshot = self.world.get_snapshot()
        data = {}
        for name, q in self._queues.items():
            data[name] = None
            try:
                while True:
                    m = q.get(timeout=self.opt.timeout_s)
                    if m.frame >= frame:
                        data[name] = bytes(m.raw_data)
                        break
            except queue.Empty:
                pass
        self._turn_walkers_around()
        tf = self.ego.get_transform()
        return TickData(frame=frame, sim_time_s=snapshot.timestamp.elapsed_seconds,
                        ego_location_m=(tf.location.x, tf.location.y, tf.location.z),
                        ego_rotation_deg=(tf.rotation.roll, tf.rotation.pitch, tf.rotation.yaw),
                        lidar_raw=data.get("lidar"), dvs_raw=data.get("dvs"))

    def _turn_walkers_around(self) -> None:
        for c in self.controllers:
            goal, back = self.walk_targets[c.id]
            loc = c.parent.get_location() if c.parent is not None else None
            if loc is not None and ((loc.x - goal[0]) ** 2 + (loc.y - goal[1]) ** 2) < 1.0:
                self.walk_targets[c.id] = (back, goal)
                c.go_to_location(self.carla.Location(x=back[0], y=back[1], z=loc.z))

    def close(self) -> None:
        """Stops the sensors and controllers, destroys our actors, restores the settings."""
        for a in self.actors:
            try:
                if a.type_id.startswith("sensor."):
                    a.stop()
                elif a.type_id == "controller.ai.walker":
                    a.stop()
            except RuntimeError:
                pass
        if self.actors:
            self.client.apply_batch_sync(
                [self.carla.command.DestroyActor(a.id) for a in reversed(self.actors)])
            self.actors = []
        if self._original_settings is not None:
            self.world.apply_settings(self._original_settings)
            self._original_settings = None

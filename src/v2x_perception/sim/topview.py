"""Top-view PNG renderer (matplotlib, Agg backend: no display needed).

Draws the static world, every pedestrian's ground-truth track (with its final footprint), the
ego vehicle's track and the lidar's hit points in the map frame, with a legend and metric axes.

Two data sources, both giving a :class:`TopViewData`:

* :func:`data_from_simulation` -- runs the scenario directly (ROS-free).
* :func:`data_from_bag` -- reads a bag recorded from ``scenario_node`` (or any bag with
  ``LaserScan``, ``/tf`` and ``GroundTruth``): the hit points are transformed into the map frame
  with the poses published on ``/tf``/``/tf_static``. Imports rosbag/tf2 lazily.
"""

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from .lidar import scan_to_points
from .scenario import World


@dataclass
class Track:
    """Ground truth of one pedestrian over time (map frame)."""

    id: int
    group: str = ""
    t_s: List[float] = field(default_factory=list)
    xy_m: List[tuple] = field(default_factory=list)
    moving: List[bool] = field(default_factory=list)
    #: Last footprint: ``(semi_axis_x_m, semi_axis_y_m, yaw_rad)``.
    footprint: tuple = (0.25, 0.25, 0.0)


@dataclass
class TopViewData:
    """Everything the renderer draws."""

    title: str = ""
    world: World = field(default_factory=World)
    tracks: Dict[int, Track] = field(default_factory=dict)
    #: ``(K, 2)`` lidar hit points in map [m].
    hit_points_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: ``(T, 2)`` positions of the laser in map [m], one per used scan.
    laser_track_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: Last laser pose ``(x_m, y_m, yaw_rad)`` or None.
    last_laser_pose: Optional[tuple] = None
    num_scans: int = 0

    def add_state(self, t_s, pid, group, x_m, y_m, moving, footprint):
        track = self.tracks.setdefault(pid, Track(pid, group))
        track.t_s.append(t_s)
        track.xy_m.append((x_m, y_m))
        track.moving.append(bool(moving))
        track.footprint = footprint


def data_from_simulation(scenario, mount=None, scan_stride=5):
    """Run ``scenario`` and collect what to draw.

    :param scan_stride: keep the hit points of every ``scan_stride``-th scan (all tracks kept).
    """
    from .simulator import LaserMount, Simulator
    sim = Simulator(scenario, mount or LaserMount())
    data = TopViewData(title="scenario %s (simulated, %.0f s)"
                       % (scenario.name, scenario.duration_s), world=scenario.world)
    hits, laser_track = [], []
    lidar = scenario.lidar
    for i, frame in enumerate(sim.frames()):
        for s in frame.pedestrians:
            data.add_state(frame.t_s, s.id, s.group, s.position[0], s.position[1], s.moving,
                           (s.shape.semi_axis_x_m, s.shape.semi_axis_y_m, s.yaw_rad))
        laser_track.append((frame.laser_pose.x_m, frame.laser_pose.y_m))
        if i % scan_stride == 0:
            pts, _ = scan_to_points(frame.ranges_m, lidar.angle_min_rad, lidar.angle_increment_rad,
                                    lidar.range_min_m, lidar.range_max_m)
            hits.append(frame.laser_pose.apply(pts))
        data.num_scans += 1
        laser = frame.laser_pose
        data.last_laser_pose = (laser.x_m, laser.y_m, laser.yaw_rad)
    data.hit_points_m = np.concatenate(hits) if hits else np.zeros((0, 2))
    data.laser_track_m = np.array(laser_track).reshape(-1, 2)
    return data


def data_from_bag(bag_path, world=None, scan_topic="/scan", ground_truth_topic="/ground_truth",
                  map_frame="map", scan_stride=5):
    """Read a recorded bag and collect what to draw.

    Scans whose ``map -> laser`` transform cannot be resolved at their stamp are skipped.

    :param world: static world to draw (from the scenario), or None.
    """
    import rosbag
    import rospy
    import tf2_py
    from .geometry import Pose2D
    from ..v2x.objects import quaternion_to_yaw

    buffer = tf2_py.BufferCore(rospy.Duration(1.0e6))
    data = TopViewData(title="bag %s" % bag_path, world=world or World())
    with rosbag.Bag(bag_path, "r") as bag:
        for topic, msg, _ in bag.read_messages(topics=["/tf", "/tf_static"]):
            for raw in msg.transforms:
                transform = _as_transform_stamped(raw)
                if topic == "/tf_static":
                    buffer.set_transform_static(transform, "bag")
                else:
                    buffer.set_transform(transform, "bag")
        hits, laser_track = [], []
        for topic, msg, _ in bag.read_messages(topics=[scan_topic, ground_truth_topic]):
            if topic == ground_truth_topic:
                t = msg.header.stamp.to_sec()
                for p in msg.pedestrians:
                    data.add_state(t, p.id, p.group, p.position.x, p.position.y, p.moving,
                                   (p.semi_axis_x, p.semi_axis_y, p.yaw))
                continue
            try:
                tf = buffer.lookup_transform_core(map_frame, msg.header.frame_id, msg.header.stamp)
            except tf2_py.TransformException:
                continue
            q = tf.transform.rotation
            pose = Pose2D(tf.transform.translation.x, tf.transform.translation.y,
                          quaternion_to_yaw(q.x, q.y, q.z, q.w))
            laser_track.append((pose.x_m, pose.y_m))
            if data.num_scans % scan_stride == 0:
                pts, _ = scan_to_points(msg.ranges, msg.angle_min, msg.angle_increment,
                                        msg.range_min, msg.range_max)
                hits.append(pose.apply(pts))
            data.num_scans += 1
            data.last_laser_pose = (pose.x_m, pose.y_m, pose.yaw_rad)
    data.hit_points_m = np.concatenate(hits) if hits else np.zeros((0, 2))
    data.laser_track_m = np.array(laser_track).reshape(-1, 2)
    return data


def _as_transform_stamped(raw):
    """Copy a bag's (dynamically generated) transform into a real ``TransformStamped``.

    tf2 type-checks its input; the classes rosbag builds from the bag's definitions fail that.
    """
    from geometry_msgs.msg import TransformStamped
    msg = TransformStamped()
    msg.header.stamp = raw.header.stamp
    msg.header.frame_id = raw.header.frame_id
    msg.child_frame_id = raw.child_frame_id
    for name in ("x", "y", "z"):
        setattr(msg.transform.translation, name, getattr(raw.transform.translation, name))
    for name in ("x", "y", "z", "w"):
        setattr(msg.transform.rotation, name, getattr(raw.transform.rotation, name))
    return msg


_SEGMENT_STYLE = {"kerb": ("dimgray", 2.0, "kerb"), "wall": ("black", 3.0, "wall / facade"),
                  "fence": ("saddlebrown", 1.5, "fence"), "other": ("gray", 1.5, "static segment")}


def render(data, output_png, dpi=130, margin_m=2.0):
    """Draw ``data`` into ``output_png``.

    :return: the output path.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    fig, ax = plt.subplots(figsize=(11, 7))
    labelled = set()

    def once(label):
        if label in labelled:
            return None
        labelled.add(label)
        return label

    for seg in data.world.segments:
        colour, width, label = _SEGMENT_STYLE.get(seg.kind, _SEGMENT_STYLE["other"])
        ax.plot([seg.x1_m, seg.x2_m], [seg.y1_m, seg.y2_m], color=colour, linewidth=width,
                solid_capstyle="butt", label=once(label), zorder=2)
    for pole in data.world.poles:
        ax.add_patch(plt.Circle((pole.x_m, pole.y_m), max(pole.radius_m, 0.06), color="black",
                                zorder=3, label=once("pole / bollard")))

    if len(data.hit_points_m):
        ax.scatter(data.hit_points_m[:, 0], data.hit_points_m[:, 1], s=1.5, color="red",
                   alpha=0.35, linewidths=0, zorder=4)
        # Proxy so the legend shows a visible dot rather than the 1.5 pt marker.
        ax.plot([], [], ".", color="red", markersize=8,
                label="lidar hits (%d points)" % len(data.hit_points_m))

    # tab10 without its red, which is the colour of the lidar hits.
    colours = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 4, 5, 6, 7, 8, 9)]
    for n, track in enumerate(sorted(data.tracks.values(), key=lambda tr: tr.id)):
        xy = np.asarray(track.xy_m, dtype=float).reshape(-1, 2)
        if not len(xy):
            continue
        colour = colours[n % len(colours)]
        walked = any(track.moving)
        label = "ped %d %s%s" % (track.id, "walking" if walked else "standing",
                                 " (group: %s)" % track.group if track.group else "")
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.8, zorder=5, label=label)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=colour, markersize=4, zorder=6)
        a, b, yaw = track.footprint
        ax.add_patch(Ellipse((xy[-1, 0], xy[-1, 1]), 2 * a, 2 * b, angle=math.degrees(yaw),
                             fill=False, edgecolor=colour, linewidth=1.5, zorder=6))
        if walked and len(xy) > 1:
            ax.annotate("", xy=xy[-1], xytext=xy[max(0, len(xy) - 5)],
                        arrowprops=dict(arrowstyle="->", color=colour), zorder=6)

    if len(data.laser_track_m):
        ax.plot(data.laser_track_m[:, 0], data.laser_track_m[:, 1], "--", color="tab:blue",
                linewidth=1.2, zorder=5, label="laser (ego) track")
    if data.last_laser_pose is not None:
        x, y, yaw = data.last_laser_pose
        ax.plot(x, y, marker=(3, 0, math.degrees(yaw) - 90.0), markersize=12, color="tab:blue",
                zorder=7, linestyle="none", label="laser, last pose")

    extent = [data.hit_points_m] if len(data.hit_points_m) else []
    extent += [np.asarray(t.xy_m, dtype=float).reshape(-1, 2) for t in data.tracks.values()]
    extent.append(data.laser_track_m)
    pts = np.concatenate([e for e in extent if len(e)] or [np.zeros((1, 2))])
    ax.set_xlim(pts[:, 0].min() - margin_m, pts[:, 0].max() + margin_m)
    ax.set_ylim(pts[:, 1].min() - margin_m, pts[:, 1].max() + margin_m)
    ax.set_aspect("equal")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_xlabel("x [m] (map)")
    ax.set_ylabel("y [m] (map)")
    ax.set_title("%s -- %d scans" % (data.title, data.num_scans))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(output_png, dpi=dpi)
    plt.close(fig)
    return output_png


def main(argv=None):
    """Command line of ``scripts/render_topview``."""
    import argparse
    parser = argparse.ArgumentParser(
        description="Render a top view PNG of a scenario_node bag (or of a scenario run directly).")
    parser.add_argument("bag", help="recorded bag, or '-' to simulate --scenario directly")
    parser.add_argument("output_png", help="PNG file to write")
    parser.add_argument("--scenario", help="scenario name or YAML path (draws its static world)")
    parser.add_argument("--scan-stride", type=int, default=5,
                        help="draw the hits of every N-th scan (default 5)")
    parser.add_argument("--map-frame", default="map")
    args = parser.parse_args(argv)
    from .scenario import load_scenario
    scenario = load_scenario(args.scenario) if args.scenario else None
    if args.bag == "-":
        if scenario is None:
            parser.error("'-' needs --scenario")
        data = data_from_simulation(scenario, scan_stride=args.scan_stride)
    else:
        data = data_from_bag(args.bag, scenario.world if scenario else None,
                             map_frame=args.map_frame, scan_stride=args.scan_stride)
        if scenario:
            data.title = "scenario %s (bag %s)" % (scenario.name, args.bag.rsplit("/", 1)[-1])
    render(data, args.output_png)
    print("wrote %s (%d scans, %d hit points, %d pedestrians)"
          % (args.output_png, data.num_scans, len(data.hit_points_m), len(data.tracks)))
    return 0

"""Evaluates a recorded demo bag: the dynamic grid against the simulator's ground truth.

For every published ``prob_grid`` the ground truth of the same stamp is looked up, and:

* a pedestrian *visible* in a scan (at least one echo within 5 cm of its outline) counts as
  *detected* when a cell within ``radius + 0.1 m`` of it has total band 100; occluded pedestrians
  are left out;
* a *false dynamic cell* is a ``dynamic_grid`` cell of band >= 70 farther than 0.5 m from every
  pedestrian (its centre from the pedestrian's radius); issue 17's stricter measure counts the
  cells farther than 0.3 m from every pedestrian's outline as a fraction of all band >= 70 dynamic
  cells, and, given the scenario (``--scenario``), those of them within one cell of static
  structure (a segment or pole of the scene's world).

Also renders the last total grid in the rviz costmap colours of the paper's Table 1.
Usage: ``grid_report BAG OUT_PREFIX [--scenario NAME]`` writes ``OUT_PREFIX_grid.png`` and ``OUT_PREFIX_metrics.json``.
"""
import argparse
import json
import sys

import numpy as np

#: rviz "costmap" colour scheme for the Table 1 values (RGB 0..1); 0 = background.
BAND_COLOURS = {-1: (0.44, 0.54, 0.54), 0: (1.0, 1.0, 1.0), 20: (0.0, 0.2, 1.0),
                40: (0.55, 0.1, 0.9), 70: (0.95, 0.05, 0.1), 100: (1.0, 0.0, 1.0)}


def _grid(msg):
    return np.asarray(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)


def _cell_centres(info):
    xs = info.origin.position.x + (np.arange(info.width) + 0.5) * info.resolution
    ys = info.origin.position.y + (np.arange(info.height) + 0.5) * info.resolution
    return np.meshgrid(xs, ys)


class _ScanInMap:
    """One recorded scan with the laser's pose in map."""

    def __init__(self, pose, msg):
        self.pose, self.msg = pose, msg
        self.ranges = np.asarray(msg.ranges, dtype=float)
        self.angles = msg.angle_min + msg.angle_increment * np.arange(self.ranges.size)

    def echoes(self):
        """``(N, 2)`` echo points in map."""
        r, a, m = self.ranges, self.angles, self.msg
        ok = np.isfinite(r) & (r >= m.range_min) & (r < m.range_max)
        return self.pose.apply(np.stack((r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])), -1))

    def sees(self, points, tolerance_m=0.05):
        """Whether the two beams on either side of each map point's bearing both reach it (end at
        it or beyond; no return counts as reaching ``range_max``): the scan observes the point now,
        not a shadow's edge that one of them passes."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        dx, dy = points[:, 0] - self.pose.x_m, points[:, 1] - self.pose.y_m
        bearing = np.arctan2(dy, dx) - self.pose.yaw_rad
        bearing = (bearing + np.pi) % (2.0 * np.pi) - np.pi
        m = self.msg
        r_all = np.where(np.isposinf(self.ranges) | (self.ranges >= m.range_max), m.range_max, self.ranges)
        below = np.floor((bearing - m.angle_min) / m.angle_increment).astype(int)
        seen = np.ones(len(points), dtype=bool)
        for index in (below, below + 1):
            inside = (index >= 0) & (index < r_all.size)
            r = r_all[np.clip(index, 0, r_all.size - 1)]
            seen &= inside & np.isfinite(r) & (r >= np.hypot(dx, dy) - tolerance_m)
        return seen


def _scans_in_map(bag):
    """{stamp_ns: _ScanInMap} for every scan whose laser pose is in the bag's tf."""
    import rospy
    import tf2_py
    from v2x_perception.sim.geometry import Pose2D
    from v2x_perception.v2x.objects import quaternion_to_yaw
    from v2x_perception.sim.topview import _as_transform_stamped

    buffer = tf2_py.BufferCore(rospy.Duration(1.0e6))
    for topic, msg, _ in bag.read_messages(topics=["/tf", "/tf_static"]):
        for raw in msg.transforms:
            if topic == "/tf_static":
                buffer.set_transform_static(_as_transform_stamped(raw), "bag")
            else:
                buffer.set_transform(_as_transform_stamped(raw), "bag")
    scans = {}
    for _, msg, _ in bag.read_messages(topics=["/scan"]):
        try:
            tf = buffer.lookup_transform_core("map", msg.header.frame_id, msg.header.stamp)
        except tf2_py.TransformException:
            continue
        q = tf.transform.rotation
        pose = Pose2D(tf.transform.translation.x, tf.transform.translation.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
        scans[msg.header.stamp.to_nsec()] = _ScanInMap(pose, msg)
    return scans


#: Issue 17: a band >= 70 dynamic cell farther than this from every pedestrian's outline is false.
FAR_FROM_MOVERS_M = 0.3


def _near_structure(points, world, within_m):
    """Whether each point lies within ``within_m`` of the world's segments or pole surfaces."""
    from v2x_perception.sim.geometry import distance_to_boundaries

    if world is None or not len(points):
        return np.zeros(len(points), dtype=bool)
    return distance_to_boundaries(points, world.segment_array(), world.pole_array()) <= within_m


def evaluate(bag_path, world=None):
    """Metrics of a demo bag; ``world`` (the scenario's static world) adds the on-structure count."""
    import rosbag

    truth, prob, dyn = {}, [], {}
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, _ in bag.read_messages(topics=["/ground_truth", "/prob_grid", "/dynamic_grid"]):
            stamp = msg.header.stamp.to_nsec()
            if topic == "/ground_truth":
                truth[stamp] = msg
            elif topic == "/prob_grid":
                prob.append(msg)
            else:
                dyn[stamp] = msg
        scans_in_map = _scans_in_map(bag)
    scans = len(scans_in_map)
    if not prob:
        raise RuntimeError("%s holds no /prob_grid: did the grid nodelet run?" % bag_path)
    gx = gy = geometry = None
    seen = {"walking": [0, 0], "standing": [0, 0]}
    visible_at = {}
    false_cells = []
    dyn_cells = far_cells = on_structure = 0
    in_view_cells = in_view_far_cells = 0
    for index, msg in enumerate(prob):
        gt = truth.get(msg.header.stamp.to_nsec())
        scan = scans_in_map.get(msg.header.stamp.to_nsec())
        if gt is None or scan is None:
            continue
        echoes = scan.echoes()
        key = (msg.info.origin.position.x, msg.info.origin.position.y, msg.info.width, msg.info.height)
        if key != geometry:  # the first grid, or a rolling window that moved
            geometry = key
            gx, gy = _cell_centres(msg.info)
        total = _grid(msg)
        near_any = np.zeros(total.shape, dtype=bool)
        for p in gt.pedestrians:
            radius = max(p.radius, p.semi_axis_x, p.semi_axis_y)
            d2 = (gx - p.position.x) ** 2 + (gy - p.position.y) ** 2
            near = d2 <= (radius + 0.1) ** 2
            near_any |= d2 <= (radius + 0.5) ** 2
            dist = np.hypot(echoes[:, 0] - p.position.x, echoes[:, 1] - p.position.y) if len(echoes) else np.zeros(0)
            if not np.any(dist <= radius + 0.05):
                continue  # no echo on it in this scan: occluded, not counted
            group = "walking" if p.moving else "standing"
            visible_at[index] = visible_at.get(index, 0) + (2 if p.moving else 1)
            seen[group][1] += 1
            seen[group][0] += int(np.any(total[near] == 100))
        d = dyn.get(msg.header.stamp.to_nsec())
        if d is not None:
            high = _grid(d) >= 70
            false_cells.append(int(np.count_nonzero(high & ~near_any)))
            ys, xs = np.nonzero(high)
            cells_xy = np.stack((gx[ys, xs], gy[ys, xs]), -1)
            clearance = np.full(len(cells_xy), np.inf)
            for p in gt.pedestrians:
                radius = max(p.radius, p.semi_axis_x, p.semi_axis_y)
                clearance = np.minimum(clearance, np.hypot(cells_xy[:, 0] - p.position.x,
                                                           cells_xy[:, 1] - p.position.y) - radius)
            far = clearance > FAR_FROM_MOVERS_M
            dyn_cells += len(cells_xy)
            far_cells += int(np.count_nonzero(far))
            on_structure += int(np.count_nonzero(_near_structure(cells_xy[far], world, d.info.resolution)))
            in_view = scan.sees(cells_xy)
            in_view_cells += int(np.count_nonzero(in_view))
            in_view_far_cells += int(np.count_nonzero(in_view & far))
    metrics = {
        "scans": scans,
        "grids": len(prob),
        # None where the scene has no such pedestrian in view.
        "walking_detection_rate": seen["walking"][0] / seen["walking"][1] if seen["walking"][1] else None,
        "standing_detection_rate": seen["standing"][0] / seen["standing"][1] if seen["standing"][1] else None,
        "pedestrian_observations": {k: v[1] for k, v in seen.items()},
        "false_dynamic_cells_per_grid_mean": float(np.mean(false_cells)) if false_cells else 0.0,
        "false_dynamic_cells_per_grid_max": int(np.max(false_cells)) if false_cells else 0,
        "dynamic_cells_band70": dyn_cells,
        "dynamic_cells_far_from_movers_fraction": far_cells / dyn_cells if dyn_cells else 0.0,
        # False motion against what the scan sees now: of the band >= 70 dynamic cells its beams
        # reach (both beams beside the cell's bearing), those far from every pedestrian (the rest of the far cells are memory: out of the
        # field of view or in a shadow, decaying).
        "dynamic_cells_in_view": in_view_cells,
        "false_motion_in_view_fraction": in_view_far_cells / in_view_cells if in_view_cells else 0.0,
        # None without the scenario's world.
        "dynamic_cells_far_from_movers_on_structure": on_structure if world is not None else None,
    }
    # Rendered: the grid with the most pedestrians visible (the scene in action), else the last.
    best = max(visible_at, key=visible_at.get) if visible_at else len(prob) - 1
    return metrics, prob[best], truth.get(prob[best].header.stamp.to_nsec())


def render(grid_msg, gt_msg, png_path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Patch

    g = _grid(grid_msg)
    rgb = np.ones(g.shape + (3,))
    for value, colour in BAND_COLOURS.items():
        rgb[g == value] = colour
    info = grid_msg.info
    extent = [info.origin.position.x, info.origin.position.x + info.width * info.resolution,
              info.origin.position.y, info.origin.position.y + info.height * info.resolution]
    fig, ax = plt.subplots(figsize=(10, 5.5))
    ax.imshow(rgb, origin="lower", extent=extent, interpolation="nearest")
    if gt_msg is not None:
        for p in gt_msg.pedestrians:
            r = max(p.radius, p.semi_axis_x, p.semi_axis_y)
            ax.add_patch(Circle((p.position.x, p.position.y), r, fill=False,
                                ec="green" if p.moving else "orange", lw=0.6, ls="--"))
    handles = [Patch(color=BAND_COLOURS[v], label=l) for v, l in
               [(100, "100: 0.75-1.0"), (70, "70: 0.4-0.75"), (40, "40: 0.2-0.4"), (20, "20: 0.1-0.2"),
                (-1, "-1: unknown")]]
    handles += [Patch(fill=False, ec="green", label="walking (truth)"),
                Patch(fill=False, ec="orange", label="standing (truth)")]
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    ax.set_xlabel("x [m] (map)")
    ax.set_ylabel("y [m] (map)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(png_path, dpi=160)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag")
    parser.add_argument("out_prefix")
    parser.add_argument("--scenario", help="scenario name or YAML path (counts false motion on its static world)")
    args = parser.parse_args(argv)
    world = None
    if args.scenario:
        from v2x_perception.sim.scenario import load_scenario
        world = load_scenario(args.scenario).world
    metrics, last, gt = evaluate(args.bag, world)
    render(last, gt, args.out_prefix + "_grid.png",
           "Total occupancy P_O = P_O,s + P_O,d at t = %.1f s (Table 1 bands)" % last.header.stamp.to_sec())
    with open(args.out_prefix + "_metrics.json", "w") as f:
        json.dump(metrics, f, indent=2)
    for key, value in metrics.items():
        print("  %-36s %s" % (key, value))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Evaluates a recorded demo bag: the dynamic grid against the simulator's ground truth.

For every published ``prob_grid`` the ground truth of the same stamp is looked up, and:

* a pedestrian *visible* in a scan (at least one echo within 5 cm of its outline) counts as
  *detected* when a cell within ``radius + 0.1 m`` of it has total band 100; occluded pedestrians
  are left out;
* a *false dynamic cell* is a ``dynamic_grid`` cell of band >= 70 farther than 0.5 m from every
  pedestrian.

Also renders the last total grid in the rviz costmap colours of the paper's Table 1.
Usage: ``grid_report BAG OUT_PREFIX`` writes ``OUT_PREFIX_grid.png`` and ``OUT_PREFIX_metrics.json``.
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


def _echoes_in_map(bag):
    """{stamp_ns: (N, 2) echo points in map} for every scan whose laser pose is in the bag's tf."""
    import rospy
    import tf2_py
    from v2x_perception.sim.geometry import Pose2D, yaw_from_quaternion
    from v2x_perception.sim.topview import _as_transform_stamped

    buffer = tf2_py.BufferCore(rospy.Duration(1.0e6))
    for topic, msg, _ in bag.read_messages(topics=["/tf", "/tf_static"]):
        for raw in msg.transforms:
            if topic == "/tf_static":
                buffer.set_transform_static(_as_transform_stamped(raw), "bag")
            else:
                buffer.set_transform(_as_transform_stamped(raw), "bag")
    echoes = {}
    for _, msg, _ in bag.read_messages(topics=["/scan"]):
        try:
            tf = buffer.lookup_transform_core("map", msg.header.frame_id, msg.header.stamp)
        except tf2_py.TransformException:
            continue
        q = tf.transform.rotation
        pose = Pose2D(tf.transform.translation.x, tf.transform.translation.y, yaw_from_quaternion(q.x, q.y, q.z, q.w))
        r = np.asarray(msg.ranges, dtype=float)
        a = msg.angle_min + msg.angle_increment * np.arange(r.size)
        ok = np.isfinite(r) & (r >= msg.range_min) & (r < msg.range_max)
        echoes[msg.header.stamp.to_nsec()] = pose.apply(np.stack((r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])), -1))
    return echoes


def evaluate(bag_path):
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
        echoes = _echoes_in_map(bag)
    scans = len(echoes)
    if not prob:
        raise RuntimeError("%s holds no /prob_grid: did the grid nodelet run?" % bag_path)
    gx = gy = None
    seen = {"walking": [0, 0], "standing": [0, 0]}
    visible_at = {}
    false_cells = []
    for index, msg in enumerate(prob):
        gt = truth.get(msg.header.stamp.to_nsec())
        pts = echoes.get(msg.header.stamp.to_nsec())
        if gt is None or pts is None:
            continue
        if gx is None:
            gx, gy = _cell_centres(msg.info)
        total = _grid(msg)
        near_any = np.zeros(total.shape, dtype=bool)
        for p in gt.pedestrians:
            radius = max(p.radius, p.semi_axis_x, p.semi_axis_y)
            d2 = (gx - p.position.x) ** 2 + (gy - p.position.y) ** 2
            near = d2 <= (radius + 0.1) ** 2
            near_any |= d2 <= (radius + 0.5) ** 2
            dist = np.hypot(pts[:, 0] - p.position.x, pts[:, 1] - p.position.y) if len(pts) else np.zeros(0)
            if not np.any(dist <= radius + 0.05):
                continue  # no echo on it in this scan: occluded, not counted
            group = "walking" if p.moving else "standing"
            visible_at[index] = visible_at.get(index, 0) + (2 if p.moving else 1)
            seen[group][1] += 1
            seen[group][0] += int(np.any(total[near] == 100))
        d = dyn.get(msg.header.stamp.to_nsec())
        if d is not None:
            false_cells.append(int(np.count_nonzero((_grid(d) >= 70) & ~near_any)))
    metrics = {
        "scans": scans,
        "grids": len(prob),
        # None where the scene has no such pedestrian in view.
        "walking_detection_rate": seen["walking"][0] / seen["walking"][1] if seen["walking"][1] else None,
        "standing_detection_rate": seen["standing"][0] / seen["standing"][1] if seen["standing"][1] else None,
        "pedestrian_observations": {k: v[1] for k, v in seen.items()},
        "false_dynamic_cells_per_grid_mean": float(np.mean(false_cells)) if false_cells else 0.0,
        "false_dynamic_cells_per_grid_max": int(np.max(false_cells)) if false_cells else 0,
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
    args = parser.parse_args(argv)
    metrics, last, gt = evaluate(args.bag)
    render(last, gt, args.out_prefix + "_grid.png",
           "Total occupancy P_O = P_O,s + P_O,d at t = %.1f s (Table 1 bands)" % last.header.stamp.to_sec())
    with open(args.out_prefix + "_metrics.json", "w") as f:
        json.dump(metrics, f, indent=2)
    for key, value in metrics.items():
        print("  %-36s %s" % (key, value))
    return 0


if __name__ == "__main__":
    sys.exit(main())

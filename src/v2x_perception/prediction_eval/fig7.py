"""The paper's Fig. 7 from real output: the predicted occupancy of one prediction in (X, Y, t).

Reads a demo bag of the paper's scene (``scenarios/paper_prediction.yaml``: one pedestrian at
0.1 m/s in +Y) with the ``/prediction_eval/{tracked,paper_exact}/predicted_occupancy`` of
``launch/prediction_eval.launch`` (dynamic layer only), picks one prediction (t0) and draws every
horizon's cells of band >= 20 at height t, coloured as rviz's costmap scheme shows the paper's
Table 1 (20 blue, 40 purple, 70 red, 100 pink), one panel per model, with the true path of the
pedestrian over the same 30 s (black). matplotlib, Agg backend.
"""

import argparse
import struct
import sys

import numpy as np

from v2x_perception.grid_report import BAND_COLOURS

from .evaluation import TOPIC_PREDICTION, TOPIC_TRACKS, _Stamped, _confirmed

PANELS = (("tracked", "this model (mode tracked)"), ("paper_exact", "the paper's model (mode paper_exact)"))


def _stamp_of_raw(buf):
    """header.stamp [ns] of a serialised message that starts with a std_msgs/Header."""
    _, secs, nsecs = struct.unpack_from("<III", buf, 0)
    return secs * 1_000_000_000 + nsecs


def load(bag_path, t0_s=None, horizon_s=30.0):
    """``(t0_ns, {model: PredictedOccupancy}, truth list)`` for the chosen prediction.

    t0: the given scenario time ``t0_s`` (s after the first ground truth, nearest message), else
    the latest tracked prediction with a confirmed moving track whose t0 + ``horizon_s`` is inside
    the recording, else the latest with a confirmed track.
    """
    import rosbag
    truth, tracks = [], []
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, _ in bag.read_messages(topics=["/ground_truth", TOPIC_TRACKS % "tracked"]):
            (truth if topic == "/ground_truth" else tracks).append((msg.header.stamp.to_nsec(), msg))
        if not truth or not tracks:
            raise RuntimeError("%s lacks /ground_truth or %s" % (bag_path, TOPIC_TRACKS % "tracked"))
        start, end = truth[0][0], truth[-1][0]
        if t0_s is not None:
            target = start + int(round(t0_s * 1e9))
            t0 = min(tracks, key=lambda kv: abs(kv[0] - target))[0]
        else:
            moving = [s for s, m in tracks if any(o.moving for o in _confirmed(m))]
            fits = [s for s in moving if s + int(horizon_s * 1e9) <= end]
            confirmed = [s for s, m in tracks if _confirmed(m)]
            pool = fits or moving or confirmed
            if not pool:
                raise RuntimeError("%s: no confirmed track in any prediction" % bag_path)
            t0 = pool[-1]
        chosen = {}
        topics = {TOPIC_PREDICTION % m: m for m, _ in PANELS}
        for topic, raw, _ in bag.read_messages(topics=list(topics), raw=True):
            if topics[topic] in chosen or abs(_stamp_of_raw(raw[1]) - t0) > 100_000_000:
                continue
            msg = raw[4]()
            msg.deserialize_numpy(raw[1], np)
            chosen[topics[topic]] = msg
    return t0, chosen, truth


def render(t0, chosen, truth, png_path, margin_m=0.5):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    truth_at = _Stamped(truth)
    start = truth[0][0]
    fig = plt.figure(figsize=(13, 6.5))
    boxes = []
    layers_of = {}
    for model, msg in chosen.items():
        info = msg.info
        n = info.width * info.height
        hz = np.asarray(msg.horizons_s, dtype=float)
        layers = np.asarray(msg.data).reshape(hz.size, info.height, info.width)
        layers_of[model] = (info, hz, layers)
        k, r, c = np.nonzero(layers >= 20)
        if r.size:
            boxes.append((c.min(), c.max(), r.min(), r.max(), info))
        del n
    if not boxes:
        raise RuntimeError("the chosen prediction has no cell of band >= 20")
    info = boxes[0][4]
    res, ox, oy = info.resolution, info.origin.position.x, info.origin.position.y
    x0 = ox + min(b[0] for b in boxes) * res - margin_m
    x1 = ox + (max(b[1] for b in boxes) + 1) * res + margin_m
    y0 = oy + min(b[2] for b in boxes) * res - margin_m
    y1 = oy + (max(b[3] for b in boxes) + 1) * res + margin_m
    for i, (model, title) in enumerate(PANELS):
        ax = fig.add_subplot(1, len(PANELS), i + 1, projection="3d")
        if model not in layers_of:
            ax.set_title(title + ": not in the bag")
            continue
        inf, hz, layers = layers_of[model]
        for value in (20, 40, 70, 100):
            k, r, c = np.nonzero(layers == value)
            ax.scatter(inf.origin.position.x + (c + 0.5) * res, inf.origin.position.y + (r + 0.5) * res, hz[k],
                       s=3 if value < 70 else 4, marker="s", color=BAND_COLOURS[value], alpha=0.35 if value < 70 else 0.8,
                       depthshade=False, linewidths=0)
        # True path of every pedestrian inside the box over the horizons.
        paths = {}
        for t in hz:
            gt = truth_at.get(t0 + int(round(t * 1e9)))
            if gt is None:
                continue
            for p in gt.pedestrians:
                paths.setdefault(p.id, []).append((p.position.x, p.position.y, t))
        for pid, pts in paths.items():
            pts = np.asarray(pts)
            inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
            if inside.any():
                ax.plot(pts[inside, 0], pts[inside, 1], pts[inside, 2], color="black", lw=1.2)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_zlim(0, hz.max())
        ax.set_xlabel("X [m]")
        ax.set_ylabel("Y [m]")
        ax.set_zlabel("t [s]")
        ax.set_title(title)
        ax.view_init(elev=18, azim=-60)
    handles = [Patch(color=BAND_COLOURS[v], label=l) for v, l in
               [(100, "100: 0.75-1.0"), (70, "70: 0.4-0.75"), (40, "40: 0.2-0.4"), (20, "20: 0.1-0.2")]]
    handles.append(plt.Line2D([], [], color="black", label="true path (ground truth)"))
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8)
    fig.suptitle("Predicted dynamic occupancy over 0..%.0f s from t0 = %.1f s (paper's Fig. 7: pedestrian "
                 "at 0.1 m/s in +Y), Table 1 colours" % (max(l[1].max() for l in layers_of.values()),
                                                        (t0 - start) * 1e-9))
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    fig.savefig(png_path, dpi=130)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description="The paper's Fig. 7 (X, Y, t) from a demo bag of the paper's scene.")
    parser.add_argument("bag")
    parser.add_argument("out_png")
    parser.add_argument("--t0", type=float, default=None,
                        help="scenario time of the prediction [s] (default: the latest with t0 + 30 s recorded)")
    args = parser.parse_args(argv)
    t0, chosen, truth = load(args.bag, args.t0)
    render(t0, chosen, truth, args.out_png)
    print("wrote %s (prediction at t0 = %.2f s, models: %s)"
          % (args.out_png, (t0 - truth[0][0]) * 1e-9, ", ".join(sorted(chosen))))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""prediction_report's bag evaluation (v2x_perception.prediction_eval.evaluation) on a hand-made bag.

One pedestrian (circle, r = 0.21 m) walks at 0.25 m/s in +x, exactly one 0.05 m cell per 0.2 s
update. The hand-made "tracked" prediction is the true future footprint at band 100 (read as
0.875), its track sits on the truth with the true velocity; the "paper_exact" prediction is empty;
the dynamic grid at t0 is the footprint at t0. So every score is known in closed form.
"""

import math

import numpy as np
import pytest

rosbag = pytest.importorskip("rosbag")
genpy = pytest.importorskip("genpy")
from geometry_msgs.msg import Point                                        # noqa: E402
from nav_msgs.msg import MapMetaData, OccupancyGrid                        # noqa: E402

from v2x_perception.msg import (GroundTruth, PedestrianState, PredictedOccupancy,  # noqa: E402
                                TrackedObject, TrackedObjectArray)
from v2x_perception.prediction_eval import evaluation as E                      # noqa: E402
from v2x_perception.sim.raster import GridGeometry, rasterise_circles      # noqa: E402

RES, W, H = 0.05, 60, 40
G = GridGeometry(RES, W, H)
SPEED = 0.25
X0, Y0, R = 0.525, 1.025, 0.21   # no cell centre exactly on the circle (float32 resolution)
T0S = [1.0 + 0.2 * i for i in range(11)]           # predictions at 1.0 .. 3.0 s
HORIZONS = list(range(0, 11))                      # 0 .. 10 s, as the nodelet's horizons_s


def x_at(t):
    return X0 + SPEED * (t - 1.0)


def footprint(t):
    return rasterise_circles(G, [[x_at(t), Y0, R]])


def _info():
    info = MapMetaData(resolution=RES, width=W, height=H)
    info.origin.orientation.w = 1.0
    return info


def _stamp(t):
    return genpy.Time.from_sec(round(t, 6))


def _write_bag(path):
    with rosbag.Bag(path, "w") as bag:
        for i in range(0, 41):                       # ground truth every 0.2 s, 1.0 .. 9.0 s
            t = 1.0 + 0.2 * i
            gt = GroundTruth()
            gt.header.stamp, gt.header.frame_id = _stamp(t), "map"
            p = PedestrianState(id=1, moving=True, shape=PedestrianState.SHAPE_CIRCLE, radius=R,
                                semi_axis_x=R, semi_axis_y=R, yaw=0.0)
            p.position.x, p.position.y = x_at(t), Y0
            p.velocity.x = SPEED
            gt.pedestrians = [p]
            bag.write("/ground_truth", gt, gt.header.stamp)
        for t0 in T0S:
            stamp = _stamp(t0)
            now = footprint(t0)
            dyn = OccupancyGrid(info=_info())
            dyn.header.stamp, dyn.header.frame_id = stamp, "map"
            dyn.data = list(np.where(now, 100, 0).astype(np.int8).ravel())
            bag.write("/dynamic_grid", dyn, stamp)
            for mode, layers in (("tracked", [np.where(footprint(t0 + h), 100, -1) for h in HORIZONS]),
                                 ("paper_exact", [np.full((H, W), -1) for _ in HORIZONS])):
                tracks = TrackedObjectArray()
                tracks.header = dyn.header
                o = TrackedObject(id=1, state=TrackedObject.STATE_CONFIRMED, speed=SPEED, heading=0.0, moving=True)
                o.position.x, o.position.y = x_at(t0), Y0
                o.velocity.x = SPEED
                rows, cols = np.nonzero(now)
                o.footprint_cells = [Point((c + 0.5) * RES, (r + 0.5) * RES, 0.0) for r, c in zip(rows, cols)]
                o.footprint_probabilities = [0.875] * len(rows)
                tracks.objects = [o]
                bag.write(E.TOPIC_TRACKS % mode, tracks, stamp)
                pred = PredictedOccupancy(info=_info(), horizons_s=[float(h) for h in HORIZONS])
                pred.header = dyn.header
                pred.mode = PredictedOccupancy.MODE_TRACKED if mode == "tracked" else PredictedOccupancy.MODE_PAPER_EXACT
                pred.data = list(np.concatenate([layer.astype(np.int8).ravel() for layer in layers]))
                bag.write(E.TOPIC_PREDICTION % mode, pred, stamp)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("bag") / "hand_made_prediction.bag")
    _write_bag(path)
    return E.evaluate(path, horizons_s=(1.0, 5.0, 30.0), heading_sigma_deg=0.0, cv_samples=4, seed=1)


def test_samples_are_the_predictions_with_truth_at_t0_plus_h(result):
    assert result["prediction_messages"] == len(T0S)
    assert result["results"]["1"]["tracked"]["samples"] == 11
    assert result["results"]["5"]["tracked"]["samples"] == 11       # t0 + 5 <= 8 s <= 9 s
    assert result["results"]["30"]["tracked"]["samples"] == 0       # no 30 s layer in the messages
    assert result["missing_messages"] == {"ground_truth": 0, "tracked_predictions": 0, "paper_exact_predictions": 0}


@pytest.mark.parametrize("h", ["1", "5"])
def test_exact_future_footprint_scores(result, h):
    s = result["results"][h]["tracked"]
    n_truth = int(footprint(1.0).sum())
    assert s["soft_iou"] == pytest.approx(0.875)                    # 0.875 n / (0.875 n + n - 0.875 n)
    assert s["pr_auc"] == pytest.approx(1.0) and s["roc_auc"] == pytest.approx(1.0)
    assert s["brier"] == pytest.approx(n_truth * 0.125 ** 2 / (W * H))
    assert s["ade_m"] == pytest.approx(0.0, abs=1e-9) and s["fde_m"] == pytest.approx(0.0, abs=1e-9)
    rows = {r["lower"]: r for r in s["reliability"]}
    assert rows[0.75]["cells"] == 11 * n_truth and rows[0.75]["observed_frequency"] == 1.0


def test_empty_prediction_scores(result):
    s = result["results"]["5"]["paper_exact"]
    n_truth = int(footprint(1.0).sum())
    assert s["brier"] == pytest.approx(n_truth / (W * H))
    assert s["brier"] == pytest.approx(result["brier_empty_prediction"]["5"])
    assert s["soft_iou"] == 0.0 and s["roc_auc"] == 0.5
    # Its own track moves at the paper's 0.1 m/s in +Y: the error grows with the step.
    k = np.arange(1, 6)
    err = np.hypot(SPEED * k, 0.1 * k)
    assert s["ade_m"] == pytest.approx(err.mean()) and s["fde_m"] == pytest.approx(err[-1])


def test_baselines(result):
    # Zero heading noise: the CV footprint is moved by exactly v t (whole cells) onto the truth.
    cv = result["results"]["5"]["cv_heading"]
    assert cv["soft_iou"] == pytest.approx(0.875) and cv["ade_m"] == pytest.approx(0.0, abs=1e-9)
    still = result["results"]["5"]["nothing_moves"]
    assert still["soft_iou"] == 0.0                                 # 1.25 m away from the footprint
    assert still["ade_m"] == pytest.approx(SPEED * np.mean(np.arange(1, 6)))
    assert still["fde_m"] == pytest.approx(SPEED * 5)
    one = result["results"]["1"]["nothing_moves"]
    assert 0.0 < one["soft_iou"] < 0.875                            # 0.25 m shift, 0.21 m radius: overlap


def test_table_lists_every_model_and_horizon(result):
    table = E.format_table(result)
    rows = "\n".join(line for line in table.splitlines() if not line.startswith("h = "))
    for title in E.MODEL_TITLES.values():
        assert rows.count(title) == 3
    assert "Brier of an empty prediction" in table


def test_orderings_name_the_baselines_beaten(result):
    # The exact future footprint beats the empty paper-exact prediction, nothing-moves and the empty
    # prediction; the zero-noise CV baseline scores the same, which is no win.
    o = E.orderings(result)
    assert set(o) == {"1", "5"}                                     # 30 s: no samples
    assert o["5"]["beats"] == ["empty", "paper_exact", "nothing_moves"]
    assert o["5"]["not"] == ["cv_heading"]
    assert "h = 5 s: this model beats empty, paper exact, nothing moves; not CV, sampled heading" in E.format_table(result)


def test_orderings_leave_out_horizons_with_nothing_to_predict():
    # Every sample's truth empty (the pedestrian left): no ordering, not a loss to every baseline.
    def scores(brier, iou, empty_truth):
        return {"samples": 3, "samples_with_empty_truth": empty_truth, "brier": brier, "soft_iou": iou}
    result = {"brier_empty_prediction": {"5": 1e-4, "30": 0.0},
              "results": {"5": {m: scores(1e-4 if m == "tracked" else 2e-4, 0.5 if m == "tracked" else 0.1, 0)
                                for m in E.MODELS},
                          "30": {m: scores(0.0, None, 3) for m in E.MODELS}}}
    o = E.orderings(result)
    assert set(o) == {"5"}
    assert o["5"]["beats"] == ["paper_exact", "cv_heading", "nothing_moves"] and o["5"]["not"] == ["empty"]


def test_tracking_counts_updates_after_one_second_of_visibility(result):
    # Seen from t0 = 1.0 s: counted at 2.0 .. 3.0 s (6 updates), tracked exactly by one track.
    g = result["tracking"]["by_group"]["-"]
    assert g["frames"] == 6
    assert g["tracked_fraction"] == 1.0 and g["split_frames"] == 0
    assert g["speed_error_median_mps"] == pytest.approx(0.0, abs=1e-9)


def test_footprint_distance_of_circles_and_ellipses():
    c = PedestrianState(shape=PedestrianState.SHAPE_CIRCLE, radius=0.25)
    c.position.x, c.position.y = 1.0, 2.0
    assert E.footprint_distance(c, 1.1, 2.0) == 0.0                 # inside
    assert E.footprint_distance(c, 1.0, 2.75) == pytest.approx(0.5)
    e = PedestrianState(shape=PedestrianState.SHAPE_ELLIPSE, semi_axis_x=0.9, semi_axis_y=0.3,
                        yaw=math.pi / 2)                            # long axis along map y
    assert E.footprint_distance(e, 0.0, 1.0) == pytest.approx(0.1)  # 1.0 m along the long axis
    assert E.footprint_distance(e, 0.5, 0.0) == pytest.approx(0.2)  # 0.5 m across it

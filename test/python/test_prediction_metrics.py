"""Scores of predicted occupancy (v2x_perception.prediction_eval.metrics) on hand-made cases."""

import math

import numpy as np
import pytest

from v2x_perception.prediction_eval import metrics as M


def _case():
    truth = np.zeros((6, 8), dtype=bool)
    truth[2:4, 3:6] = True
    return truth


# --- perfect, inverted, constant -----------------------------------------------------------

def test_perfect_prediction_scores_perfectly():
    truth = _case()
    pred = truth.astype(float)
    assert M.brier_score(pred, truth) == 0.0
    assert M.soft_iou(pred, truth) == pytest.approx(1.0)
    assert M.pr_auc(pred, truth) == pytest.approx(1.0)
    assert M.roc_auc(pred, truth) == pytest.approx(1.0)


def test_inverted_prediction():
    truth = _case()
    pred = 1.0 - truth
    n, npos = truth.size, int(truth.sum())
    nneg = n - npos
    assert M.brier_score(pred, truth) == 1.0
    assert M.soft_iou(pred, truth) == 0.0
    assert M.roc_auc(pred, truth) == 0.0
    # Keras' interpolated PR-AUC of an inverted binary prediction: one interval from
    # (TP, P) = (npos, N) to (0, nneg) with slope 1: 1 - nneg / npos * ln(N / nneg).
    expected = 1.0 - nneg / npos * math.log(n / nneg)
    assert M.pr_auc(pred, truth) == pytest.approx(expected, abs=1e-12)
    assert M.pr_auc(pred, truth) < npos / n     # below the no-skill level (the prevalence)


def test_constant_prediction_is_no_skill():
    truth = _case()
    pred = np.full(truth.shape, 0.5)
    assert M.roc_auc(pred, truth) == 0.5
    assert M.pr_auc(pred, truth) == pytest.approx(truth.mean())
    assert M.brier_score(pred, truth) == pytest.approx(0.25)


def test_hand_computed_values():
    pred = np.array([0.5, 0.5, 0.0, 1.0])
    truth = np.array([1, 0, 0, 0], dtype=bool)
    assert M.brier_score(pred, truth) == pytest.approx((0.25 + 0.25 + 0.0 + 1.0) / 4)
    assert M.soft_iou(pred, truth) == pytest.approx(0.5 / (2.0 + 1.0 - 0.5))
    # ROC: the positive (0.5) is above the negatives 0.0 and tied with one 0.5, below 1.0.
    assert M.roc_auc(pred, truth) == pytest.approx((1 + 0.5 + 0) / 3)


def test_empty_truth_and_empty_prediction():
    z = np.zeros(10)
    assert M.soft_iou(z, z.astype(bool)) == 0.0          # Waymo: divide_no_nan
    assert M.pr_auc(z, z.astype(bool)) == 0.0
    assert math.isnan(M.roc_auc(z, z.astype(bool)))


def test_free_cells_equal_a_grid_padded_with_empty_cells():
    rng = np.random.default_rng(3)
    pred = M.quantize(rng.random(300) ** 3)
    truth = rng.random(300) < 0.2
    padded_p = np.concatenate((pred, np.zeros(5000)))
    padded_t = np.concatenate((truth, np.zeros(5000, dtype=bool)))
    assert M.brier_score(pred, truth, 5000) == pytest.approx(M.brier_score(padded_p, padded_t))
    assert M.pr_auc(pred, truth, free_cells=5000) == pytest.approx(M.pr_auc(padded_p, padded_t))
    assert M.roc_auc(pred, truth, 5000) == pytest.approx(M.roc_auc(padded_p, padded_t))
    a = M.Reliability().add(pred, truth, 5000)
    b = M.Reliability().add(padded_p, padded_t)
    assert a.table() == b.table() and a.ece() == b.ece()


def test_roc_auc_matches_pairwise_count():
    rng = np.random.default_rng(5)
    pred = np.round(rng.random(200), 1)
    truth = rng.random(200) < pred
    pos, neg = pred[truth], pred[~truth]
    pairs = (pos[:, None] > neg[None, :]).sum() + 0.5 * (pos[:, None] == neg[None, :]).sum()
    assert M.roc_auc(pred, truth) == pytest.approx(pairs / (pos.size * neg.size))


def test_pr_auc_uses_keras_thresholds():
    t = M.keras_thresholds(100)
    assert t.size == 100 and t[0] < 0.0 and t[-1] > 1.0
    assert t[1] == pytest.approx(1.0 / 99.0) and t[-2] == pytest.approx(98.0 / 99.0)
    # Two scores on the same side of every threshold are not told apart; across one they are.
    truth = np.array([1, 0], dtype=bool)
    assert M.pr_auc(np.array([0.505, 0.5]), truth) == pytest.approx(0.5)
    assert M.pr_auc(np.array([0.6, 0.5]), truth) == pytest.approx(1.0)


def test_inputs_are_checked():
    with pytest.raises(ValueError, match="cells"):
        M.brier_score(np.zeros(3), np.zeros(4, dtype=bool))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        M.soft_iou(np.array([1.5]), np.array([True]))


# --- calibration ---------------------------------------------------------------------------

def test_reliability_of_a_known_distribution():
    # 100 cells predicted 0.15 of which 15 occupied (calibrated), 100 predicted 0.875 of which 50
    # occupied (over-confident by 0.375), 800 predicted 0 and free.
    pred = np.concatenate((np.full(100, 0.15), np.full(100, 0.875), np.zeros(800)))
    truth = np.zeros(1000, dtype=bool)
    truth[:15] = True
    truth[100:150] = True
    rel = M.Reliability().add(pred, truth)
    rows = rel.table()
    assert [r["cells"] for r in rows] == [800, 100, 0, 0, 100]
    assert rows[1]["mean_predicted"] == pytest.approx(0.15) and rows[1]["observed_frequency"] == pytest.approx(0.15)
    assert rows[4]["observed_frequency"] == pytest.approx(0.5)
    assert rows[2]["mean_predicted"] is None
    assert rel.ece() == pytest.approx(100 * 0.375 / 1000)


def test_calibrated_random_predictions_have_small_ece():
    rng = np.random.default_rng(11)
    p = rng.random(200_000)
    outcome = rng.random(p.size) < p
    rel = M.Reliability(np.linspace(0.0, 1.0, 11)).add(p, outcome)
    assert rel.ece() < 0.01
    for row in rel.table():
        assert row["observed_frequency"] == pytest.approx(row["mean_predicted"], abs=0.01)
    # The same predictions against outcomes of p^2 are over-confident: ECE = E[p - p^2] = 1/6.
    rel2 = M.Reliability(np.linspace(0.0, 1.0, 11)).add(p, rng.random(p.size) < p ** 2)
    assert rel2.ece() == pytest.approx(1.0 / 6.0, abs=0.02)


def test_reliability_accumulates_and_checks_edges():
    rel = M.Reliability()
    rel.add(np.array([0.3]), np.array([True])).add(np.array([0.3]), np.array([False]))
    assert rel.table()[2]["observed_frequency"] == 0.5
    assert math.isnan(M.Reliability().ece())
    with pytest.raises(ValueError, match="ascending"):
        M.Reliability((0.0, 0.5, 0.5, 1.0))


# --- Table 1 -------------------------------------------------------------------------------

def test_band_values_read_back_as_band_centres():
    v = np.array([-1, 0, 20, 40, 70, 100], dtype=np.int8)
    np.testing.assert_allclose(M.band_probability(v), [0.0, 0.0, 0.15, 0.3, 0.575, 0.875])
    with pytest.raises(ValueError, match="Table 1"):
        M.band_probability(np.array([50], dtype=np.int8))
    with pytest.raises(ValueError, match="Table 1"):
        M.band_probability(np.array([-2], dtype=np.int8))


def test_quantize_uses_the_table1_edges():
    p = np.array([0.0, 0.0999, 0.1, 0.2, 0.3999, 0.4, 0.7499, 0.75, 1.0])
    np.testing.assert_allclose(M.quantize(p), [0, 0, 0.15, 0.3, 0.3, 0.575, 0.575, 0.875, 0.875])


# --- ADE / FDE -----------------------------------------------------------------------------

def test_displacement_errors():
    truth = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0]])
    assert M.displacement_errors(truth, truth) == (0.0, 0.0)
    standing = np.zeros((3, 2))
    ade, fde = M.displacement_errors(standing, truth)
    assert ade == pytest.approx(2.0) and fde == pytest.approx(3.0)
    # Two samples, one perfect and one standing: the expected errors are the means.
    ade, fde = M.displacement_errors(np.stack((truth, standing)), truth)
    assert ade == pytest.approx(1.0) and fde == pytest.approx(1.5)
    with pytest.raises(ValueError, match="match"):
        M.displacement_errors(np.zeros((2, 2)), truth)

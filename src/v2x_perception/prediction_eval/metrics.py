"""Scores of predicted occupancy grids and predicted positions (ROS-free, numpy only).

Every grid function takes ``pred`` (predicted occupancy probabilities in [0, 1]) and ``truth``
(the true future occupancy, boolean or 0/1) of the same shape; they are flattened. ``free_cells``
adds that many more cells with prediction 0 and truth free (a grid's empty rest), so a caller can
pass only the cells some model or the truth touches and still score the whole grid.

* :func:`brier_score`: mean of ``(pred - truth)^2`` over all cells (0 is perfect).
* :func:`soft_iou`: ``sum(p t) / (sum(p) + sum(t) - sum(p t))``, the Waymo Open Dataset
  occupancy and flow challenge's Soft-IoU (``occupancy_flow_metrics._compute_occupancy_soft_iou``;
  0 where the denominator is 0, like its ``divide_no_nan``).
* :func:`pr_auc`: the challenge's "AUC": the area under the precision-recall curve of
  ``tf.keras.metrics.AUC(num_thresholds=100, curve='PR', summation_method='interpolation')``,
  i.e. 98 thresholds evenly inside (0, 1) plus one below 0 and one above 1, a cell counting as
  predicted occupied where ``pred > threshold``, and Davis & Goadrich's interpolation between
  thresholds (Keras ``interpolate_pr_auc``).
* :func:`roc_auc`: the exact area under the ROC curve (Mann-Whitney U, ties counted half): 1 for a
  perfect ranking, 0.5 for a constant prediction, 0 for an inverted one.
* :class:`Reliability`: calibration: predicted-probability bins against the observed frequency of
  occupancy, and the expected calibration error ECE = sum_b n_b / N |mean pred_b - freq_b|.
* :func:`displacement_errors`: ADE / FDE of predicted positions.

Table 1 helpers: :func:`band_probability` reads the exported band values back as probabilities
(the centre of each band, as OccupancyPredictionNodelet reads its inputs) and :func:`quantize`
maps probabilities to those centres.
"""

import numpy as np

#: Lower edges of the Table 1 bands 20, 40, 70, 100 (a value below 0.1 is free, 0).
BAND_EDGES = (0.1, 0.2, 0.4, 0.75)
#: The Table 1 band values, and the probability each is read back as (the centre of the band).
BAND_VALUES = (0, 20, 40, 70, 100)
BAND_CENTRES = (0.0, 0.15, 0.3, 0.575, 0.875)
#: Bins of the reliability table: the Table 1 bands, [0, 0.1), [0.1, 0.2), ... [0.75, 1].
TABLE1_BIN_EDGES = (0.0, 0.1, 0.2, 0.4, 0.75, 1.0)

_CENTRE_OF_VALUE = np.zeros(256, dtype=np.float32)
_IS_VALUE = np.zeros(256, dtype=bool)
_IS_VALUE[0xFF] = True   # -1
for _v, _c in zip(BAND_VALUES, BAND_CENTRES):
    _CENTRE_OF_VALUE[_v & 0xFF] = _c
    _IS_VALUE[_v & 0xFF] = True


def band_probability(values):
    """Table 1 values (int8: -1, 0, 20, 40, 70, 100) -> probabilities (band centres).

    Unknown (-1) reads as 0: for a prediction of the dynamic layer alone it means "no object
    predicted here". Values that are no band (e.g. 50) raise ValueError.
    """
    v = np.asarray(values)
    if v.dtype.kind not in "iu":
        raise ValueError("Table 1 values are integers, got %s" % v.dtype)
    if v.dtype != np.int8 and v.size and (v.min() < -1 or v.max() > 100):
        raise ValueError("not a Table 1 value: %r" % (v.min() if v.min() < -1 else v.max(),))
    idx = v.view(np.uint8) if v.dtype == np.int8 else (v.astype(np.int16) & 0xFF)
    ok = _IS_VALUE[idx]
    if not ok.all():
        raise ValueError("not a Table 1 value: %r" % (v[~ok].flat[0],))
    return _CENTRE_OF_VALUE[idx]


def quantize(probabilities):
    """Probabilities -> the centre of their Table 1 band (below 0.1 -> 0), like the nodelets'
    exported layers read back with :func:`band_probability`."""
    p = np.asarray(probabilities, dtype=np.float64)
    return np.asarray(BAND_CENTRES, dtype=np.float32)[np.searchsorted(BAND_EDGES, p, side="right")]


def _flat(pred, truth):
    p = np.asarray(pred, dtype=np.float64).ravel()
    t = np.asarray(truth).ravel().astype(bool)
    if p.shape != t.shape:
        raise ValueError("pred has %d cells, truth %d" % (p.size, t.size))
    if p.size and (p.min() < 0.0 or p.max() > 1.0 or not np.isfinite(p).all()):
        raise ValueError("pred must lie in [0, 1]")
    return p, t


def _nonzero(p, t):
    """The cells with a prediction or an occupied truth, and the counts of the others (p = 0, free).

    Grids are mostly empty: the scores below work on the few non-zero cells and count the rest.
    """
    keep = (p > 0.0) | t
    return p[keep], t[keep], int(p.size - np.count_nonzero(keep))


def brier_score(pred, truth, free_cells=0):
    """Mean squared difference between predicted probability and outcome (0 = perfect)."""
    p, t = _flat(pred, truth)
    if not p.size + free_cells:
        return float("nan")
    pk, tk, _ = _nonzero(p, t)
    return float(np.sum((pk - tk) ** 2) / (p.size + free_cells))


def soft_iou(pred, truth):
    """Waymo occupancy-flow Soft-IoU; 0 when both are empty (divide_no_nan)."""
    p, t = _flat(pred, truth)
    inter = float(np.sum(p * t))
    union = float(np.sum(p)) + float(np.sum(t)) - inter
    return inter / union if union > 0.0 else 0.0


def keras_thresholds(num_thresholds=100):
    """The thresholds of ``tf.keras.metrics.AUC(num_thresholds)``, ascending."""
    eps = 1e-7
    inner = [(i + 1) * 1.0 / (num_thresholds - 1) for i in range(num_thresholds - 2)]
    return np.array([0.0 - eps] + inner + [1.0 + eps])


def confusion_at_thresholds(pred, truth, thresholds, free_cells=0):
    """``(tp, fp, fn)`` arrays: counts with ``pred > threshold`` taken as predicted occupied."""
    p, t = _flat(pred, truth)
    thresholds = np.asarray(thresholds, dtype=np.float64)
    pk, tk, free_zeros = _nonzero(p, t)
    # k = number of thresholds below p: p > thresholds[j] exactly for j < k.
    k = np.searchsorted(thresholds, pk, side="left")
    n = thresholds.size + 1
    pos_k = np.bincount(k[tk], minlength=n)
    neg_k = np.bincount(k[~tk], minlength=n)
    neg_k[np.searchsorted(thresholds, 0.0, side="left")] += free_zeros + free_cells
    # tp[j] = positives with k > j.
    tp = (pos_k.sum() - np.cumsum(pos_k))[:thresholds.size].astype(np.float64)
    fp = (neg_k.sum() - np.cumsum(neg_k))[:thresholds.size].astype(np.float64)
    return tp, fp, pos_k.sum() - tp


def interpolated_pr_auc(tp, fp, fn):
    """Keras ``AUC.interpolate_pr_auc`` on confusion counts at ascending thresholds."""
    def div_no_nan(a, b):
        a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
        out = np.zeros_like(a)
        np.divide(a, b, out=out, where=b != 0)
        return out
    dtp = tp[:-1] - tp[1:]
    p = tp + fp
    dp = p[:-1] - p[1:]
    slope = div_no_nan(dtp, np.maximum(dp, 0.0))
    intercept = tp[1:] - slope * p[1:]
    both = (p[:-1] > 0) & (p[1:] > 0)
    ratio = np.where(both, div_no_nan(p[:-1], np.maximum(p[1:], 0.0)), 1.0)
    ratio = np.where(ratio > 0, ratio, 1.0)
    inc = div_no_nan(slope * (dtp + intercept * np.log(ratio)), np.maximum(tp[1:] + fn[1:], 0.0))
    return float(np.sum(inc))


def pr_auc(pred, truth, num_thresholds=100, free_cells=0):
    """The Waymo occupancy-flow "AUC" (area under the interpolated precision-recall curve).

    0 when nothing is truly occupied (Keras' divide_no_nan); callers that average over samples
    should leave such samples out (see :mod:`.evaluation`).
    """
    tp, fp, fn = confusion_at_thresholds(pred, truth, keras_thresholds(num_thresholds), free_cells)
    return interpolated_pr_auc(tp, fp, fn)


def roc_auc(pred, truth, free_cells=0):
    """Exact ROC-AUC (probability that an occupied cell scores above a free one, ties 1/2).

    NaN if either class is absent.
    """
    p, t = _flat(pred, truth)
    n_pos = int(t.sum())
    n_neg = t.size + free_cells - n_pos
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    pk, tk, free_zeros = _nonzero(p, t)
    values, inverse = np.unique(np.concatenate((pk, [0.0])), return_inverse=True)
    pos_per_value = np.bincount(inverse[:-1], weights=tk.astype(float), minlength=values.size)
    neg_per_value = np.bincount(inverse[:-1], weights=(~tk).astype(float), minlength=values.size)
    neg_per_value[inverse[-1]] += free_zeros + free_cells
    neg_below = np.cumsum(neg_per_value) - neg_per_value
    u = float(np.sum(pos_per_value * (neg_below + 0.5 * neg_per_value)))
    return u / (n_pos * n_neg)


class Reliability:
    """Reliability table accumulated over many grids.

    :param edges: ascending bin edges covering [0, 1]; bin b is ``[edges[b], edges[b + 1])``,
        the last bin includes 1. Default: the Table 1 bands.
    """

    def __init__(self, edges=TABLE1_BIN_EDGES):
        self.edges = np.asarray(edges, dtype=np.float64)
        if self.edges.ndim != 1 or self.edges.size < 2 or np.any(np.diff(self.edges) <= 0):
            raise ValueError("edges must be strictly ascending, got %r" % (edges,))
        n = self.edges.size - 1
        self.count = np.zeros(n, dtype=np.int64)
        self.sum_pred = np.zeros(n)
        self.occupied = np.zeros(n, dtype=np.int64)

    def add(self, pred, truth, free_cells=0):
        p, t = _flat(pred, truth)
        p, t, free_zeros = _nonzero(p, t)
        b = np.clip(np.searchsorted(self.edges, p, side="right") - 1, 0, self.count.size - 1)
        zero_bin = int(np.clip(np.searchsorted(self.edges, 0.0, side="right") - 1, 0, self.count.size - 1))
        self.count[zero_bin] += free_zeros + free_cells
        self.count += np.bincount(b, minlength=self.count.size)
        self.sum_pred += np.bincount(b, weights=p, minlength=self.count.size)
        self.occupied += np.bincount(b, weights=t.astype(float), minlength=self.count.size).astype(np.int64)
        return self

    def table(self):
        """One dict per bin: lower, upper, cells, mean_predicted, observed_frequency (None if empty)."""
        rows = []
        for b in range(self.count.size):
            n = int(self.count[b])
            rows.append({"lower": float(self.edges[b]), "upper": float(self.edges[b + 1]), "cells": n,
                         "mean_predicted": float(self.sum_pred[b] / n) if n else None,
                         "observed_frequency": float(self.occupied[b] / n) if n else None})
        return rows

    def ece(self):
        """Expected calibration error (cell-weighted); NaN before any cell was added."""
        total = int(self.count.sum())
        if total == 0:
            return float("nan")
        nz = self.count > 0
        gap = np.abs(self.sum_pred[nz] / self.count[nz] - self.occupied[nz] / self.count[nz])
        return float(np.sum(self.count[nz] * gap) / total)


def displacement_errors(pred_xy, true_xy):
    """ADE and FDE [m] of predicted positions.

    :param pred_xy: ``(K, 2)`` predicted positions at K steps, or ``(S, K, 2)`` for S samples of
        a stochastic model (the errors are then averaged over the samples: expected ADE / FDE).
    :param true_xy: ``(K, 2)`` true positions at the same steps.
    :returns: ``(ade, fde)``: mean error over the K steps, error at the last step.
    """
    pred = np.asarray(pred_xy, dtype=np.float64)
    truth = np.asarray(true_xy, dtype=np.float64)
    if pred.ndim == 2:
        pred = pred[None]
    if pred.shape[1:] != truth.shape or truth.ndim != 2 or truth.shape[1] != 2 or truth.shape[0] == 0:
        raise ValueError("pred %s does not match truth %s" % (pred.shape, truth.shape))
    err = np.linalg.norm(pred - truth[None], axis=-1)
    return float(err.mean()), float(err[:, -1].mean())

"""Multi-vehicle object fusion at the RSU.

One cycle (:meth:`Fuser.fuse`):

1. **Time alignment.** Every station's objects are predicted to the common fusion stamp with
   the constant-velocity model (position covariance grows by ``vel_cov * dt^2``).
2. **Gating.** Candidate pairs come from a uniform grid of cells one pre-gate radius wide
   (radius bounded by the largest covariance so no pair inside the gate is missed; KD-trees
   where the grid does not apply); a pair is kept if both objects have the
   same class, come from different stations and their squared Mahalanobis distance
   ``d^T (P_i + P_j)^-1 d`` is below the chi-square quantile (2 dof, ``gate_probability``).
3. **Association.** Gated pairs form a graph; each connected component is one object, unless
   it holds two objects of one station (a station's own tracks are distinct objects, so they
   must never merge): there only mutual nearest neighbours per station pair stay linked, and
   what still holds a station twice is split greedily, closest pairs first, never joining
   two clusters that share a station. Equal distances are decided by the input rows (smaller
   row first), never by the order in which pairs were found. One pedestrian seen by two cars
   thus becomes one fused object, and no duplicate tracks arise (carma-platform's pain point
   #2266).
4. **Covariance Intersection.** The vehicles' errors are correlated (shared maps, GNSS, the
   same object seen from similar places), so their estimates are combined with CI,
   ``P^-1 = w P_a^-1 + (1-w) P_b^-1``, which is consistent for any unknown cross-correlation.
   ``w`` minimises the trace or the determinant of ``P``; for 2x2 matrices both optima are
   closed-form (roots of a quadratic), so CI is vectorised over all clusters. Clusters of more
   than two members are fused sequentially in (station, object id) order. Position and velocity
   are fused separately, each with its own ``w``.
5. **Stable ids.** A fused object keeps last cycle's id when one of its sources was part of that
   fused object (majority vote, vectorised with sorted int64 source keys); otherwise it takes the
   id of a vanished fused object of the same class within the gate (Hungarian assignment via
   ``scipy.optimize.linear_sum_assignment``); otherwise it gets a new id.

:class:`StationStore` keeps the latest list of each station and expires silent stations.
"""

import dataclasses
import math
from typing import Dict, List, Optional, Tuple

import numpy as np

from v2x_perception.v2x.batch import (EGO_OBJECT_ID, ObjectBatch, argsort_pairs,
                                      source_id_string, source_key)
from v2x_perception.v2x.objects import EgoState, ObjectClass, Sensor


def chi2_quantile_2dof(probability: float) -> float:
    """Chi-square quantile for 2 degrees of freedom (closed form: -2 ln(1 - p))."""
    if not 0.0 < probability < 1.0:
        raise ValueError('gate probability must be in (0, 1)')
    return -2.0 * math.log(1.0 - probability)


def _max_eig2(m):
    a, d, b = m[..., 0, 0], m[..., 1, 1], 0.5 * (m[..., 0, 1] + m[..., 1, 0])
    return 0.5 * (a + d) + np.sqrt(0.25 * (a - d) ** 2 + b * b)


def regularise(cov: np.ndarray, floor: float = 1e-6) -> np.ndarray:
    """Symmetrise 2x2 covariances and lift their smallest eigenvalue to ``floor`` (senders may
    send junk: NaN, asymmetric or indefinite matrices). Closed form, vectorised."""
    cov = np.array(cov, dtype=float)
    bad = ~np.isfinite(cov).all(axis=(-1, -2))
    if bad.any():
        cov[bad] = np.eye(2)
    off = 0.5 * (cov[..., 0, 1] + cov[..., 1, 0])
    cov[..., 0, 1] = cov[..., 1, 0] = off
    a, d = cov[..., 0, 0], cov[..., 1, 1]
    min_eig = 0.5 * (a + d) - np.sqrt(0.25 * (a - d) ** 2 + off * off)
    lift = np.maximum(floor - min_eig, 0.0)
    cov[..., 0, 0] += lift
    cov[..., 1, 1] += lift
    return cov


def mahalanobis2(xa, pa, xb, pb) -> np.ndarray:
    """Squared Mahalanobis distance of the difference of two estimates (vectorised; the 2x2
    inverse written out, which is several times faster than einsum over stacked inverses)."""
    d = np.asarray(xa, float) - np.asarray(xb, float)
    s = np.asarray(pa, float) + np.asarray(pb, float)
    a, b, c = s[..., 0, 0], 0.5 * (s[..., 0, 1] + s[..., 1, 0]), s[..., 1, 1]
    dx, dy = d[..., 0], d[..., 1]
    return (dx * dx * c - 2.0 * dx * dy * b + dy * dy * a) / (a * c - b * b)


def _sym_inv(p):
    """Components (a, b, c) of the inverse of symmetric 2x2 matrices [[a, b], [b, c]]."""
    p11, p12, p22 = p[..., 0, 0], 0.5 * (p[..., 0, 1] + p[..., 1, 0]), p[..., 1, 1]
    det = p11 * p22 - p12 * p12
    return p22 / det, -p12 / det, p11 / det


def _ci_weights(a, b, criterion):
    """Optimal w per element; a, b: information-matrix components (a11, a12, a22)."""
    d11, d12, d22 = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    # det M(w) = d0 + d1 w + d2 w^2, tr M(w) = t0 + t1 w, with M(w) = B + w (A - B).
    d0 = b[0] * b[2] - b[1] * b[1]
    d1 = b[0] * d22 + b[2] * d11 - 2.0 * b[1] * d12
    d2 = d11 * d22 - d12 * d12
    t0, t1 = b[0] + b[2], d11 + d22
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        if criterion == 'det':
            roots = [-d1 / (2.0 * d2)]
        elif criterion == 'trace':
            # d/dw (tr/det) = 0  <=>  qa w^2 + qb w + qc = 0
            qa, qb, qc = -t1 * d2, -2.0 * t0 * d2, t1 * d0 - t0 * d1
            disc = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
            small = np.abs(qa) <= 1e-15 * (np.abs(qb) + np.abs(qc) + 1e-300)
            lin = -qc / qb
            roots = [np.where(small, lin, (-qb + disc) / (2.0 * qa)),
                     np.where(small, lin, (-qb - disc) / (2.0 * qa))]
        else:
            raise ValueError("criterion must be 'trace' or 'det', got %r" % criterion)
        # 0.5 first: on ties (equal covariances: every w gives the same P) the symmetric weight
        # wins, so equally good sources count equally in the fused mean. The fixed candidates
        # stay scalars (broadcast: same values, fewer temporaries). Roots: NaN -> 0, clipped to
        # [0, 1] (+-inf -> 1 / 0).
        cands = [0.5, 0.0, 1.0]
        for r in roots:
            r = np.clip(r, 0.0, 1.0)
            cands.append(np.where(np.isnan(r), 0.0, r))
        best_w, best_cost = None, None
        for k, w in enumerate(cands):
            det_m = d0 + d1 * w + d2 * w * w
            cost = 1.0 / det_m if criterion == 'det' else (t0 + t1 * w) / det_m
            cost = np.where(det_m > 0, cost, np.inf)
            if k == 0:
                best_w, best_cost = np.full(np.shape(d0), w), cost * (1.0 - 1e-9)
            else:
                better = cost < best_cost
                best_w = np.where(better, w, best_w)
                best_cost = np.where(better, cost, best_cost)
    return best_w


def ci_omega(pa: np.ndarray, pb: np.ndarray, criterion: str = 'trace') -> np.ndarray:
    """CI weight(s) ``w`` in [0, 1] minimising trace or det of ``(w Pa^-1 + (1-w) Pb^-1)^-1``.

    With ``A = Pa^-1``, ``B = Pb^-1``, ``M(w) = B + w (A - B)``: ``det M`` is a quadratic
    ``d0 + d1 w + d2 w^2`` and ``tr M = t0 + t1 w``, and for 2x2 matrices
    ``det P = 1 / det M``, ``tr P = tr M / det M``; both optima are roots of quadratics,
    compared with the end points 0 and 1.
    """
    return _ci_weights(_sym_inv(np.asarray(pa, float)), _sym_inv(np.asarray(pb, float)),
                       criterion)


def _ci_components(xa, pa, xb, pb, criterion):
    """CI on component arrays: ``x = (x1, x2)``, ``p = (p11, p12, p22)`` of symmetric 2x2
    covariances, any (equal) shapes. Returns ``((x1, x2), (p11, p12, p22), w)``; the arithmetic
    of :func:`covariance_intersection`, without building (N, 2, 2) stacks."""
    a = _inv_sym_components(*pa)
    b = _inv_sym_components(*pb)
    w = _ci_weights(a, b, criterion)
    v = 1.0 - w
    i11, i12, i22 = w * a[0] + v * b[0], w * a[1] + v * b[1], w * a[2] + v * b[2]
    y1 = w * (a[0] * xa[0] + a[1] * xa[1]) + v * (b[0] * xb[0] + b[1] * xb[1])
    y2 = w * (a[1] * xa[0] + a[2] * xa[1]) + v * (b[1] * xb[0] + b[2] * xb[1])
    det = i11 * i22 - i12 * i12
    p11, p12, p22 = i22 / det, -i12 / det, i11 / det
    return (p11 * y1 + p12 * y2, p12 * y1 + p22 * y2), (p11, p12, p22), w


def _inv_sym_components(p11, p12, p22):
    """Inverse of [[p11, p12], [p12, p22]] as components (same arithmetic as :func:`_sym_inv`)."""
    det = p11 * p22 - p12 * p12
    return p22 / det, -p12 / det, p11 / det


def _sym_components(p):
    """(p11, p12, p22) of 2x2 matrices, the off-diagonal symmetrised as in :func:`_sym_inv`."""
    return p[..., 0, 0], 0.5 * (p[..., 0, 1] + p[..., 1, 0]), p[..., 1, 1]


def _cov_from_components(p11, p12, p22):
    out = np.empty(np.shape(p11) + (2, 2))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = p11, p12, p12, p22
    return out


def covariance_intersection(xa, pa, xb, pb, criterion: str = 'trace'):
    """Fuse two estimates with unknown correlation: (x, P, w), vectorised over leading axes.

    ``P^-1 = w Pa^-1 + (1-w) Pb^-1``, ``x = P (w Pa^-1 xa + (1-w) Pb^-1 xb)``; written out
    for 2x2 matrices (component arrays), which keeps the RSU's per-cycle CI in milliseconds.
    """
    xa, pa, xb, pb = (np.asarray(v, float) for v in (xa, pa, xb, pb))
    (x1, x2), (p11, p12, p22), w = _ci_components(
        (xa[..., 0], xa[..., 1]), _sym_components(pa), (xb[..., 0], xb[..., 1]),
        _sym_components(pb), criterion)
    x = np.stack([x1, x2], axis=-1)
    p = np.stack([np.stack([p11, p12], axis=-1), np.stack([p12, p22], axis=-1)], axis=-2)
    return x, p, w


def _clip_unit(r: np.ndarray) -> np.ndarray:
    """In place: ``np.clip(r, 0, 1)`` with NaN -> 0, bit for bit (as :func:`_ci_weights` treats
    its roots). fmax and fmin drop NaN and adding 0.0 turns -0.0 into 0.0, as clip does;
    np.clip branches per element, ~10x slower on random roots."""
    np.fmax(r, 0.0, out=r)
    np.fmin(r, 1.0, out=r)
    r += 0.0
    return r


def _ci_sequential(state: np.ndarray, later: np.ndarray, counts, criterion: str) -> None:
    """Fuse, in place, ``state[:, :, :m]`` with ``later``'s next ``m`` columns for each ``m``
    of ``counts`` in turn: one CI per column and step, :func:`_ci_components`' arithmetic
    operation by operation (bit-identical results), on (5, rows, columns) stacks of estimates
    ``(x1, x2, p11, p12, p22)``. What depends on the member alone (its information matrix and
    vector, the parts of the weight polynomials) is computed once for all steps."""
    if not len(counts):
        return
    if criterion not in ('trace', 'det'):
        raise ValueError("criterion must be 'trace' or 'det', got %r" % criterion)
    x1, x2, q11, q12, q22 = later
    det = q11 * q22 - q12 * q12
    info_0, info_1, info_2 = q22 / det, -q12 / det, q11 / det
    info_y1, info_y2 = info_0 * x1 + info_1 * x2, info_1 * x1 + info_2 * x2
    info_d0 = info_0 * info_2 - info_1 * info_1
    info_t0 = info_0 + info_2
    info_1x2, info_qb = 2.0 * info_1, -2.0 * info_t0
    trace = criterion == 'trace'
    # The cost at w = 0 is the member's own wherever d1, d2 (and t1) are finite: d1 * 0.0 and
    # the like are then zeros, which leave d0 and t0 as they are.
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        info_cost0 = np.where(info_d0 > 0, info_t0 / info_d0 if trace else 1.0 / info_d0,
                              np.inf)
    pos = 0
    for m in counts:
        cut = slice(pos, pos + m)
        pos += m
        x1, x2, p11, p12, p22 = state[:, :, :m]
        b0, b1, b2, d0, t0 = info_0[:, cut], info_1[:, cut], info_2[:, cut], info_d0[:, cut], \
            info_t0[:, cut]
        det = p11 * p22 - p12 * p12
        a0, a1, a2 = p22 / det, -p12 / det, p11 / det
        d11, d12, d22 = a0 - b0, a1 - b1, a2 - b2
        d1 = b0 * d22 + b2 * d11 - info_1x2[:, cut] * d12
        d2 = d11 * d22 - d12 * d12
        t1 = d11 + d22
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            if trace:
                qa, qb, qc = -t1 * d2, info_qb[:, cut] * d2, t1 * d0 - t0 * d1
                disc = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
                small = np.abs(qa) <= 1e-15 * (np.abs(qb) + np.abs(qc) + 1e-300)
                neg_qb = -qb
                roots = np.empty((2,) + d0.shape)
                np.add(neg_qb, disc, out=roots[0])
                np.subtract(neg_qb, disc, out=roots[1])
                roots /= 2.0 * qa
                if small.any():
                    np.copyto(roots, -qc / qb, where=small)
            else:
                roots = (-d1 / (2.0 * d2))[None]
            _clip_unit(roots)
            zeros_exact = np.isfinite(d1 + d2 + t1 if trace else d1 + d2).all()
            # Candidates 0.5 (first: it wins ties), 0, 1, the roots; a candidate replaces
            # the best so far if strictly better. A root clipped to 0 or 1 costs exactly what
            # that end point cost before it, so roots matter only where one lies in (0, 1).
            inner = tuple(r for r in roots if (r * (1.0 - r)).max() > 0)
            best_w = np.full(d0.shape, 0.5)
            for k, w in enumerate((0.5, 0.0, 1.0) + inner):
                if k == 1 and zeros_exact:
                    cost = info_cost0[:, cut]
                else:
                    if k == 2:  # d1 * 1.0 is d1 (and so on): the same values
                        det_m = d0 + d1 + d2
                        num = t0 + t1 if trace else None
                    else:
                        det_m = d0 + d1 * w + d2 * w * w
                        num = t0 + t1 * w if trace else None
                    cost = num / det_m if trace else 1.0 / det_m
                    positive = det_m > 0
                    if not positive.all():
                        cost = np.where(positive, cost, np.inf)
                if k == 0:
                    best_cost = cost * (1.0 - 1e-9)
                    # fmin keeps the best so far where a cost is NaN, as the strict "<" does,
                    # but it would replace a NaN best (there nothing may replace it).
                    nan_best = np.isnan(best_cost).any()
                    continue
                better = cost < best_cost
                # putmask and fmin: the selections of np.where, without its branches on
                # random masks (several times faster here).
                np.putmask(best_w, better, w)
                if nan_best:
                    np.putmask(best_cost, better, cost)
                else:
                    np.fmin(best_cost, cost, out=best_cost)
        w = best_w
        v = 1.0 - w
        i11, i12, i22 = w * a0 + v * b0, w * a1 + v * b1, w * a2 + v * b2
        y1 = w * (a0 * x1 + a1 * x2) + v * info_y1[:, cut]
        y2 = w * (a1 * x1 + a2 * x2) + v * info_y2[:, cut]
        det = i11 * i22 - i12 * i12
        np.divide(i22, det, out=p11)
        np.divide(-i12, det, out=p12)
        np.divide(i11, det, out=p22)
        np.add(p11 * y1, p12 * y2, out=x1)
        np.add(p12 * y1, p22 * y2, out=x2)


@dataclasses.dataclass
class FusionConfig:
    """:param gate_probability: chi-square gate (2 dof) of the Mahalanobis association test.
    :param ci_criterion: ``'trace'`` or ``'det'``, what CI's omega minimises.
    :param max_gate_distance_m: upper bound of the pre-gate radius (grid cell or KD-tree) [m].
    :param cov_floor: smallest covariance eigenvalue accepted from senders [m^2, (m/s)^2].
    :param max_prediction_s: objects older than this relative to the fusion stamp are not
        extrapolated further (their age is clamped) [s].
    """

    gate_probability: float = 0.9999
    ci_criterion: str = 'trace'
    max_gate_distance_m: float = 10.0
    cov_floor: float = 1e-4
    max_prediction_s: float = 2.0

    def __post_init__(self):
        # At start, so that a typo stops the node with its name instead of failing every cycle.
        if self.ci_criterion not in ('trace', 'det'):
            raise ValueError("fusion/ci_criterion must be 'trace' or 'det', got %r" % (self.ci_criterion,))
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError("fusion/gate_probability must lie in (0, 1), got %r" % (self.gate_probability,))
        for name in ('max_gate_distance_m', 'cov_floor', 'max_prediction_s'):
            if not getattr(self, name) > 0.0:
                raise ValueError("fusion/%s must be > 0, got %r" % (name, getattr(self, name)))


@dataclasses.dataclass
class FusedObjects:
    """Result of one fusion cycle (global frame).

    ``batch`` holds the fused states (``object_id`` = fused id, ``station`` = -1). The sources of
    fused object ``k`` are the input rows ``order[starts[k]:starts[k + 1]]``; their ids as
    strings come from :meth:`source_ids` (built only for the objects actually sent: building
    20,000 strings per cycle would cost more than the fusion itself).
    """

    batch: ObjectBatch
    order: np.ndarray
    starts: np.ndarray
    station: np.ndarray  # reporting station of each input row
    object_id: np.ndarray  # object id of each input row
    _cache: Dict[int, List[str]] = dataclasses.field(default_factory=dict)
    _where: Optional[np.ndarray] = None  # fused object of each input row, see fused_index()

    def __len__(self) -> int:
        return len(self.batch)

    def members(self, k: int) -> np.ndarray:
        end = self.starts[k + 1] if k + 1 < len(self.starts) else len(self.order)
        return self.order[self.starts[k]:end]

    def source_ids(self, index=None) -> List[List[str]]:
        """``"station:object"`` source ids of the fused objects at ``index`` (default: all)."""
        index = range(len(self.batch)) if index is None else index
        out = []
        for k in index:
            k = int(k)
            ids = self._cache.get(k)
            if ids is None:
                ids = [source_id_string(int(self.station[r]), int(self.object_id[r]))
                       for r in self.members(k)]
                self._cache[k] = ids
            out.append(ids)
        return out

    def fused_index(self) -> np.ndarray:
        """The fused object of each input row (computed once)."""
        if self._where is None:
            where = np.empty(len(self.order), dtype=np.int64)
            where[self.order] = np.repeat(np.arange(len(self.starts)),
                                          np.diff(np.r_[self.starts, len(self.order)]))
            self._where = where
        return self._where

    def contains_source(self, station_id: int, object_id: int) -> np.ndarray:
        """Boolean mask of the fused objects that have (station_id, object_id) as a source."""
        mask = np.zeros(len(self.batch), dtype=bool)
        rows = np.flatnonzero((self.station == station_id) & (self.object_id == object_id))
        if len(rows):
            mask[self.fused_index()[rows]] = True
        return mask

    def fused_with_source(self, object_id: int) -> Dict[int, np.ndarray]:
        """``{station: fused objects having (station, object_id) as a source}`` for every
        station, in one pass (e.g. each vehicle's own ego object: 100 ``contains_source``
        calls would scan all rows 100 times)."""
        rows = np.flatnonzero(self.object_id == object_id)
        out: Dict[int, List[int]] = {}
        for s, k in zip(self.station[rows].tolist(), self.fused_index()[rows].tolist()):
            out.setdefault(s, []).append(k)
        return {s: np.array(v, dtype=np.int64) for s, v in out.items()}


def _stable_argsort_small(v: np.ndarray) -> np.ndarray:
    """``np.argsort(v, kind='stable')`` for non-negative ints; below 2^16 numpy radix-sorts
    them in linear time (same permutation: a stable sort is unique)."""
    if len(v) and v.min() >= 0 and v.max() < 2 ** 16:
        v = v.astype(np.uint16)
    return np.argsort(v, kind='stable')


def _stable_key_order(keys: np.ndarray) -> np.ndarray:
    """``np.argsort(keys, kind='stable')`` for non-negative int64 keys: linear-time radix
    passes over their 16-bit digits (constant digits skipped; a stable sort is unique)."""
    if not len(keys) or keys.min() < 0:
        return np.argsort(keys, kind='stable')
    order = None
    for shift in (0, 16, 32, 48):
        digit = ((keys >> shift) & 0xFFFF).astype(np.uint16)
        if digit.min() == digit.max():
            continue
        order = np.argsort(digit, kind='stable') if order is None else \
            order[np.argsort(digit[order], kind='stable')]
    return np.arange(len(keys)) if order is None else order


def _dense_index(v: np.ndarray) -> np.ndarray:
    """``np.searchsorted(np.unique(v), v)`` (rank among the distinct values); linear time when
    ``v`` is already sorted (rows grouped by station, as :class:`StationStore` delivers them)."""
    if len(v) > 1 and bool((v[1:] >= v[:-1]).all()):
        return np.r_[0, np.cumsum(v[1:] != v[:-1])]
    return np.searchsorted(np.unique(v), v)


def _cluster_order(labels, station, object_id, key_order=None):
    """``np.lexsort((object_id, station, labels))``, computed faster: when the source keys
    (station, object id) fit :func:`source_key`'s int64 packing, the rows sorted stably by key
    are then sorted stably by label (ties keep (station, object id, row) order)."""
    n = len(labels)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if not (station.min() >= 0 and station.max() < 2 ** 31 and object_id.min() >= 0 and
            object_id.max() < 2 ** 32 and labels.min() >= 0):
        return np.lexsort((object_id, station, labels))
    if key_order is None:
        key_order = np.argsort(source_key(station, object_id), kind='stable')
    return key_order[_stable_argsort_small(labels[key_order])]


def _first_per_group(group: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Positions in ``order`` of the first element of each group (``group`` sorted by order)."""
    g = group[order]
    return order[np.r_[True, g[1:] != g[:-1]]] if len(g) else order


def _expand_ranges(owner: np.ndarray, start: np.ndarray, count: np.ndarray):
    """``(np.repeat(owner, count), concatenated aranges start[k] .. start[k] + count[k] - 1)``."""
    total = int(count.sum())
    begin = np.cumsum(count) - count  # where each range begins in the output
    return np.repeat(owner, count), np.arange(total) - np.repeat(begin - start, count)


def _grid_pairs(x: np.ndarray, y: np.ndarray, cls: np.ndarray, r: float):
    """All pairs of rows of one class within ``r``, by a uniform grid instead of a KD-tree.

    Returns ``(o, p, q, dx, dy)``: rows sorted by cell ``o``, each pair once as positions
    ``p, q`` in that order, ``dx = x[o[p]] - x[o[q]]`` (and dy); a pair is in iff
    ``dx * dx + dy * dy <= r * r``, cKDTree.query_pairs' own test. None (use the tree) if the
    coordinates are not finite or the grid would not fit int64 keys.
    """
    n = len(x)
    if n < 2 or not (r > 0 and np.isfinite(x).all() and np.isfinite(y).all()):
        return None
    # Cells a hair wider than r: two points within r are never two cells apart, whatever the
    # rounding of the cell coordinates.
    cell = r * (1.0 + 1e-6)
    fx = np.floor((x - x.min()) / cell)
    fy = np.floor((y - y.min()) / cell)
    c = cls - cls.min()
    if c.max() >= 64:  # sparse class values: one plane per class present
        c = np.unique(cls, return_inverse=True)[1]
    # Column 0 and w - 1 and row h - 1 stay empty, so neighbour keys never wrap to another row
    # or class.
    w, h, planes = int(fx.max()) + 3, int(fy.max()) + 2, int(c.max()) + 1
    if float(w) * h * planes >= 2.0 ** 62:
        return None
    cells = w * h * planes
    key = (c * h + fy.astype(np.int64)) * w + fx.astype(np.int64) + 1
    if cells <= 2 ** 32:
        o = argsort_pairs(key >> 16, key & 0xFFFF)
    else:
        o = np.argsort(key, kind='stable')
    ks = key[o]
    # Each point pairs with the later points of its cell and the cell to its right (one key
    # range), and with the three cells of the next row (another range).
    if cells <= 8 * n + 65536:  # a table of cell starts
        first = np.zeros(cells + w + 3, dtype=np.int64)
        np.cumsum(np.bincount(key, minlength=cells), out=first[1:cells + 1])
        first[cells + 1:] = n
        end1, start2, end2 = first[ks + 2], first[ks + (w - 1)], first[ks + (w + 2)]
    else:
        end1 = np.searchsorted(ks, ks + 1, 'right')
        start2 = np.searchsorted(ks, ks + (w - 1), 'left')
        end2 = np.searchsorted(ks, ks + (w + 1), 'right')
    own = np.arange(n)
    p, q = _expand_ranges(np.r_[own, own], np.r_[own + 1, start2],
                          np.r_[end1 - own - 1, end2 - start2])
    xs, ys = x[o], y[o]
    dx = np.take(xs, p)
    dx -= np.take(xs, q)
    dy = np.take(ys, p)
    dy -= np.take(ys, q)
    near = np.flatnonzero(dx * dx + dy * dy <= r * r)
    return o, np.take(p, near), np.take(q, near), np.take(dx, near), np.take(dy, near)


def _first_labels(labels: np.ndarray) -> np.ndarray:
    """Row of the first occurrence of each label, for labels numbered in order of first
    occurrence (connected_components numbers them so)."""
    if not len(labels):
        return np.zeros(0, dtype=np.int64)
    seen = np.maximum.accumulate(labels)
    return np.flatnonzero(np.r_[True, labels[1:] > seen[:-1]])


def _recomponent(labels, in_bad, i, j, station_index):
    """``Fuser._components`` of the graph whose edges in the components ``in_bad`` of
    ``labels`` are now ``(i, j)`` (edges elsewhere unchanged): only those components are
    traversed again, and the labels are connected_components' numbering on the whole graph
    (by smallest row)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(labels)
    rows = np.flatnonzero(in_bad[labels])
    local = np.empty(n, dtype=np.int64)
    local[rows] = np.arange(len(rows))
    graph = coo_matrix((np.ones(len(i)), (local[i], local[j])), shape=(len(rows),) * 2)
    graph.has_canonical_format = True
    _, sub = connected_components(graph.tocsr(), directed=False)
    # Every row's component as its smallest row, then ranked: the whole graph's numbering.
    smallest = _first_labels(labels)[labels]
    smallest[rows] = rows[_first_labels(sub)][sub]
    rank = np.cumsum(smallest == np.arange(n)) - 1
    new = rank[smallest]
    # A station twice can only be left in the new components.
    order = argsort_pairs(sub, station_index[rows])
    ls, ss = sub[order], station_index[rows][order]
    dup = np.flatnonzero((ls[1:] == ls[:-1]) & (ss[1:] == ss[:-1])) + 1
    return new, np.unique(new[rows[order[dup]]])


class Fuser:
    """Fuses the objects of all stations, cycle after cycle, keeping fused ids stable."""

    def __init__(self, config: Optional[FusionConfig] = None):
        self.config = config or FusionConfig()
        self.gate = chi2_quantile_2dof(self.config.gate_probability)
        self._next_id = 1
        self._prev_keys = np.zeros(0, dtype=np.int64)  # sorted source keys of last cycle
        self._prev_ids = np.zeros(0, dtype=np.int64)  # fused id of each of those keys
        self._prev: Optional[ObjectBatch] = None  # last cycle's fused objects
        self.last_split_components = 0

    # -- association --------------------------------------------------------------------------
    def _gate_radius(self, b: ObjectBatch) -> float:
        """Pre-gate radius: no pair inside the chi-square gate is farther apart."""
        return min(self.config.max_gate_distance_m,
                   math.sqrt(self.gate * 2.0 * float(_max_eig2(b.pos_cov).max())))

    def _gated_pairs(self, b: ObjectBatch):
        """Candidate pairs (i, j, d2) of different stations, same class, inside the gate, from
        one KD-tree per class (used where :meth:`_gated_pairs_grid` does not apply)."""
        from scipy.spatial import cKDTree

        radius = self._gate_radius(b)
        # Per class, every quantity the gate needs as a contiguous 1-D array, indexed by the
        # tree's local row numbers (much cheaper than (N, 2) / (N, 2, 2) gathers).
        pc = b.pos_cov
        ca, cb, cc = pc[:, 0, 0], 0.5 * (pc[:, 0, 1] + pc[:, 1, 0]), pc[:, 1, 1]
        out_i, out_j, out_d = [], [], []
        for cls in np.unique(b.cls):  # one tree per class: classes never associate
            rows = np.flatnonzero(b.cls == cls)
            if len(rows) < 2:
                continue
            pos = np.take(b.pos, rows, axis=0)
            pairs = cKDTree(pos).query_pairs(radius, output_type='ndarray')
            if not len(pairs):
                continue
            st = b.station[rows]
            li, lj = pairs[:, 0], pairs[:, 1]
            keep = st[li] != st[lj]
            li, lj = li[keep], lj[keep]
            x, y = pos[:, 0].copy(), pos[:, 1].copy()
            a_, b_, c_ = ca[rows], cb[rows], cc[rows]
            dx, dy = x[li] - x[lj], y[li] - y[lj]
            sa, sb, sc = a_[li] + a_[lj], b_[li] + b_[lj], c_[li] + c_[lj]
            d2 = (dx * dx * sc - 2.0 * dx * dy * sb + dy * dy * sa) / (sa * sc - sb * sb)
            keep = d2 <= self.gate
            out_i.append(rows[li[keep]])
            out_j.append(rows[lj[keep]])
            out_d.append(d2[keep])
        if not out_i:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_d)

    @staticmethod
    def _mutual_best(i, j, d2, station, station_index=None) -> np.ndarray:
        """Mask of the edges (i, j) where j is i's closest object of j's station and vice versa:
        an object matches at most one object of any other station (a one-to-one assignment per
        station pair, vectorised); this removes nearly all chains through one station.

        Closest by d2, equal d2 by the smaller partner row: the mask depends neither on the
        order of the edges nor on which end of an edge is ``i``."""
        m = len(i)
        if m == 0:
            return np.zeros(0, dtype=bool)
        if station_index is None:
            station_index = _dense_index(station)
        both_i, both_j = np.r_[i, j], np.r_[j, i]
        to_st = station_index[both_j]
        order = argsort_pairs(both_i, to_st)  # grouped by (object, other station), radix
        g_i, g_st = both_i[order], to_st[order]
        new_group = np.r_[True, (g_i[1:] != g_i[:-1]) | (g_st[1:] != g_st[:-1])]
        starts = np.flatnonzero(new_group)
        group = np.cumsum(new_group) - 1
        d = np.r_[d2, d2][order]
        best = d == np.minimum.reduceat(d, starts)[group]
        if np.count_nonzero(best) != len(starts):
            # Tied minima: the smallest partner row (a group's partners are distinct rows).
            partner = np.where(best, both_j[order], np.iinfo(np.int64).max)
            best = partner == np.minimum.reduceat(partner, starts)[group]
        is_best = np.empty(2 * m, dtype=bool)
        is_best[order] = best
        return is_best[:m] & is_best[m:]

    @staticmethod
    def _components(n, i, j, station, station_index=None, by_station=None):
        """(labels, components holding one station twice). ``station_index``: dense index of
        each row's station (:func:`_dense_index`), ``by_station``: rows stably sorted by it."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        # Connectivity depends neither on duplicate edges nor on the order of the column
        # indices in a row: skip the canonical-format pass of tocsr() (a sort of all edges).
        graph.has_canonical_format = True
        graph = graph.tocsr()
        _, labels = connected_components(graph, directed=False)
        if by_station is not None:
            # Rows sorted by (label, station), two linear-time radix passes.
            order = by_station[_stable_argsort_small(labels[by_station])]
            ls, ss = labels[order], station_index[order]
            dup = (ls[1:] == ls[:-1]) & (ss[1:] == ss[:-1])
            return labels, np.unique(ls[1:][dup])
        if n and station.min() >= 0 and station.max() < 2 ** 32:
            key = np.sort((labels.astype(np.int64) << 32) | station)  # (label, station) pairs
            dup = key[1:][key[1:] == key[:-1]]
            return labels, np.unique(dup >> 32).astype(labels.dtype)
        order = np.lexsort((station, labels))
        ls, ss = labels[order], station[order]
        dup = (ls[1:] == ls[:-1]) & (ss[1:] == ss[:-1])
        return labels, np.unique(ls[1:][dup])

    def _gated_pairs_grid(self, b: ObjectBatch):
        """The pairs of :meth:`_gated_pairs` (same set, bit-identical d2) from a grid instead
        of KD-trees, in another order; None where the grid does not apply."""
        found = _grid_pairs(b.pos[:, 0], b.pos[:, 1], b.cls, self._gate_radius(b))
        if found is None:
            return None
        o, p, q, dx, dy = found
        pc = b.pos_cov
        # Per-row quantities in cell order, so the pair gathers read nearby memory.
        ca, cc = np.take(pc[:, 0, 0], o), np.take(pc[:, 1, 1], o)
        cb = np.take(0.5 * (pc[:, 0, 1] + pc[:, 1, 0]), o)
        st = np.take(b.station, o)
        sa = np.take(ca, p)
        sa += np.take(ca, q)
        sb = np.take(cb, p)
        sb += np.take(cb, q)
        sc = np.take(cc, p)
        sc += np.take(cc, q)
        # _gated_pairs' formula operation by operation (dx, dy may have the other sign, which
        # changes no product here).
        d2 = (dx * dx * sc - 2.0 * dx * dy * sb + dy * dy * sa) / (sa * sc - sb * sb)
        keep = np.flatnonzero((d2 <= self.gate) & (np.take(st, p) != np.take(st, q)))
        return np.take(o, np.take(p, keep)), np.take(o, np.take(q, keep)), np.take(d2, keep)

    def _clusters(self, b: ObjectBatch) -> np.ndarray:
        """Cluster label per row of ``b`` (already predicted and regularised): grid pairs, or
        KD-tree pairs where the grid does not apply (same pairs, same labels)."""
        n = len(b)
        if n < 2:
            return np.arange(n)
        pairs = self._gated_pairs_grid(b)
        if pairs is None:
            pairs = self._gated_pairs(b)
        return self._associate(n, *pairs, b.station)

    def _associate(self, n, i, j, d2, station) -> np.ndarray:
        """Labels from the gated pairs (each pair once, in any order and orientation; the
        labels do not depend on either). Components; in those holding a station twice only the
        mutual-best edges stay (one more components pass, on those components alone), and
        what still holds a station twice is split by :meth:`_split`."""
        station_index = _dense_index(station)
        by_station = _stable_argsort_small(station_index)
        labels, bad = self._components(n, i, j, station, station_index, by_station)
        if len(bad):
            in_bad = np.zeros(int(labels.max()) + 1, dtype=bool)
            in_bad[bad] = True
            # Only the conflicting components (typically < 20 % of the edges) are refined.
            conflict = np.flatnonzero(in_bad[labels[i]])
            i, j, d2 = i[conflict], j[conflict], d2[conflict]
            keep = self._mutual_best(i, j, d2, station, station_index)
            i, j, d2 = i[keep], j[keep], d2[keep]
            labels, bad = _recomponent(labels, in_bad, i, j, station_index)
        self.last_split_components = len(bad)
        if len(bad):
            labels = self._split(labels, bad, i, j, d2, station)
        return labels

    @staticmethod
    def _split(labels, bad, i, j, d2, station):
        """Greedy constrained linkage inside the components ``bad`` (closest pairs first, ties
        by the rows: see below)."""
        labels = labels.copy()
        next_label = labels.max() + 1
        is_bad = np.zeros(int(next_label), dtype=bool)  # np.isin(label, bad) as a lookup
        is_bad[bad] = True
        in_bad = is_bad[labels[i]]
        ei, ej, ed = i[in_bad], j[in_bad], d2[in_bad]
        rows = np.flatnonzero(is_bad[labels])
        # Edge ends as positions in ``rows`` (sorted).
        ei, ej = np.searchsorted(rows, ei), np.searchsorted(rows, ej)
        parent = list(range(len(rows)))

        def find(k):
            while parent[k] != k:
                parent[k] = parent[parent[k]]
                k = parent[k]
            return k

        # Station set of each cluster as a bit mask (Python int) over the stations involved.
        _, bit = np.unique(station[rows], return_inverse=True)
        masks = [1 << b for b in bit.tolist()]
        # Closest first; equal d2 by (smaller row, larger row), so the edge order never matters.
        by_distance = np.lexsort((np.maximum(ei, ej), np.minimum(ei, ej), ed))
        for a, c in zip(ei[by_distance].tolist(), ej[by_distance].tolist()):
            while parent[a] != a:  # find(a), find(c) inlined: path halving
                parent[a] = parent[parent[a]]
                a = parent[a]
            while parent[c] != c:
                parent[c] = parent[parent[c]]
                c = parent[c]
            if a != c and not masks[a] & masks[c]:
                parent[c] = a
                masks[a] |= masks[c]
        # New labels next_label, next_label + 1, ... in order of first appearance of each root.
        root_of = [find(k) for k in range(len(rows))]
        roots = {}
        for r in root_of:
            if r not in roots:
                roots[r] = len(roots)
        labels[rows] = next_label + np.array([roots[r] for r in root_of], dtype=np.int64)
        return labels

    # -- fusion -------------------------------------------------------------------------------
    def _fuse_clusters(self, b: ObjectBatch, labels: np.ndarray, key_order=None):
        """CI over the members of each cluster: (fused batch, order, starts).

        ``key_order``: ``np.argsort(b.keys(), kind='stable')`` if the caller has it.
        """
        crit = self.config.ci_criterion
        # Sort members by (cluster, station, object id) so fusion order is deterministic.
        order = _cluster_order(labels, b.station, b.object_id, key_order)
        lab = labels[order]
        starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
        sizes = np.diff(np.r_[starts, len(lab)])
        first = order[starts]
        n = len(first)
        # Clusters processed largest first: those with more than ``rank`` members are then a
        # prefix. Every estimate as 5 components (x1, x2, p11, p12, p22) of 2 rows (position,
        # velocity); the state holds each cluster's running fusion, in that cluster order.
        by_size = _stable_argsort_small(sizes.max() - sizes) if n else sizes
        sz = sizes[by_size]
        at = starts[by_size]  # position in ``order`` of each cluster's first member
        pc, vc = b.pos_cov, b.vel_cov  # (no reshape: it would copy non-contiguous stacks)
        cols = np.empty((5, 2, len(order)))
        for k, (p, v) in enumerate(((b.pos[:, 0], b.vel[:, 0]), (b.pos[:, 1], b.vel[:, 1]),
                                    (pc[:, 0, 0], vc[:, 0, 0]),
                                    (0.5 * (pc[:, 0, 1] + pc[:, 1, 0]),
                                     0.5 * (vc[:, 0, 1] + vc[:, 1, 0])),
                                    (pc[:, 1, 1], vc[:, 1, 1]))):
            cols[k, 0], cols[k, 1] = p, v
        state = np.take(cols, order[at], axis=2)
        tr_all = (pc[:, 0, 0] + pc[:, 1, 1])[order]  # member with the smallest position cov.
        best = at.copy()
        best_tr = tr_all[at]
        # The later members rank by rank (rank r of the first m_r clusters), contiguous.
        ranks = range(1, int(sz[0]) if n else 0)
        counts = [int(np.count_nonzero(sz > r)) for r in ranks]
        later = np.concatenate([at[:m] + r for r, m in zip(ranks, counts)]) if counts else at[:0]
        _ci_sequential(state, np.take(cols, order[later], axis=2), counts, crit)
        tr_later = tr_all[later]
        pos = 0
        for m in counts:
            rows, tr = later[pos:pos + m], tr_later[pos:pos + m]
            pos += m
            better = np.flatnonzero(tr < best_tr[:m])
            best[better] = rows[better]
            best_tr[better] = tr[better]
        back = np.empty(n, dtype=np.int64)
        back[by_size] = np.arange(n)  # cluster k is column back[k]
        x1, x2, p11, p12, p22 = np.take(state, back, axis=2)
        best = order[best[back]]
        fused = ObjectBatch(
            station=np.full(n, -1, dtype=np.int64), object_id=np.zeros(n, dtype=np.int64),
            stamp=b.stamp[first], cls=b.cls[first],
            cls_conf=np.maximum.reduceat(b.cls_conf[order], starts),
            pos=np.stack([x1[0], x2[0]], axis=1),
            pos_cov=_cov_from_components(p11[0], p12[0], p22[0]),
            vel=np.stack([x1[1], x2[1]], axis=1),
            vel_cov=_cov_from_components(p11[1], p12[1], p22[1]),
            yaw=b.yaw[best], z=b.z[best], dims=np.take(b.dims, best, axis=0),
            sensors=np.bitwise_or.reduceat(b.sensors[order], starts) | int(Sensor.V2X),
            existence=np.maximum.reduceat(b.existence[order], starts))
        return fused, order, starts

    def _assign_ids(self, fused: ObjectBatch, keys: np.ndarray, cluster_of: np.ndarray,
                    stamp: float, key_order=None, order=None) -> np.ndarray:
        """Fused id per cluster, reusing last cycle's ids (see module doc, step 5).

        ``key_order``: ``np.argsort(keys, kind='stable')``, ``order``: the rows sorted by
        cluster (:meth:`_fuse_clusters`), if the caller has them (faster, same result)."""
        n = len(fused)
        ids = np.full(n, -1, dtype=np.int64)
        if len(self._prev_keys) and len(keys):
            if key_order is None:
                pos = np.searchsorted(self._prev_keys, keys)
            else:  # sorted queries: the same positions, found cache-friendly
                pos = np.empty(len(keys), dtype=np.int64)
                pos[key_order] = np.searchsorted(self._prev_keys, keys[key_order])
            pos = np.minimum(pos, len(self._prev_keys) - 1)
            hit = self._prev_keys[pos] == keys
            # Rows with a previous id, in cluster order if known (then ``pair`` is nearly
            # sorted and its stable sort is close to linear).
            rows = order[hit[order]] if order is not None else np.flatnonzero(hit)
            cl, prev = cluster_of[rows], self._prev_ids[pos[rows]]
            if len(cl):
                pair = cl * (int(prev.max()) + 1) + prev
                # The distinct (cluster, previous id) pairs, ascending, and their vote counts
                # (np.unique(pair, return_counts=True), decoded).
                srt = np.argsort(pair, kind='stable')
                ps = pair[srt]
                first = np.flatnonzero(np.r_[True, ps[1:] != ps[:-1]])
                votes = np.diff(np.r_[first, len(ps)])
                pc, pp = cl[srt[first]], prev[srt[first]]
                # Most votes first: each cluster takes its best previous id, and each previous
                # id goes to its best-voted cluster; losers fall through to the fallback.
                o = np.lexsort((pp, pc, -votes))
                fc = _first_per_group(pc, o[np.argsort(pc[o], kind='stable')])
                fp = _first_per_group(pp, o[np.argsort(pp[o], kind='stable')])
                won = np.zeros(len(pc), dtype=np.int8)  # one entry per group each
                won[fc] += 1
                won[fp] += 1
                win = np.flatnonzero(won == 2)  # np.intersect1d(fc, fp), without its sort
                ids[pc[win]] = pp[win]
        # Fallback: unclaimed clusters vs vanished fused objects of the same class, closest
        # Mahalanobis pairs first (KD-tree candidates, so it stays cheap when many are free).
        free = np.flatnonzero(ids < 0)
        if len(free) and self._prev is not None and len(self._prev):
            gone = np.flatnonzero(~np.isin(self._prev.object_id, ids))
            if len(gone):
                ids[free] = self._match_vanished(fused.take(free), self._prev.take(gone), stamp)
        new = np.flatnonzero(ids < 0)
        ids[new] = np.arange(self._next_id, self._next_id + len(new))
        self._next_id += len(new)
        return ids

    def _match_vanished(self, free: ObjectBatch, gone: ObjectBatch, stamp: float) -> np.ndarray:
        from scipy.spatial import cKDTree

        gone = gone.predicted(stamp)
        out = np.full(len(free), -1, dtype=np.int64)
        cand = cKDTree(gone.pos).query_ball_point(free.pos, self.config.max_gate_distance_m)
        fi = np.repeat(np.arange(len(free)), [len(c) for c in cand])
        if not len(fi):
            return out
        gi = np.concatenate([np.asarray(c, dtype=np.int64) for c in cand])
        d2 = mahalanobis2(free.pos[fi], free.pos_cov[fi], gone.pos[gi], gone.pos_cov[gi])
        ok = (d2 <= self.gate) & (free.cls[fi] == gone.cls[gi])
        by_distance = np.argsort(d2[ok], kind='stable')
        fi, gi = fi[ok][by_distance].tolist(), gi[ok][by_distance].tolist()
        taken_f, taken_g = set(), set()
        for f, g in zip(fi, gi):  # closest first, each at most once
            if f not in taken_f and g not in taken_g:
                out[f] = gone.object_id[g]
                taken_f.add(f)
                taken_g.add(g)
        return out

    def fuse(self, objects: ObjectBatch, stamp: float) -> FusedObjects:
        """Fuse ``objects`` (all stations, global frame) at ``stamp`` [s]."""
        cfg = self.config
        if len(objects) == 0:
            self._prev_keys = self._prev_ids = np.zeros(0, dtype=np.int64)
            self._prev = None
            z = np.zeros(0, dtype=np.int64)
            return FusedObjects(ObjectBatch.empty(), z, z, z, z)
        b = dataclasses.replace(objects)
        b.pos_cov = regularise(objects.pos_cov, cfg.cov_floor)
        b.vel_cov = regularise(objects.vel_cov, cfg.cov_floor)
        # Do not extrapolate ancient objects without bound (expiry normally prevents this).
        b.stamp = np.maximum(objects.stamp, stamp - cfg.max_prediction_s)
        b = b.predicted(stamp)
        labels = self._clusters(b)
        keys = b.keys()
        key_order = _stable_key_order(keys)
        fused, order, starts = self._fuse_clusters(b, labels, key_order)
        cluster_of = np.empty(len(b), dtype=np.int64)
        cluster_of[order] = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(order)]))
        fused.object_id = self._assign_ids(fused, keys, cluster_of, stamp, key_order, order)
        self._prev_keys = keys[key_order]
        self._prev_ids = fused.object_id[cluster_of[key_order]]
        self._prev = fused
        return FusedObjects(fused, order, starts, objects.station, objects.object_id)


def ego_batch(station_id: int, ego: EgoState, stamp_s: float,
              velocity_var: float = 0.25) -> ObjectBatch:
    """A station's own ego state as one VEHICLE object (object id :data:`EGO_OBJECT_ID`), so
    that other vehicles' detections of it fuse with its self-report."""
    return ObjectBatch(
        station=np.array([station_id], dtype=np.int64),
        object_id=np.array([EGO_OBJECT_ID], dtype=np.int64), stamp=np.array([stamp_s]),
        cls=np.array([int(ObjectClass.VEHICLE)], dtype=np.int64), cls_conf=np.array([1.0]),
        pos=ego.position.reshape(1, 2).copy(), pos_cov=ego.position_cov.reshape(1, 2, 2).copy(),
        vel=ego.velocity.reshape(1, 2).copy(), vel_cov=np.eye(2)[None] * velocity_var,
        yaw=np.array([ego.yaw]), z=np.zeros(1), dims=np.array([[4.5, 1.8, 1.5]]),
        sensors=np.array([int(Sensor.V2X)], dtype=np.int64), existence=np.array([1.0]))


@dataclasses.dataclass
class StationEntry:
    """The latest list of one station as the RSU keeps it."""

    station_id: int
    stamp_s: float  # the list's reference time (sender clock)
    received_s: float  # RSU clock when it arrived (used for expiry)
    ego: EgoState
    objects: ObjectBatch
    address: Optional[Tuple[str, int]] = None
    #: Link sequence of the datagram that set ``address`` (-1: none).
    address_sequence: int = -1


class StationStore:
    """Latest object list per station; a station silent for ``expiry_s`` is dropped with its
    objects. Lists older than the one held (reordered datagrams) are ignored.

    :param expiry_s: silence after which a station's objects expire [s] (RSU clock).
    """

    def __init__(self, expiry_s: float = 1.0):
        self.expiry_s = expiry_s
        self.entries: Dict[int, StationEntry] = {}
        self.expired = 0
        self.out_of_order = 0
        self.address_kept = 0  # a list from another address with an older sequence: address kept
        self._cache = None  # (include_ego, entries, batch) of the last all_objects()

    def update(self, station_id: int, stamp_s: float, ego: EgoState, objects: ObjectBatch,
               received_s: float, address=None, sequence: int = -1) -> bool:
        """Store a list; False if it is older than the one held.

        The station's reply address moves only with a datagram of a newer link ``sequence`` than
        the one that set it: an older datagram (an uplink whose original was lost, captured and
        re-sent from elsewhere) passes the replay window, but must not redirect the station's
        advisories."""
        old = self.entries.get(station_id)
        if old is not None and stamp_s < old.stamp_s:
            self.out_of_order += 1
            return False
        addr, addr_seq = (old.address, old.address_sequence) if old else (None, -1)
        if address is not None and (addr is None or sequence > addr_seq):
            addr, addr_seq = address, sequence
        elif address is not None and address != addr:
            self.address_kept += 1
        self.entries[station_id] = StationEntry(station_id, stamp_s, received_s, ego, objects,
                                                addr, addr_seq)
        return True

    def expire(self, now_s: float) -> List[int]:
        """Drop silent stations; returns their ids."""
        gone = [s for s, e in self.entries.items() if now_s - e.received_s > self.expiry_s]
        for s in gone:
            del self.entries[s]
        self.expired += len(gone)
        return gone

    def all_objects(self, include_ego: bool = True) -> ObjectBatch:
        """Every stored object (and optionally each station's ego state), sorted by station.

        Same rows as concatenating, per station, its objects then :func:`ego_batch`; the ego
        rows are built for all stations at once, and the result is reused while no station's
        list changed (treat it as read-only)."""
        sids = sorted(self.entries)
        entries = [self.entries[sid] for sid in sids]
        cached = self._cache
        if cached is not None and cached[0] == include_ego and len(cached[1]) == len(entries) \
                and all(a is b for a, b in zip(cached[1], entries)):
            return cached[2]
        parts = [e.objects for e in entries]
        if include_ego and entries:
            egos = ego_batches(sids, [e.ego for e in entries], [e.stamp_s for e in entries])
            fields = [f.name for f in dataclasses.fields(ObjectBatch) if f.name != 'source_ids']
            full = [len(b) > 0 for b in parts]
            out = {}
            for f in fields:
                col = getattr(egos, f)
                pieces = []
                for k, b in enumerate(parts):
                    if full[k]:
                        pieces.append(getattr(b, f))
                    pieces.append(col[k:k + 1])
                out[f] = np.concatenate(pieces)
            ids = None
            if any(f and b.source_ids is not None for f, b in zip(full, parts)):
                ids = []
                for f, b in zip(full, parts):
                    if f:
                        ids.extend(b.source_ids or [[] for _ in range(len(b))])
                    ids.append([])
            result = ObjectBatch(source_ids=ids, **out)
        else:
            result = ObjectBatch.concat(parts)
        self._cache = (include_ego, entries, result)
        return result


def ego_batches(station_ids, egos, stamps, velocity_var: float = 0.25) -> ObjectBatch:
    """:func:`ego_batch` of many stations as one batch (row k: ``station_ids[k]``)."""
    n = len(station_ids)
    return ObjectBatch(
        station=np.array(station_ids, dtype=np.int64).reshape(n),
        object_id=np.full(n, EGO_OBJECT_ID, dtype=np.int64),
        stamp=np.array(stamps, dtype=float).reshape(n),
        cls=np.full(n, int(ObjectClass.VEHICLE), dtype=np.int64), cls_conf=np.ones(n),
        pos=np.array([e.position for e in egos], dtype=float).reshape(n, 2),
        pos_cov=np.array([e.position_cov for e in egos], dtype=float).reshape(n, 2, 2),
        vel=np.array([e.velocity for e in egos], dtype=float).reshape(n, 2),
        vel_cov=np.repeat(np.eye(2)[None] * velocity_var, n, axis=0),
        yaw=np.array([e.yaw for e in egos], dtype=float).reshape(n), z=np.zeros(n),
        dims=np.repeat(np.array([[4.5, 1.8, 1.5]]), n, axis=0),
        sensors=np.full(n, int(Sensor.V2X), dtype=np.int64), existence=np.ones(n))

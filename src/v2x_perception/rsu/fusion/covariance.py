"""Covariance Intersection and the Gaussian helpers of the fusion (step 4): chi-square gate,
regularised covariances, Mahalanobis distances, closed-form CI weights for 2x2 covariances
(trace or determinant), the sequential CI of clusters, all vectorised over clusters."""

import math

import numpy as np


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

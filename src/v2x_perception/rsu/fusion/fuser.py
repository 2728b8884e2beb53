"""The fusion cycle (:class:`Fuser`, the five steps of :mod:`v2x_perception.rsu.fusion`), its
configuration and its result."""

import dataclasses
import math
from typing import Dict, List, Optional

import numpy as np

from v2x_perception.v2x.batch import ObjectBatch, argsort_pairs, source_id_string
from v2x_perception.v2x.objects import Sensor
from v2x_perception.rsu.fusion.association import (_cluster_order, _dense_index, _first_per_group, _grid_pairs,
                                                   _recomponent, _stable_argsort_small, _stable_key_order)
from v2x_perception.rsu.fusion.covariance import (_ci_sequential, _cov_from_components, _max_eig2,
                                                  chi2_quantile_2dof, mahalanobis2, regularise)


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

"""The vectorised RSU core against small, straightforward reference implementations.

Each reference below is the previous (or an obviously correct brute-force) version of a
vectorised function; they are compared on seeded random cases and on edge cases: no objects,
one station, all objects in one place, headings and sectors across +-pi.
"""

import dataclasses
import math

import numpy as np
import pytest

from v2x_perception.rsu.fusion import association as A, covariance as CI
from v2x_perception.v2x import batch as batch_mod
from v2x_perception.v2x.batch import ObjectBatch
from v2x_perception.rsu.fusion import (Fuser, FusionConfig, StationStore, covariance_intersection,
                                       ego_batch)
from v2x_perception.rsu.polar_filter import (RangeModel, global_to_local, in_range,
                                             localise_flat, select_flat, select_for_vehicles)
from v2x_perception.v2x.objects import EgoState, Sensor

FIELDS = [f.name for f in dataclasses.fields(ObjectBatch) if f.name != 'source_ids']


# -- random inputs ------------------------------------------------------------------------------
def random_cov(rng, n, lo=0.01, hi=0.5):
    a = rng.normal(size=(n, 2, 2)) * math.sqrt(hi)
    return a @ np.swapaxes(a, 1, 2) + lo * np.eye(2)


def random_batch(rng, n, stations=(1, 2, 3, 4), spread=20.0, classes=(1, 2), stamp=10.0,
                 same_place=False):
    """n objects of random stations; ``same_place``: all at one position with one covariance."""
    st = np.sort(rng.choice(np.asarray(stations, dtype=np.int64), n))
    oid = np.zeros(n, dtype=np.int64)
    for s in np.unique(st):  # object ids unique within a station
        rows = np.flatnonzero(st == s)
        oid[rows] = rng.permutation(1000)[:len(rows)]
    pos = np.zeros((n, 2)) if same_place else rng.uniform(-spread, spread, (n, 2))
    pos_cov = np.repeat(np.eye(2)[None] * 0.2, n, 0) if same_place else random_cov(rng, n)
    return ObjectBatch(
        station=st, object_id=oid, stamp=np.full(n, stamp) if same_place else
        stamp - rng.uniform(0, 0.1, n),
        cls=rng.choice(np.asarray(classes, dtype=np.int64), n), cls_conf=rng.uniform(0.5, 1, n),
        pos=pos, pos_cov=pos_cov, vel=np.zeros((n, 2)) if same_place else rng.normal(0, 1, (n, 2)),
        vel_cov=random_cov(rng, n, hi=0.1),
        yaw=rng.uniform(-4, 4, n), z=rng.normal(size=n), dims=rng.uniform(0.5, 3, (n, 3)),
        sensors=rng.integers(1, 8, n), existence=rng.uniform(0.3, 1, n))


def prepared(fuser, objects, stamp):
    """The batch Fuser.fuse works on (regularised, predicted), as in fuse()."""
    cfg = fuser.config
    b = dataclasses.replace(objects)
    b.pos_cov = CI.regularise(objects.pos_cov, cfg.cov_floor)
    b.vel_cov = CI.regularise(objects.vel_cov, cfg.cov_floor)
    b.stamp = np.maximum(objects.stamp, stamp - cfg.max_prediction_s)
    return b.predicted(stamp)


CASES = [  # (seed, n, stations, spread, same_place)
    (0, 0, (1, 2), 10.0, False),  # no objects
    (1, 1, (1,), 10.0, False),
    (2, 60, (7,), 5.0, False),  # one station: nothing may merge
    (3, 40, (1, 2, 3, 4, 5, 6), 0.0, True),  # all objects in one place
    (4, 300, (1, 2, 3, 4, 5), 15.0, False),
    (5, 800, tuple(range(1, 30)), 40.0, False),
    (6, 200, (3, 2 ** 31 + 5, 2 ** 32 - 2), 8.0, False),  # station ids beyond int32
]


# -- references -----------------------------------------------------------------------------------
def ref_gated_pairs(b, gate, radius):
    """Brute force: every pair of different stations, same class, within the pre-gate radius
    and inside the chi-square gate."""
    n = len(b)
    i, j = np.triu_indices(n, 1)
    d = b.pos[i] - b.pos[j]
    ok = (b.cls[i] == b.cls[j]) & (b.station[i] != b.station[j]) & \
        (np.hypot(d[:, 0], d[:, 1]) <= radius)
    i, j = i[ok], j[ok]
    d2 = CI.mahalanobis2(b.pos[i], b.pos_cov[i], b.pos[j], b.pos_cov[j])
    ok = d2 <= gate
    return i[ok], j[ok], d2[ok]


def ref_components(n, i, j, station):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    _, labels = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)),
                                     directed=False)
    order = np.lexsort((station, labels))
    ls, ss = labels[order], station[order]
    dup = (ls[1:] == ls[:-1]) & (ss[1:] == ss[:-1])
    return labels, np.unique(ls[1:][dup])


def ref_split(labels, bad, i, j, d2, station):
    """The greedy constrained linkage written plainly (union-find, station sets); edges by
    (d2, smaller row, larger row)."""
    labels = labels.copy()
    next_label = labels.max() + 1
    in_bad = np.isin(labels[i], bad)
    ei, ej, ed = i[in_bad], j[in_bad], d2[in_bad]
    rows = np.flatnonzero(np.isin(labels, bad))
    local = {int(r): k for k, r in enumerate(rows)}
    parent = list(range(len(rows)))

    def find(k):
        while parent[k] != k:
            k = parent[k]
        return k

    stations = [{int(station[r])} for r in rows]
    for _, _, _, e in sorted((d, min(a, c), max(a, c), e) for e, (d, a, c) in
                             enumerate(zip(ed.tolist(), ei.tolist(), ej.tolist()))):
        a, c = find(local[int(ei[e])]), find(local[int(ej[e])])
        if a != c and not (stations[a] & stations[c]):
            parent[c] = a
            stations[a] |= stations[c]
    roots = {}
    for k, r in enumerate(rows):
        root = find(k)
        if root not in roots:
            roots[root] = next_label
            next_label += 1
        labels[r] = roots[root]
    return labels


def ref_mutual_best(i, j, d2, station):
    """Per (object, other station) the partner with the smallest (d2, row); an edge stays if
    each end is the other's pick."""
    pick = {}
    for a, c, d in zip(i.tolist(), j.tolist(), d2.tolist()):
        for x, y in ((a, c), (c, a)):
            key = (x, int(station[y]))
            pick[key] = min(pick.get(key, (math.inf, -1)), (d, y))
    return np.array([pick[(a, int(station[c]))][1] == c and pick[(c, int(station[a]))][1] == a
                     for a, c in zip(i.tolist(), j.tolist())], dtype=bool)


def ref_fuse_clusters(b, labels, crit):
    """Per cluster, sequential CI of its members in (station, object id) order with the public
    (N, 2, 2) covariance_intersection; yaw/z/dims from the member of smallest position trace."""
    order = np.lexsort((b.object_id, b.station, labels))
    out = {f: [] for f in ('pos', 'pos_cov', 'vel', 'vel_cov', 'yaw', 'z', 'dims', 'cls_conf',
                           'sensors', 'existence', 'cls', 'stamp')}
    groups = []
    for lab in np.unique(labels):  # clusters in label order
        m = order[labels[order] == lab]
        groups.append(m)
        x, p, v, q = b.pos[m[0]], b.pos_cov[m[0]], b.vel[m[0]], b.vel_cov[m[0]]
        for r in m[1:]:
            x, p, _ = covariance_intersection(x, p, b.pos[r], b.pos_cov[r], crit)
            v, q, _ = covariance_intersection(v, q, b.vel[r], b.vel_cov[r], crit)
        tr = b.pos_cov[m, 0, 0] + b.pos_cov[m, 1, 1]
        best = m[np.flatnonzero(tr == tr.min())[0]]
        for f, val in (('pos', x), ('pos_cov', p), ('vel', v), ('vel_cov', q),
                       ('yaw', b.yaw[best]), ('z', b.z[best]), ('dims', b.dims[best]),
                       ('cls_conf', b.cls_conf[m].max()), ('existence', b.existence[m].max()),
                       ('sensors', np.bitwise_or.reduce(b.sensors[m]) | int(Sensor.V2X)),
                       ('cls', b.cls[m[0]]), ('stamp', b.stamp[m[0]])):
            out[f].append(val)
    return {f: np.array(v) for f, v in out.items()}, order, groups


def prev_fuse_clusters(b, labels, crit):
    """The previous Fuser._fuse_clusters: one _ci_components call per rank, on (2, n) stacks."""
    order = A._cluster_order(labels, b.station, b.object_id)
    lab = labels[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    sizes = np.diff(np.r_[starts, len(lab)])
    n = len(starts)
    by_size = A._stable_argsort_small(sizes.max() - sizes)
    sz, at = sizes[by_size], starts[by_size]
    pc, vc = b.pos_cov.reshape(-1, 4), b.vel_cov.reshape(-1, 4)

    def gather(p, v):
        return np.stack([p[order], v[order]])

    mx1, mx2 = gather(b.pos[:, 0], b.vel[:, 0]), gather(b.pos[:, 1], b.vel[:, 1])
    mp11, mp22 = gather(pc[:, 0], vc[:, 0]), gather(pc[:, 3], vc[:, 3])
    mp12 = gather(0.5 * (pc[:, 1] + pc[:, 2]), 0.5 * (vc[:, 1] + vc[:, 2]))
    x1, x2, p11, p12, p22 = (v[:, at] for v in (mx1, mx2, mp11, mp12, mp22))
    tr_all = mp11[0] + mp22[0]
    best, best_tr = at.copy(), tr_all[at]
    for rank in range(1, int(sz[0])):
        m = int(np.count_nonzero(sz > rank))
        rows = at[:m] + rank
        (x1[:, :m], x2[:, :m]), (p11[:, :m], p12[:, :m], p22[:, :m]), _ = CI._ci_components(
            (x1[:, :m], x2[:, :m]), (p11[:, :m], p12[:, :m], p22[:, :m]),
            (mx1[:, rows], mx2[:, rows]), (mp11[:, rows], mp12[:, rows], mp22[:, rows]), crit)
        tr = tr_all[rows]
        better = np.flatnonzero(tr < best_tr[:m])
        best[better], best_tr[better] = rows[better], tr[better]
    back = np.empty(n, dtype=np.int64)
    back[by_size] = np.arange(n)
    x1, x2, p11, p12, p22 = (v[:, back] for v in (x1, x2, p11, p12, p22))
    best = order[best[back]]
    return order, starts, {
        'pos': np.stack([x1[0], x2[0]], axis=1),
        'pos_cov': CI._cov_from_components(p11[0], p12[0], p22[0]),
        'vel': np.stack([x1[1], x2[1]], axis=1),
        'vel_cov': CI._cov_from_components(p11[1], p12[1], p22[1]),
        'yaw': b.yaw[best], 'z': b.z[best], 'dims': b.dims[best]}


def ref_select(points, vehicles):
    return [np.flatnonzero(in_range(points, pos, yaw, model)) for pos, yaw, model in vehicles]


# -- fusion core ----------------------------------------------------------------------------------
@pytest.mark.parametrize('seed,n,stations,spread,same_place', CASES)
def test_gated_pairs_equal_brute_force(seed, n, stations, spread, same_place):
    rng = np.random.default_rng(seed)
    f = Fuser()
    b = prepared(f, random_batch(rng, n, stations, spread, same_place=same_place), 10.0)
    if n < 2:
        assert len(f._clusters(b)) == n
        return
    i, j, d2 = f._gated_pairs(b)
    radius = min(f.config.max_gate_distance_m,
                 math.sqrt(f.gate * 2.0 * float(CI._max_eig2(b.pos_cov).max())))
    ri, rj, rd = ref_gated_pairs(b, f.gate, radius)
    got = sorted(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist(), d2.tolist()))
    want = sorted(zip(ri.tolist(), rj.tolist(), rd.tolist()))
    assert [g[:2] for g in got] == [w[:2] for w in want]
    assert np.allclose([g[2] for g in got], [w[2] for w in want], rtol=1e-12, atol=0)


@pytest.mark.parametrize('seed,n,stations,spread,same_place', CASES)
def test_components_and_split_equal_reference(seed, n, stations, spread, same_place):
    rng = np.random.default_rng(seed)
    f = Fuser()
    b = prepared(f, random_batch(rng, n, stations, spread, same_place=same_place), 10.0)
    if n < 2:
        return
    i, j, d2 = f._gated_pairs(b)
    want_labels, want_bad = ref_components(n, i, j, b.station)
    si = A._dense_index(b.station)
    assert np.array_equal(si, np.searchsorted(np.unique(b.station), b.station))
    for args in ((), (si, A._stable_argsort_small(si))):
        labels, bad = Fuser._components(n, i, j, b.station, *args)
        assert np.array_equal(labels, want_labels) and np.array_equal(bad, want_bad)
    if len(want_bad):
        assert np.array_equal(Fuser._split(want_labels, want_bad, i, j, d2, b.station),
                              ref_split(want_labels, want_bad, i, j, d2, b.station))
    # Whatever the input, no cluster holds one station twice.
    labels = f._clusters(b)
    key = np.unique(np.stack([labels, b.station]), axis=1)
    assert key.shape[1] == n


def tie_prone_batch(rng, mode):
    """Random batches, some built so that distances tie (quantised positions, one covariance,
    all in one place) or many pairs lie beyond d2 = 15.9 (where the previous sort keys were
    clipped)."""
    n = int(rng.integers(2, 300))
    stations = tuple(int(s) for s in rng.choice(np.arange(1, 40), int(rng.integers(1, 10)),
                                                replace=False))
    b = random_batch(rng, n, stations, float(rng.choice([0.5, 2.0, 5.0, 15.0])),
                     classes=(1, 2) if mode % 2 else (1,), same_place=mode == 4)
    if mode == 1:
        b.pos = np.round(b.pos * 2) / 2
        b.pos_cov[:] = np.eye(2) * 0.3
    elif mode == 2:
        b.pos_cov *= 4.0
    elif mode == 3:
        b.pos = np.round(b.pos, 1) + 1e6  # far from the origin
    return b


@pytest.mark.parametrize('seed,n,stations,spread,same_place', CASES)
def test_grid_pairs_equal_tree_pairs(seed, n, stations, spread, same_place):
    rng = np.random.default_rng(seed)
    for cap in (10.0, 0.5):  # the pre-gate radius from the covariances, or capped
        f = Fuser(FusionConfig(max_gate_distance_m=cap))
        b = prepared(f, random_batch(rng, n, stations, spread, same_place=same_place), 10.0)
        if n < 2:
            return
        got, want = f._gated_pairs_grid(b), f._gated_pairs(b)
        # The same pairs with bit-identical d2, in another order.
        key = [sorted(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist(),
                          d2.view(np.int64).tolist())) for i, j, d2 in (got, want)]
        assert key[0] == key[1]
    b.pos[0, 0] = np.nan  # the KD-tree path keeps its own handling of such input
    assert f._gated_pairs_grid(b) is None


def shuffled(rng, i, j, d2):
    """The same pairs in random order, each with a random orientation."""
    o = rng.permutation(len(i))
    i, j, d2 = i[o], j[o], d2[o]
    flip = rng.random(len(i)) < 0.5
    return np.where(flip, j, i), np.where(flip, i, j), d2


@pytest.mark.parametrize('seed', range(4))
def test_labels_independent_of_pair_order(seed):
    """Grid pairs and KD-tree pairs in random order and orientation give the same labels on
    tie-prone scenes (many equal distances, many beyond 15.9); the mutual-best mask follows the
    documented rule (smallest (d2, row)) and no cluster holds a station twice."""
    rng = np.random.default_rng(seed)
    seen = {'tied': 0, 'beyond': 0, 'split': 0}
    for t in range(60):
        cfg = FusionConfig(gate_probability=float(rng.choice([0.99, 0.9999, 0.999999])),
                           max_gate_distance_m=float(rng.choice([1.0, 10.0])))
        f = Fuser(cfg)
        b = prepared(f, tie_prone_batch(rng, t % 5), 10.0)
        n = len(b)
        grid = f._gated_pairs_grid(b)
        want = f._associate(n, *grid, b.station)
        split = f.last_split_components
        assert np.array_equal(f._clusters(b), want)
        tree = f._gated_pairs(b)
        for _ in range(3):
            for pairs in (shuffled(rng, *grid), shuffled(rng, *tree)):
                assert np.array_equal(f._associate(n, *pairs, b.station), want)
                assert f.last_split_components == split
            si, sj, sd = shuffled(rng, *tree)
            assert np.array_equal(Fuser._mutual_best(si, sj, sd, b.station),
                                  ref_mutual_best(si, sj, sd, b.station))
        assert np.unique(np.stack([want, b.station]), axis=1).shape[1] == n
        d2 = grid[2]
        seen['tied'] += len(np.unique(d2)) < len(d2)
        seen['beyond'] += bool((d2 > 15.9).any())
        seen['split'] += split > 0
    assert min(seen.values()) > 0, seen


def line_batch(xs, stations, order=None):
    """Objects of class 1 on the x axis, covariance 0.25 I (d2 = dx^2 / 0.5), one stamp."""
    n = len(xs)
    b = ObjectBatch(
        station=np.array(stations, dtype=np.int64), object_id=np.arange(n, dtype=np.int64),
        stamp=np.full(n, 10.0), cls=np.ones(n, dtype=np.int64), cls_conf=np.ones(n),
        pos=np.c_[np.array(xs, float), np.zeros(n)],
        pos_cov=np.repeat(np.eye(2)[None] * 0.25, n, 0), vel=np.zeros((n, 2)),
        vel_cov=np.repeat(np.eye(2)[None] * 0.1, n, 0), yaw=np.zeros(n), z=np.zeros(n),
        dims=np.ones((n, 3)), sensors=np.ones(n, dtype=np.int64), existence=np.ones(n))
    return b if order is None else b.take(np.asarray(order))


@pytest.mark.parametrize('flip', [False, True])
def test_mutual_best_tie_taken_by_smaller_row(flip):
    """1:0 at x = 0 has two station-2 objects at d2 = 18 (beyond the old 15.9 clip): the one in
    the smaller row is its partner, the other stays alone, whatever the pair order."""
    b = line_batch([0.0, 3.0, -3.0], [1, 2, 2], [0, 2, 1] if flip else None)
    f = Fuser()
    b = prepared(f, b, 10.0)
    i, j, d2 = f._gated_pairs(b)
    assert d2.tolist() == [18.0, 18.0]
    rng = np.random.default_rng(0)
    for _ in range(4):
        labels = f._associate(len(b), *shuffled(rng, i, j, d2), b.station)
        assert labels.tolist() == [0, 0, 1]  # rows 0 and 1 together, row 2 alone
    fused = f.fuse(b, 10.0)
    assert sorted(sorted(s) for s in fused.source_ids()) == [['1:0', '2:2' if flip else '2:1'],
                                                             ['2:1' if flip else '2:2']]


@pytest.mark.parametrize('swap', [False, True])
def test_split_tie_taken_by_smaller_row(swap):
    """A(1) x=0, B(2) x=3, C(3) x=4, D(1) x=7: the mutual-best edges A-B, B-C, C-D form a chain
    with station 1 twice; _split takes B-C (d2 2) first, then the tie A-B / C-D (d2 18) by the
    smaller row, which blocks the other."""
    xs, st = [0.0, 7.0, 3.0, 4.0], [1, 1, 2, 3]  # rows: A, D, B, C
    if swap:  # rows: D, A, B, C
        xs[0], xs[1] = xs[1], xs[0]
    f = Fuser()
    b = prepared(f, line_batch(xs, st), 10.0)
    i, j, d2 = f._gated_pairs(b)
    rng = np.random.default_rng(1)
    for _ in range(4):
        labels = f._associate(len(b), *shuffled(rng, i, j, d2), b.station)
        assert f.last_split_components == 1
        # Row 0 (A, or D when swapped) joins B and C; row 1 stays alone.
        assert labels[0] == labels[2] == labels[3] != labels[1]


def test_dense_index_and_stable_argsort_edge_cases():
    rng = np.random.default_rng(8)
    for v in (np.zeros(0, np.int64), np.array([5]), np.array([3, 3, 3]), rng.integers(0, 9, 50),
              np.sort(rng.integers(0, 2 ** 40, 50)), rng.integers(0, 2 ** 40, 50)):
        assert np.array_equal(A._dense_index(v), np.searchsorted(np.unique(v), v))
        assert np.array_equal(A._stable_argsort_small(v), np.argsort(v, kind='stable'))


def test_stable_key_order_equals_stable_argsort():
    rng = np.random.default_rng(5)
    for n in (0, 1, 7, 3000):
        station = rng.choice([0, 3, 2 ** 16 + 1, 2 ** 31 - 1], n).astype(np.int64)
        object_id = rng.choice([0, 1, 2 ** 16, 2 ** 32 - 1, 77], n).astype(np.int64)
        for keys in (batch_mod.source_key(station, object_id), np.zeros(n, np.int64),
                     rng.integers(0, 40, n), batch_mod.source_key(station, object_id) - 2 ** 40):
            assert np.array_equal(A._stable_key_order(keys), np.argsort(keys, kind='stable'))


@pytest.mark.parametrize('seed', range(6))
def test_cluster_order_equals_lexsort(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 400))
    labels = rng.integers(0, max(1, n // 3), n)
    station = rng.choice([1, 2, 9, 2 ** 31 - 1], n).astype(np.int64)
    object_id = rng.choice([0, 5, 6, 2 ** 32 - 1, int(rng.integers(0, 99))], n).astype(np.int64)
    want = np.lexsort((object_id, station, labels))
    assert np.array_equal(A._cluster_order(labels, station, object_id), want)
    key_order = np.argsort(batch_mod.source_key(station, object_id), kind='stable')
    assert np.array_equal(A._cluster_order(labels, station, object_id, key_order), want)
    # Keys outside the int64 packing (negative ids, huge stations) take the lexsort path.
    object_id[:1] = -3
    station[-1:] = 2 ** 40
    assert np.array_equal(A._cluster_order(labels, station, object_id),
                          np.lexsort((object_id, station, labels)))


@pytest.mark.parametrize('criterion', ['trace', 'det'])
@pytest.mark.parametrize('seed,n,stations,spread,same_place', CASES)
def test_fuse_clusters_equal_sequential_ci(criterion, seed, n, stations, spread, same_place):
    rng = np.random.default_rng(seed)
    f = Fuser(FusionConfig(ci_criterion=criterion))
    b = prepared(f, random_batch(rng, n, stations, spread, same_place=same_place), 10.0)
    if n == 0:
        assert len(f.fuse(b, 10.0).batch) == 0
        return
    labels = f._clusters(b)
    fused, order, starts = f._fuse_clusters(b, labels)
    want, want_order, groups = ref_fuse_clusters(b, labels, criterion)
    assert np.array_equal(order, want_order)
    assert [list(fused_members) for fused_members in np.split(order, starts[1:])] == \
        [list(g) for g in groups]
    for name, val in want.items():
        got = getattr(fused, name)
        if got.dtype.kind == 'f':
            assert np.allclose(got, val, rtol=1e-9, atol=1e-12), name
        else:
            assert np.array_equal(got, val), name


@pytest.mark.parametrize('criterion', ['trace', 'det'])
@pytest.mark.parametrize('seed', range(5))
def test_fuse_clusters_bit_identical_to_previous(criterion, seed):
    rng = np.random.default_rng(seed)
    for mode in range(5):
        b = tie_prone_batch(rng, mode)
        if mode == 2:  # junk covariances a sender may send (regularised, or inf / 0 after it)
            k = rng.integers(0, len(b), max(1, len(b) // 8))
            b.pos_cov[k] = rng.choice([np.nan, np.inf, 1e200, 1e-300, 0.0, -1.0])
            b.vel_cov[k[::2]] = np.eye(2) * rng.choice([1e-12, 1e12])
        f = Fuser(FusionConfig(ci_criterion=criterion))
        with np.errstate(all='ignore'):
            b = prepared(f, b, 10.0)
            labels = f._clusters(b)
            fused, order, starts = f._fuse_clusters(b, labels)
            want_order, want_starts, want = prev_fuse_clusters(b, labels, criterion)
        assert np.array_equal(order, want_order) and np.array_equal(starts, want_starts)
        for name, val in want.items():
            got = getattr(fused, name)
            assert got.shape == val.shape and got.tobytes() == val.tobytes(), (mode, name)


def test_clip_unit_equals_clip_then_nan_to_zero():
    special = np.array([-0.0, 0.0, np.nan, -np.nan, np.inf, -np.inf, 0.5, -3.0, 7.0, 1.0, 1e-320,
                        -1e-320, np.nextafter(1.0, 2.0), np.nextafter(0.0, -1.0)])
    rng = np.random.default_rng(3)
    for n in (1, 3, 8, 17, 1000):  # scalar tails and SIMD bodies
        r = rng.choice(special, (2, n))
        want = np.clip(r, 0.0, 1.0)
        want = np.where(np.isnan(want), 0.0, want)
        assert CI._clip_unit(r.copy()).tobytes() == want.tobytes()


def test_ci_components_equal_covariance_intersection():
    rng = np.random.default_rng(4)
    n = 500
    xa, xb = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    pa, pb = random_cov(rng, n), random_cov(rng, n)
    pb[:50] = pa[:50]  # identical inputs: the tie goes to w = 0.5
    for crit in ('trace', 'det'):
        (x1, x2), (p11, p12, p22), w = CI._ci_components(
            (xa[:, 0], xa[:, 1]), CI._sym_components(pa), (xb[:, 0], xb[:, 1]),
            CI._sym_components(pb), crit)
        for k in range(0, n, 37):  # one by one, the public function
            x, p, wk = covariance_intersection(xa[k], pa[k], xb[k], pb[k], crit)
            assert np.allclose([x1[k], x2[k]], x) and np.allclose(w[k], wk)
            assert np.allclose([[p11[k], p12[k]], [p12[k], p22[k]]], p)
        assert np.all(w[:50] == 0.5)


def test_fuse_one_place_many_stations_and_one_station():
    rng = np.random.default_rng(12)
    b = random_batch(rng, 30, stations=(1, 2, 3, 4, 5), same_place=True, classes=(1,))
    res = Fuser().fuse(b, 10.0)
    # Identical detections: at least as many fused objects as the busiest station has objects,
    # fewer than the inputs, and never one station twice in a fused object.
    assert np.bincount(b.station).max() <= len(res) < len(b)
    assert sorted(np.concatenate([res.members(k) for k in range(len(res))]).tolist()) == \
        list(range(len(b)))
    for k in range(len(res)):
        st = b.station[res.members(k)]
        assert len(set(st.tolist())) == len(st)
    one = random_batch(rng, 25, stations=(4,), spread=1.0)
    assert len(Fuser().fuse(one, 10.0)) == 25


# -- station store ------------------------------------------------------------------------------
def ref_all_objects(store, include_ego=True):
    parts = []
    for sid in sorted(store.entries):
        e = store.entries[sid]
        parts.append(e.objects)
        if include_ego:
            parts.append(ego_batch(sid, e.ego, e.stamp_s))
    return ObjectBatch.concat(parts)


def test_all_objects_equal_reference_and_cache_invalidation():
    rng = np.random.default_rng(2)
    store = StationStore(expiry_s=1.0)
    assert len(store.all_objects()) == 0
    for sid, n in ((5, 10), (2, 0), (9, 3)):
        b = random_batch(rng, n, stations=(sid,))
        ego = EgoState(position=rng.normal(size=2), yaw=1.0, velocity=rng.normal(size=2))
        store.update(sid, 10.0, ego, b if n else ObjectBatch.empty(), received_s=100.0)
    for inc in (True, False):
        got, want = store.all_objects(inc), ref_all_objects(store, inc)
        for name in FIELDS:
            assert np.array_equal(getattr(got, name), getattr(want, name)), name
    first = store.all_objects()
    assert store.all_objects() is first  # nothing changed: reused
    store.update(2, 10.1, EgoState(position=(1.0, 2.0)), ObjectBatch.empty(), received_s=100.4)
    second = store.all_objects()
    assert second is not first and np.allclose(second.pos[second.station == 2], [1.0, 2.0])
    assert store.expire(101.2) == [5, 9]
    assert np.array_equal(store.all_objects().station, [2])


# -- polar filter ---------------------------------------------------------------------------------
def vehicles_for(rng, k, spread=60.0):
    yaws = [math.pi, -math.pi, math.pi - 1e-3, -math.pi + 1e-3, 3 * math.pi]
    return [(rng.uniform(-spread, spread, 2),
             float(rng.choice(yaws)) if rng.random() < 0.5 else float(rng.uniform(-4, 4)),
             RangeModel(float(rng.uniform(5, 60)),
                        float(rng.choice([2 * math.pi, 7.0, rng.uniform(0.1, 6.0)]))))
            for _ in range(k)]


@pytest.mark.parametrize('seed', range(8))
def test_select_flat_equals_per_vehicle_in_range(seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-80, 80, (int(rng.integers(0, 3000)), 2))
    vehicles = vehicles_for(rng, int(rng.integers(1, 25)))
    # Objects exactly at a vehicle (r = 0) and on the radius along the sector's edge.
    pos, yaw, model = vehicles[0]
    edge = np.array([pos, pos + model.radius_m * np.array([math.cos(yaw), math.sin(yaw)])])
    points = np.concatenate([points, edge])
    want = ref_select(points, vehicles)
    idx, offsets = select_flat(points, vehicles)
    assert offsets[0] == 0 and offsets[-1] == len(idx)
    for k, w in enumerate(want):
        assert np.array_equal(idx[offsets[k]:offsets[k + 1]], w)
    got = select_for_vehicles(points, vehicles)
    assert all(np.array_equal(g, w) and g.dtype == np.int64 for g, w in zip(got, want))


@pytest.mark.parametrize('seed', range(6))
def test_select_flat_grid_equals_tree_and_reference(seed):
    """The grid pre-selection gives what the KD-tree ball query gave (and the per-vehicle
    polar test), also for vehicles far outside the objects, one place, far from the origin."""
    from v2x_perception.rsu import polar_filter as P

    rng = np.random.default_rng(seed)
    for mode in range(5):
        n = int(rng.integers(1, 2000))
        points = rng.uniform(-100, 100, (n, 2))
        vehicles = vehicles_for(rng, int(rng.integers(1, 20)), spread=150.0)
        if mode == 1:
            points = np.round(points)
        elif mode == 2:
            points[:] = points[0]
        elif mode == 3:
            points += 1e6
            vehicles = [(pos + 1e6, yaw, model) for pos, yaw, model in vehicles]
        elif mode == 4:  # objects exactly on the vehicles and on their range edge
            vehicles = [(points[int(rng.integers(0, n))].copy(), yaw, model)
                        for _, yaw, model in vehicles]
            pos, yaw, model = vehicles[0]
            points = np.concatenate(
                [points, [pos + model.radius_m * np.array([math.cos(yaw), math.sin(yaw)])]])
        got = select_flat(points, vehicles)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(P, '_grid_candidates', lambda *args: None)
            tree = select_flat(points, vehicles)
        want = ref_select(points, vehicles)
        for idx, offsets in (got, tree):
            assert idx.dtype == np.int64 and offsets.dtype == np.int64
            assert [idx[offsets[k]:offsets[k + 1]].tolist() for k in range(len(vehicles))] == \
                [w.tolist() for w in want]
    points[0] = np.nan  # non-finite input keeps the KD-tree path
    assert P._grid_candidates(points, np.zeros((1, 2)), np.ones(1)) is None


def prev_localise_flat(batch, idx, offsets, vehicles):
    """The previous localise_flat: batch.take, then the rotations on the taken rows."""
    from v2x_perception.rsu.polar_filter import wrap_angle

    def rotate(p, c, s):
        a, b, e, d = p[:, 0, 0], p[:, 0, 1], p[:, 1, 0], p[:, 1, 1]
        m00, m01, m10, m11 = c * a + s * e, c * b + s * d, c * e - s * a, c * d - s * b
        out = np.empty_like(p)
        out[:, 0, 0], out[:, 0, 1] = m00 * c + m01 * s, m01 * c - m00 * s
        out[:, 1, 0], out[:, 1, 1] = m10 * c + m11 * s, m11 * c - m10 * s
        return out

    out = batch.take(idx)
    owner = np.repeat(np.arange(len(vehicles)), np.diff(offsets))
    ego_pos = np.array([v[0] for v in vehicles], dtype=float).reshape(-1, 2)
    ego_yaw = np.array([v[1] for v in vehicles], dtype=float)
    c, s = np.cos(ego_yaw)[owner], np.sin(ego_yaw)[owner]
    dx, dy = out.pos[:, 0] - ego_pos[owner, 0], out.pos[:, 1] - ego_pos[owner, 1]
    out.pos = np.stack([c * dx + s * dy, c * dy - s * dx], axis=1)
    vx, vy = out.vel[:, 0], out.vel[:, 1]
    out.vel = np.stack([c * vx + s * vy, c * vy - s * vx], axis=1)
    out.pos_cov, out.vel_cov = rotate(out.pos_cov, c, s), rotate(out.vel_cov, c, s)
    out.yaw = wrap_angle(out.yaw - ego_yaw[owner])
    return out


@pytest.mark.parametrize('seed', range(3))
def test_localise_flat_bit_identical_to_previous(seed):
    rng = np.random.default_rng(seed)
    b = random_batch(rng, 600, spread=60.0)
    b.pos_cov[:, 0, 1] += rng.normal(size=len(b))  # asymmetric, as given
    b.vel_cov = np.asfortranarray(b.vel_cov)
    b.source_ids = [['1:%d' % k] for k in range(len(b))]
    vehicles = vehicles_for(rng, 9)
    idx, offsets = select_flat(b.pos, vehicles)
    got = localise_flat(b, idx, offsets, vehicles)
    want = prev_localise_flat(b, idx, offsets, vehicles)
    for name in FIELDS:
        g, w = getattr(got, name), getattr(want, name)
        assert g.shape == w.shape and g.dtype == w.dtype and g.tobytes() == w.tobytes(), name
    assert got.source_ids == want.source_ids


def test_select_edge_cases():
    rng = np.random.default_rng(1)
    vehicles = vehicles_for(rng, 3)
    idx, offsets = select_flat(np.zeros((0, 2)), vehicles)
    assert len(idx) == 0 and offsets.tolist() == [0, 0, 0, 0]
    assert select_for_vehicles(np.zeros((0, 2)), vehicles)[2].size == 0
    assert select_for_vehicles(rng.normal(size=(5, 2)), []) == []
    # All objects in one place, at the vehicle: inside any sector.
    one = [(np.array([1.0, 1.0]), math.pi, RangeModel(1.0, 0.2))]
    assert select_for_vehicles(np.ones((7, 2)), one)[0].tolist() == list(range(7))


@pytest.mark.parametrize('seed', range(4))
def test_localise_flat_equals_global_to_local(seed):
    rng = np.random.default_rng(seed)
    b = random_batch(rng, 400, spread=60.0)
    b.pos_cov[:5, 0, 1] += 0.01  # asymmetric input is rotated as given
    vehicles = vehicles_for(rng, 7)
    sel = ref_select(b.pos, vehicles)
    offsets = np.r_[0, np.cumsum([len(s) for s in sel])]
    flat = localise_flat(b, np.concatenate(sel), offsets, vehicles)
    for k, ((pos, yaw, _), s) in enumerate(zip(vehicles, sel)):
        want = global_to_local(b.take(s), pos, yaw)
        got = flat.take(np.arange(offsets[k], offsets[k + 1]))
        for name in FIELDS:
            assert np.allclose(getattr(got, name), getattr(want, name), rtol=1e-12,
                               atol=1e-12), name
    assert len(localise_flat(b, np.zeros(0, np.int64), np.zeros(3, np.int64), vehicles[:2])) == 0


def test_fused_with_source_equals_contains_source():
    rng = np.random.default_rng(6)
    store = StationStore()
    for sid in (3, 4, 8):
        b = random_batch(rng, 30, stations=(sid,), spread=6.0)
        store.update(sid, 10.0, EgoState(position=rng.normal(size=2)), b, received_s=0.0)
    res = Fuser().fuse(store.all_objects(), 10.0)
    own = res.fused_with_source(batch_mod.EGO_OBJECT_ID)
    assert sorted(own) == [3, 4, 8]
    for sid in (3, 4, 8, 99):
        want = np.flatnonzero(res.contains_source(sid, batch_mod.EGO_OBJECT_ID))
        assert np.array_equal(np.sort(own.get(sid, np.zeros(0, np.int64))), want)
    assert np.array_equal(np.sort(res.fused_with_source(123456).get(3, [])), [])

"""Association helpers of the fusion (steps 2-3): stable small-int sorts, the uniform grid of
candidate pairs, cluster orders and the re-splitting of components that hold a station twice."""

import numpy as np

from v2x_perception.v2x.batch import argsort_pairs, source_key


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

#!/usr/bin/python3
"""Reference for `make bench`: the same scan integration as the C++ core, written in plain
vectorised numpy (exact traversal by sorting each beam's border crossings, hits before free
cells, static/dynamic layers, lazy decay of the active dynamic cells). Reads the scans that
`bench_scan_integration --dump=FILE` wrote and prints the median time per scan.
"""
import json
import sys
import time

import numpy as np

RES, W, H, OX, OY = 0.05, 800, 800, -20.0, -20.0
RANGE_MIN, RANGE_MAX, CLEAR = 0.05, 20.0, 20.0


def logit(p):
    return float(np.log(p / (1 - p)))


L_HIT, L_MISS, L_SLOW, L_MIN, L_MAX, L_FREE = (logit(0.7), logit(0.4), logit(0.505), logit(0.03), logit(0.97),
                                                logit(0.12))
P_DYN_HIT, FREE_FACTOR, TAU, KEEP, P_MIN = 0.8, 0.2, 2.0, 0.1, 0.01


class NumpyGrid:
    def __init__(self):
        n = W * H
        self.l = np.zeros(n, np.float32)
        self.obs = np.zeros(n, bool)
        self.pd = np.zeros(n, np.float32)
        self.td = np.zeros(n, np.float64)
        self.active = np.zeros(0, np.int64)

    def integrate(self, x, y, yaw, stamp, ranges):
        n = ranges.size
        ang = yaw - 0.75 * np.pi + np.arange(n) * (1.5 * np.pi / (n - 1))
        c, s = np.cos(ang), np.sin(ang)
        sx, sy = (x - OX) / RES, (y - OY) / RES
        valid = ~np.isnan(ranges) & (ranges >= RANGE_MIN)
        hit = valid & (ranges < RANGE_MAX)
        r = np.where(hit, ranges, CLEAR)[valid]
        ex, ey = sx + r * c[valid] / RES, sy + r * s[valid] / RES
        # hits
        hx, hy = np.floor(ex[hit[valid]]).astype(int), np.floor(ey[hit[valid]]).astype(int)
        inside = (hx >= 0) & (hy >= 0) & (hx < W) & (hy < H)
        hits = np.unique(hy[inside] * W + hx[inside])
        # exact traversal: all border crossings of each beam, sorted, midpoints -> cells
        dx, dy = ex - sx, ey - sy
        m = int(np.ceil(np.max(np.abs(np.concatenate([dx, dy]))))) + 2
        k = np.arange(m)
        with np.errstate(divide="ignore", invalid="ignore"):
            bx = np.where(dx[:, None] > 0, np.floor(sx) + 1 + k, np.ceil(sx) - 1 - k)
            by = np.where(dy[:, None] > 0, np.floor(sy) + 1 + k, np.ceil(sy) - 1 - k)
            tx = (bx - sx) / dx[:, None]
            ty = (by - sy) / dy[:, None]
        t = np.concatenate([np.zeros((dx.size, 1)), tx, ty, np.ones((dx.size, 1))], axis=1)
        t = np.where(np.isfinite(t) & (t >= 0) & (t <= 1), t, np.inf)
        t.sort(axis=1)
        mid = 0.5 * (t[:, :-1] + t[:, 1:])
        ok = np.isfinite(mid)
        with np.errstate(invalid="ignore"):  # inf * 0 on axis-parallel beams, masked by ok
            px = np.floor(sx + mid * dx[:, None])[ok].astype(int)
            py = np.floor(sy + mid * dy[:, None])[ok].astype(int)
        inside = (px >= 0) & (py >= 0) & (px < W) & (py < H)
        free = np.setdiff1d(np.unique(py[inside] * W + px[inside]), hits, assume_unique=True)
        touched = np.concatenate([hits, free])
        # lazy decay of the touched and active dynamic cells
        for cells in (touched, self.active):
            self.pd[cells] *= np.exp(-np.maximum(stamp - self.td[cells], 0) / TAU).astype(np.float32)
            self.td[cells] = stamp
        # hits: dynamic where seen free before (or still dynamic), static otherwise
        dyn = (self.obs[hits] & (self.l[hits] < L_FREE)) | (self.pd[hits] >= KEEP)
        hd, hs = hits[dyn], hits[~dyn]
        self.pd[hd] = 1 - (1 - self.pd[hd]) * (1 - P_DYN_HIT)
        self.l[hd] = np.minimum(self.l[hd] + L_SLOW, L_MAX)
        self.l[hs] = np.minimum(self.l[hs] + L_HIT, L_MAX)
        # free
        self.l[free] = np.maximum(self.l[free] + L_MISS, L_MIN)
        self.pd[free] *= FREE_FACTOR
        self.obs[touched] = True
        act = np.union1d(self.active, hd)
        self.pd[act[self.pd[act] < P_MIN]] = 0
        self.active = act[self.pd[act] > 0]
        # exports of the touched and active cells
        cells = np.union1d(touched, self.active)
        ps = 1 / (1 + np.exp(-self.l[cells]))
        total = 1 - (1 - ps) * (1 - self.pd[cells])
        return np.digitize(total, [0.1, 0.2, 0.4, 0.75])


def main(path, n_timed=100):
    with open(path, "rb") as f:
        n, b = np.frombuffer(f.read(8), np.int32)
        scans = []
        for _ in range(n):
            x, y, yaw, stamp = np.frombuffer(f.read(32), np.float64)
            scans.append((x, y, yaw, stamp, np.frombuffer(f.read(4 * b), np.float32).astype(np.float64)))
    grid = NumpyGrid()
    for sc in scans:  # warm-up pass, like the C++ benchmark
        grid.integrate(*sc)
    times = []
    for sc in scans[:n_timed]:
        x, y, yaw, stamp, r = sc
        t0 = time.perf_counter()
        grid.integrate(x, y, yaw, stamp + 10.0, r)
        times.append(time.perf_counter() - t0)
    print(json.dumps({"beams": int(b), "median_ms": 1e3 * float(np.median(times)),
                      "p90_ms": 1e3 * float(np.percentile(times, 90))}))


if __name__ == "__main__":
    main(sys.argv[1])

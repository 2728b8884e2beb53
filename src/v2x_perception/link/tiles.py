"""RSUs sharded by area (issue 22): a grid of square tiles in the shared global frame, each
owned by one RSU process, named ``x<i>y<j>`` (the MQTT area of its topics).

How duplicates across tiles are avoided: every vehicle has one *home* tile, the tile its ego
position is in, and is served by that tile's RSU only: it subscribes the down topic of its home
tile alone, and an RSU sends lists, advisories and signal states only to the vehicles whose
reported ego position lies in one of its own tiles. A pedestrian on a border is therefore fused
once per vehicle, by the vehicle's home RSU, whichever side of the border the estimate falls on.
For that RSU to know what its vehicles can see, every vehicle publishes its list to each tile
within ``share_radius_m`` of its position (at least its own detection range plus the RSUs'
delivery radius: an object seen by vehicle R and within the delivery radius of vehicle V has
``|R - V| <=`` that sum, so V's home tile is among R's). Vehicle and RSU decide the home tile from
the same reported position, so they agree; when a vehicle crosses a border it switches its
subscription with its next list, and the new home RSU answers from its next cycle on.
"""

import math
from typing import List, Tuple


class TileGrid:
    """Square tiles of ``size_m`` [m] with tile ``x0y0`` at ``[origin, origin + size)``."""

    def __init__(self, size_m: float, origin_x_m: float = 0.0, origin_y_m: float = 0.0):
        if not (size_m > 0.0 and math.isfinite(size_m)):
            raise ValueError('tile size must be > 0, got %r' % size_m)
        if not (math.isfinite(origin_x_m) and math.isfinite(origin_y_m)):
            raise ValueError('tile origin must be finite')
        self.size_m, self.origin = float(size_m), (float(origin_x_m), float(origin_y_m))

    def index(self, x: float, y: float) -> Tuple[int, int]:
        return (math.floor((x - self.origin[0]) / self.size_m),
                math.floor((y - self.origin[1]) / self.size_m))

    @staticmethod
    def name(i: int, j: int) -> str:
        return 'x%dy%d' % (i, j)

    def tile_of(self, x: float, y: float) -> str:
        """The name of the tile holding (x, y); ValueError for a non-finite position."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError('position (%r, %r) is not finite' % (x, y))
        return self.name(*self.index(x, y))

    def tiles_within(self, x: float, y: float, radius_m: float) -> List[str]:
        """The tiles with a point within ``radius_m`` of (x, y), the one holding it first."""
        home = self.tile_of(x, y)
        (i0, j0), (i1, j1) = self.index(x - radius_m, y - radius_m), self.index(x + radius_m, y + radius_m)
        out = [home]
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                # Nearest point of the tile's square to (x, y).
                ax, ay = self.origin[0] + i * self.size_m, self.origin[1] + j * self.size_m
                dx = max(ax - x, 0.0, x - (ax + self.size_m))
                dy = max(ay - y, 0.0, y - (ay + self.size_m))
                name = self.name(i, j)
                if dx * dx + dy * dy <= radius_m * radius_m and name != home:
                    out.append(name)
        return out

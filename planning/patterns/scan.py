"""SCAN (the paper's ref. [15]): parallel lanes at most r apart across the cell.

The lanes lie on the global lane lattice (lanes.py): r/2 + j r from the grid origin, so a cell
side that is a multiple of r gets l/r lanes half a spacing from its edges, the beacon never flies
along an edge that an obstacle may touch, and the lanes of neighbouring cells in a row are at the
same offsets. Each lane spans the cell from edge to edge. Of the 8 sweeps the one with the least
(entry point -> start) + (end -> exit hint) is flown (ends.py): entering at the end of the lane
the previous cell left on, that lane is continued, so neighbours in a row join into one transect
(the mission merges the collinear points into one leg).

One cell's pattern is k*l + (k - 1)*r long with k = l/r (l^2/r + l - r); the paper's eq. (3)
counts l/r + 1 lanes and l/r connectors, l*(l/r + 2). Parity: k lanes starting on one side end
on the same side if k is even, on the opposite side if k is odd, so an odd k cannot leave on the
side it entered (nor an even k on the opposite side, with lanes along that direction).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from planning.patterns.ends import cheapest, detour
from planning.patterns.lanes import Sweep, sweeps

Point = tuple[float, float]


def sweep_cost(entry: Point, exit_hint: Point | None, s: Sweep) -> float:
    return detour(entry, s.first, s.last, exit_hint)


def pattern(
    bounds: tuple[float, float, float, float],
    entry_point: Point,
    exit_hint: Point | None,
    r: float,
    origin: Point | None = None,
) -> np.ndarray:
    """The SCAN points of one cell, (2k, 2), in flying order.

    Plain floats and lists: this runs once per empty cell, where numpy's per-call overhead on a
    handful of points would dominate.
    """
    best = cheapest(sweeps(bounds, r, origin), partial(sweep_cost, entry_point, exit_hint))
    return np.array(best.points())

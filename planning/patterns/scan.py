"""SCAN (the paper's ref. [15]): parallel lanes at most r apart across the cell.

k = ceil(side / r) lanes, evenly spaced side / k apart and half a spacing from the cell's edges, so
the lanes of neighbouring cells continue one evenly spaced pattern and the beacon never flies along
an edge that an obstacle may touch. Each lane spans the cell from edge to edge. Of the 8
boustrophedons (lanes along x or y, first lane on either side, first lane flown either way) the one
with the least (entry point -> start) + (end -> exit hint) is flown; ties go to the first in that
enumeration, so the choice is reproducible.

One cell's pattern is k*l + (k - 1)*l/k long (k = l/r: l^2/r + l - r); the paper's eq. (3) counts
l/r + 1 lanes and l/r connectors, l*(l/r + 2).
"""

from __future__ import annotations

import math

import numpy as np


def lanes(side: float, r: float) -> int:
    """Number of lanes for a cell side: the smallest count whose spacing is <= r."""
    return max(1, math.ceil(side / r - 1e-9))


def pattern(
    bounds: tuple[float, float, float, float],
    entry_point: tuple[float, float],
    exit_hint: tuple[float, float] | None,
    r: float,
) -> np.ndarray:
    """The SCAN points of one cell, (2k, 2), in flying order.

    Plain floats and lists: this runs once per empty cell, where numpy's per-call overhead on a
    handful of points would dominate.
    """
    if not r > 0:
        raise ValueError(f"resolution {r} m must be > 0")
    x0, y0, x1, y1 = (float(b) for b in bounds)
    ex, ey = entry_point
    best_cost, best = math.inf, None
    for axis, (a, b, lo, hi) in enumerate(((x0, x1, y0, y1), (y0, y1, x0, x1))):
        k = lanes(hi - lo, r)
        step = (hi - lo) / k
        across = [lo + (i + 0.5) * step for i in range(k)]
        for lanes_order in (across, across[::-1]):
            for start, other in ((a, b), (b, a)):
                end = start if k % 2 == 0 else other
                p0 = (start, lanes_order[0]) if axis == 0 else (lanes_order[0], start)
                p1 = (end, lanes_order[-1]) if axis == 0 else (lanes_order[-1], end)
                cost = math.hypot(p0[0] - ex, p0[1] - ey)
                if exit_hint is not None:
                    cost += math.hypot(p1[0] - exit_hint[0], p1[1] - exit_hint[1])
                if cost < best_cost - 1e-9:
                    best_cost, best = cost, (axis, lanes_order, start, other)
    axis, lanes_order, start, other = best
    pts = []
    for i, c in enumerate(lanes_order):
        u, v = (start, other) if i % 2 == 0 else (other, start)
        pts += [(u, c), (v, c)] if axis == 0 else [(c, u), (c, v)]
    return np.array(pts)

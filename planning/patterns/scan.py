"""SCAN (the paper's ref. [15]): parallel lanes at most r apart across the cell.

The lanes lie on the global lane lattice (lanes.py): r/2 + j r from the grid origin, so a cell
side that is a multiple of r gets l/r lanes half a spacing from its edges, the beacon never flies
along an edge that an obstacle may touch, and the lanes of neighbouring cells in a row are at the
same offsets. Each lane spans the cell from edge to edge. Of the 8 sweeps the one that starts and
ends on the sides facing the previous and next cell with the least (entry point -> start) +
(end -> exit hint) is flown (ends.py): entering at the end of the lane the previous cell left on,
it goes on along that lane, so neighbours in a row join into transects (the mission merges the
collinear points into one leg).

One cell's pattern is k*l + (k - 1)*r long with k = l/r (l^2/r + l - r); the paper's eq. (3)
counts l/r + 1 lanes and l/r connectors, l*(l/r + 2). Parity: k lanes starting on one side end
on the same side if k is even, on the opposite side if k is odd, so an odd k cannot leave on the
side it entered (nor an even k on the opposite side, with lanes along that direction).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from planning.patterns.ends import Cost, Ends, cheapest
from planning.patterns.frame import Framed, frozen
from planning.patterns.lanes import Sweep, lattice_phase, sweeps

Point = tuple[float, float]


def sweep_cost(ends: Ends, s: Sweep) -> Cost:
    return ends.cost(s.first, s.last)


def compute(
    w: float, h: float, r: float, entry: Point, exit_hint: Point | None, phase: Point
) -> np.ndarray:
    """The SCAN points of a w x h cell in its own frame, (2k, 2), in flying order."""
    box = (0.0, 0.0, w, h)
    best = cheapest(sweeps(box, r, phase), partial(sweep_cost, Ends(box, entry, exit_hint)))
    return frozen(best.points())


pattern = Framed(compute, lattice_phase)

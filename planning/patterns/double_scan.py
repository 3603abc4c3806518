"""DOUBLE-SCAN (the paper's ref. [15]): SCAN along one axis, then SCAN along the other.

Both passes use SCAN's lanes on the global lattice (lanes.py), so every point of the cell is
within r/2 of either pass and nodes see the beacon from two directions (fewer collinear virtual
beacons). Of the 32 pairs of sweeps (the passes along different axes) the one that starts
and ends on the sides facing the previous and next cell with the least transit in, between the
passes and out towards the next cell is flown (ends.py). The leg between the passes (up to the
cell's diagonal where the lane parity demands it) lets any pair of sides be served.
Length: about twice SCAN's, 2 l^2/r + 2 (l - r) plus the leg between the passes.
"""

from __future__ import annotations

import math
from functools import partial
from itertools import product

import numpy as np

from planning.patterns.ends import Cost, Ends, cheapest
from planning.patterns.frame import Framed, frozen
from planning.patterns.lanes import Sweep, lattice_phase, sweeps

Point = tuple[float, float]


def pair_cost(ends: Ends, pair: tuple[Sweep, Sweep]) -> Cost:
    a, b = pair
    sides, transit = ends.cost(a.first, b.last)
    return sides, transit + math.hypot(b.first[0] - a.last[0], b.first[1] - a.last[1])


def compute(
    w: float, h: float, r: float, entry: Point, exit_hint: Point | None, phase: Point
) -> np.ndarray:
    """The DOUBLE-SCAN points of a w x h cell in its own frame, in flying order."""
    box = (0.0, 0.0, w, h)
    options = list(sweeps(box, r, phase))
    pairs = ((a, b) for a, b in product(options, options) if a.axis != b.axis)
    first, second = cheapest(pairs, partial(pair_cost, Ends(box, entry, exit_hint)))
    return frozen(first.points() + second.points())


pattern = Framed(compute, lattice_phase)

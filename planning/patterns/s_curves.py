"""S-CURVES (the paper's ref. [17]): SCAN whose lanes are 'S' curves instead of straight lines.

Each lane is a chain of half circles of diameter w <= r/2 bulging alternately to either side of
the SCAN lane (radius <= r/4), sampled as points with at most r/10 chord error, so the beacon's
positions along a lane are not collinear. The lanes are SCAN's (lanes.py, kept a radius inside
the edges) and the bulges alternate by their absolute index along the lattice, so every lane of
every cell has the same shape, two neighbouring lanes are one shape <= r apart and a lane goes on
in the next cell's lane in phase. Coverage: every point of the cell within r/2 + w/2 <= 3r/4
of the path. Length: SCAN's with every lane q sin(pi/2q) times as long for q chords per half
circle (sqrt 2 at r/4 radius and r/10 error, at most pi/2).
"""

from __future__ import annotations

import math
from functools import lru_cache, partial
from typing import Any

import numpy as np

from planning.patterns.ends import Ends, cheapest
from planning.patterns.frame import Framed, frozen
from planning.patterns.lanes import Sweep, lattice_phase, sweeps
from planning.patterns.scan import sweep_cost

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]
CHORD_ERROR = 0.1  # of r: the largest gap between a sampled arc and the true one


def half_waves(length: float, r: float) -> int:
    """Half circles along a lane: the fewest whose diameter is <= r/2."""
    return max(1, math.ceil(length / (r / 2) - 1e-9))


@lru_cache(maxsize=256)
def wave(length: float, r: float, odd: bool) -> np.ndarray:
    """(m, 2) one lane along its axis from 0 to `length`: (along, across offset), the first half
    circle bulging to -across if `odd`, else to +across."""
    h = half_waves(length, r)
    rho = length / h / 2
    e = CHORD_ERROR * r
    q = 1 if rho <= e else math.ceil(math.pi / (2 * math.acos(1 - e / rho)))
    phi = math.pi * (1 - np.arange(1, q + 1) / q)  # from the left end of a half circle rightwards
    i = np.arange(h)[:, None]
    along = (i + 0.5) * 2 * rho + rho * np.cos(phi)
    side = np.where((i + odd) % 2 == 0, 1.0, -1.0)
    across = side * rho * np.sin(phi)
    out = np.column_stack([np.r_[0.0, along.ravel()], np.r_[0.0, across.ravel()]])
    out[-1] = (length, 0.0)  # exact end: the lane meets the next cell's lane on the edge
    return out


def wave_phase(bounds: np.ndarray, r: float, origin: Any) -> list[tuple[float, float, int, int]]:
    """The lattice's anchor in each cell's frame (lanes.lattice_phase) and, along x and along y,
    the parity of the absolute index of the cell's first half circle (bounds (m, 4); origin a
    point or one per cell)."""
    sides = bounds[:, 2:] - bounds[:, :2]
    lengths, at = np.unique(sides, return_inverse=True)  # a grid's cells share a few lengths
    waves = np.array([half_waves(v, r) for v in lengths.tolist()], dtype=float)
    wide = sides / waves[at.reshape(sides.shape)]
    odd = np.remainder(np.rint((bounds[:, :2] - np.asarray(origin)) / wide), 2).astype(int)
    return [(*a, *b) for a, b in zip(lattice_phase(bounds, r, origin), odd.tolist())]


def lane_points(s: Sweep, i: int, length: float, width: float, r: float, odd: int) -> np.ndarray:
    """Lane i of sweep s as S-curve points in flying order, in the cell's frame (straight if the
    cell is too narrow across for a half circle: only cells narrower than 3r/4)."""
    c = s.across[i]
    radius = length / half_waves(length, r) / 2
    shape = wave(length, r, bool(odd))
    if c - radius < -1e-9 or c + radius > width + 1e-9:
        shape = np.array([[0.0, 0.0], [length, 0.0]])
    pts = np.column_stack([shape[:, 0], c + shape[:, 1]])
    if (s.start > s.other) != (i % 2 == 1):  # this lane is flown from `length` back to 0
        pts = pts[::-1]
    return pts if s.axis == 0 else pts[:, ::-1]


def compute(
    w: float, h: float, r: float, entry: Point, exit_hint: Point | None,
    phase: tuple[float, float, int, int],
) -> np.ndarray:  # fmt: skip
    """The S-CURVES points of a w x h cell in its own frame, in flying order."""
    box = (0.0, 0.0, w, h)
    margins = (w / half_waves(w, r) / 2, h / half_waves(h, r) / 2)
    options = sweeps(box, r, phase[:2], margins)
    best = cheapest(options, partial(sweep_cost, Ends(box, entry, exit_hint)))
    length, width = (w, h) if best.axis == 0 else (h, w)
    odd = phase[2 + best.axis]
    lanes = [lane_points(best, i, length, width, r, odd) for i in range(len(best.across))]
    return frozen(np.concatenate(lanes))


pattern = Framed(compute, wave_phase)

"""Lanes of the scan family (SCAN, DOUBLE-SCAN, S-CURVES) on one global lane lattice.

Lane offsets are the lattice anchor + r/2 + j r (anchor: the grid origin), so the lanes of every
cell, and of any part of a cell, lie at the same absolute offsets and the lanes of neighbouring
cells continue each other into transects. Only lattice lanes strictly inside the cell are flown;
where the lattice leaves more than r/2 of the cell beyond its outermost lane (a cell side that is
not a multiple of r, or a part of a cell), one extra lane r/2 from that edge closes the gap. No
point of the cell is then farther than r/2 from a lane, and lanes are at most r apart.

A sweep is one boustrophedon over these lanes: lanes along x (offsets are y values) or along y,
first lane on either side, first lane flown either way; the 8 sweeps are enumerated in a fixed
order so that choosing among them (ends.cheapest) is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from planning.patterns.frame import snapped_pairs

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]


def offsets(lo: float, hi: float, r: float, anchor: float, margin: float = 0.0) -> list[float]:
    """Lane offsets across [lo, hi], increasing: lattice lanes at least `margin` inside the
    edges (and never on them), plus the gap-closing lanes described above."""
    if not r > 0:
        raise ValueError(f"resolution {r} m must be > 0")
    eps = 1e-9 * (abs(lo) + abs(hi) + r)
    base = anchor + r / 2
    first = math.ceil((lo + margin + eps - base) / r)
    last = math.floor((hi - margin - eps - base) / r)
    out = [base + j * r for j in range(first, last + 1)]
    mid = (lo + hi) / 2
    if not out or out[0] - lo > r / 2 + eps:
        out.insert(0, min(lo + r / 2, mid))
    if hi - out[-1] > r / 2 + eps:
        out.append(max(hi - r / 2, mid))
    return out


class Sweep:
    """One boustrophedon: lanes along `axis` (0: x, 1: y) at `across` offsets in flying order,
    the first lane flown from `start` to `other` (coordinates along the axis), the next back.
    A plain class with its ends computed once: a cell weighs all 8 of its sweeps."""

    __slots__ = ("axis", "across", "start", "other", "first", "last")

    def __init__(self, axis: int, across: list[float], start: float, other: float) -> None:
        self.axis, self.across, self.start, self.other = axis, across, start, other
        end = start if len(across) % 2 == 0 else other
        self.first = self.point(start, across[0])
        self.last = self.point(end, across[-1])

    def point(self, along: float, across: float) -> Point:
        return (along, across) if self.axis == 0 else (across, along)

    def lanes(self) -> Iterator[tuple[Point, Point]]:
        """Each lane's first and last point in flying order."""
        for i, c in enumerate(self.across):
            u, v = (self.start, self.other) if i % 2 == 0 else (self.other, self.start)
            yield self.point(u, c), self.point(v, c)

    def points(self) -> list[Point]:
        """The straight-lane polyline: every lane's two ends, in flying order."""
        return [p for lane in self.lanes() for p in lane]


def lattice_phase(bounds: np.ndarray, r: float, origin: Any) -> list[tuple[float, float]]:
    """Where the lattice lies relative to each cell (bounds (m, 4); origin a point or one per
    cell): its anchor in the cell's frame, modulo r."""
    return snapped_pairs(np.remainder(np.asarray(origin) - bounds[:, :2], r))


def sweeps(
    bounds: Bounds,
    r: float,
    origin: Point | None = None,
    margins: tuple[float, float] = (0.0, 0.0),
) -> Iterator[Sweep]:
    """The 8 sweeps of a cell (lanes along x first). origin anchors the lattice (None: the
    cell's own south-west corner); margins[axis] keeps the lanes along that axis so far inside
    the edges they run beside (S-CURVES' amplitude)."""
    x0, y0, x1, y1 = (float(b) for b in bounds)
    ox, oy = (x0, y0) if origin is None else (float(origin[0]), float(origin[1]))
    for axis, (a, b, lo, hi, anchor) in enumerate(((x0, x1, y0, y1, oy), (y0, y1, x0, x1, ox))):
        across = offsets(lo, hi, r, anchor, margins[axis])
        for order in (across, across[::-1]):
            for start, other in ((a, b), (b, a)):
                yield Sweep(axis, order, start, other)

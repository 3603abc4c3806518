"""HILBERT (the paper's ref. [15]): the Hilbert curve through the cell's 2^n x 2^n sub-cells.

The order n is the smallest whose sub-cell pitch (side / 2^n) is <= r, so every point of the
cell is within pitch / sqrt 2 <= r / sqrt 2 of a sub-cell centre on the path. The curve runs from
one corner sub-cell to an adjacent corner one; of its 8 images under the square's symmetries
(any corner to either adjacent corner) the one with the least transit in from the entry point
and out towards the next cell is flown (ends.py), so it enters at a corner on the side facing the
previous cell and leaves at a corner on the side facing the next, even the same side.
Length: (4^n - 1) pitch = 2^n l - pitch, between l^2/r - l and 2 l^2/r.
"""

from __future__ import annotations

from functools import lru_cache, partial

import numpy as np

from planning.patterns.ends import Cost, Ends, cheapest
from planning.patterns.frame import Framed, frozen

Point = tuple[float, float]


def order(side: float, r: float) -> int:
    """2^n for the smallest n whose pitch side / 2^n is <= r."""
    if not r > 0:
        raise ValueError(f"resolution {r} m must be > 0")
    k = 1
    while side / k > r * (1 + 1e-12):
        k *= 2
    return k


@lru_cache(maxsize=32)
def curve(k: int) -> np.ndarray:
    """(k*k, 2) sub-cell (column, row) of the Hilbert curve of side k (a power of two), from
    (0, 0) to (k - 1, 0); the iterative d -> (x, y) construction, vectorised over d."""
    t = np.arange(k * k, dtype=np.int64)
    x = np.zeros_like(t)
    y = np.zeros_like(t)
    s = 1
    while s < k:
        rx = (t // 2) & 1
        ry = (t ^ rx) & 1
        flip = (ry == 0) & (rx == 1)
        x = np.where(flip, s - 1 - x, x)
        y = np.where(flip, s - 1 - y, y)
        x, y = np.where(ry == 0, y, x), np.where(ry == 0, x, y)
        x, y = x + s * rx, y + s * ry
        t //= 4
        s *= 2
    return np.column_stack([x, y])


@lru_cache(maxsize=32)
def images(k: int) -> tuple[np.ndarray, ...]:
    """The curve under the 8 symmetries of the square (identity first)."""
    i, j = curve(k).T
    m = k - 1
    pairs = ((i, j), (m - i, j), (i, m - j), (m - i, m - j),
             (j, i), (m - j, i), (j, m - i), (m - j, m - i))  # fmt: skip
    return tuple(np.column_stack(p) for p in pairs)


@lru_cache(maxsize=32)
def corners(k: int) -> tuple[tuple[int, int, int, int], ...]:
    """Each image's first and last sub-cell (column, row, column, row)."""
    return tuple(tuple(ij[[0, -1]].ravel().tolist()) for ij in images(k))


def ends_cost(
    ends: Ends, x0: float, y0: float, px: float, py: float, abcd: tuple[int, int, int, int]
) -> Cost:
    a, b, c, d = abcd
    first = (x0 + (a + 0.5) * px, y0 + (b + 0.5) * py)
    last = (x0 + (c + 0.5) * px, y0 + (d + 0.5) * py)
    return ends.cost(first, last)


def compute(
    w: float, h: float, r: float, entry: Point, exit_hint: Point | None, phase: None
) -> np.ndarray:
    """The HILBERT points of a w x h cell in its own frame, (4^n, 2), in flying order."""
    k = order(max(w, h), r)
    px, py = w / k, h / k
    cost = partial(ends_cost, Ends((0.0, 0.0, w, h), entry, exit_hint), 0.0, 0.0, px, py)
    ij = images(k)[corners(k).index(cheapest(corners(k), cost))]
    return frozen(np.column_stack([(ij[:, 0] + 0.5) * px, (ij[:, 1] + 0.5) * py]))


pattern = Framed(compute)

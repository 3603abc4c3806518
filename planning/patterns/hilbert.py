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

from planning.patterns.ends import cheapest, detour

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


def ends_cost(
    x0: float, y0: float, px: float, py: float,
    entry: Point, exit_hint: Point | None, ij: np.ndarray,
) -> float:  # fmt: skip
    (a, b), (c, d) = ij[0].tolist(), ij[-1].tolist()
    first = (x0 + (a + 0.5) * px, y0 + (b + 0.5) * py)
    last = (x0 + (c + 0.5) * px, y0 + (d + 0.5) * py)
    return detour(entry, first, last, exit_hint)


def pattern(
    bounds: tuple[float, float, float, float],
    entry_point: Point,
    exit_hint: Point | None,
    r: float,
) -> np.ndarray:
    """The HILBERT points of one cell, (4^n, 2), in flying order."""
    x0, y0, x1, y1 = (float(b) for b in bounds)
    k = order(max(x1 - x0, y1 - y0), r)
    px, py = (x1 - x0) / k, (y1 - y0) / k
    ij = cheapest(images(k), partial(ends_cost, x0, y0, px, py, entry_point, exit_hint))
    return np.column_stack([x0 + (ij[:, 0] + 0.5) * px, y0 + (ij[:, 1] + 0.5) * py])

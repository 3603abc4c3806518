"""A pattern computed once per cell shape: in the cell's own frame, cached, then placed.

The cells of one grid share their size and, relative to themselves, the few points the beacon
enters from (the previous cell's last point, a shared corner) and heads for (a neighbour's
centre), so a pattern computed in the cell's frame (south-west corner at (0, 0)) repeats: the
cache turns the per-cell cost into a dictionary look-up and one translation (of all cells at once
in a complete trajectory, which places only each cell's first and last point as it walks on).
Relative inputs are rounded to 1e-9 m, far below any resolution; the placed points are clipped
to the closed cell so that rounding never puts one outside.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from functools import lru_cache
from typing import Any

import numpy as np

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]
Compute = Callable[[float, float, float, Point, "Point | None", Hashable], np.ndarray]
Phase = Callable[[Bounds, float, Point], Hashable]
GRAIN = 1e-9  # m


def snap(v: float) -> float:
    """v to the nearest multiple of GRAIN (a cache key; faster than round(v, 9))."""
    return math.floor(v / GRAIN + 0.5) * GRAIN


def _relative(p: Point, x0: float, y0: float) -> Point:
    """p in the frame with its origin at (x0, y0), snapped."""
    return snap(p[0] - x0), snap(p[1] - y0)


def no_phase(bounds: Bounds, r: float, origin: Point) -> Hashable:
    """For patterns that depend on the cell alone (not on a lattice of the whole grid)."""
    return None


def place(points: np.ndarray, low: Any, high: Any) -> np.ndarray:
    """Points in their cells' frames moved to the cells (`low`, `high`: the south-west and
    north-east corner, of the one cell or of each point's) and clipped to the closed cells."""
    out = points + low
    np.minimum(out, high, out=out)
    return np.maximum(out, low, out=out)


def _with_ends(points: np.ndarray) -> tuple[np.ndarray, Point, Point]:
    """A cached result with its first and last point as floats, for placing them alone."""
    return points, tuple(points[0].tolist()), tuple(points[-1].tolist())


def _placed(p: Point, box: Bounds) -> Point:
    """place() of one point, in floats (the same IEEE sums and comparisons)."""
    x0, y0, x1, y1 = box
    x, y = p[0] + x0, p[1] + y0
    x, y = (x1 if x > x1 else x), (y1 if y > y1 else y)
    return (x0 if x < x0 else x), (y0 if y < y0 else y)


class Framed:
    """A registry pattern from `compute(w, h, r, entry, exit_hint, phase) -> points` in the cell's
    frame; `phase(bounds, r, origin)` says where the grid's lattice lies relative to the cell."""

    def __init__(self, compute: Compute, phase: Phase = no_phase) -> None:
        self._cached = lru_cache(maxsize=8192)(lambda *key: _with_ends(compute(*key)))
        self._phase = phase
        self.__module__, self.__doc__ = compute.__module__, compute.__doc__

    def in_cell(
        self,
        bounds: Bounds,
        entry_point: Point,
        exit_hint: Point | None,
        r: float,
        origin: Point | None = None,
    ) -> tuple[np.ndarray, Point, Point]:
        """The cell's points in its own frame (cached, read-only) and the first and last of them
        placed: a complete trajectory walks on from the ends and places all cells at once."""
        box = x0, y0, x1, y1 = tuple(map(float, bounds))
        if not r > 0:
            raise ValueError(f"resolution {r} m must be > 0")
        anchor = (x0, y0) if origin is None else (float(origin[0]), float(origin[1]))
        entry = _relative(entry_point, x0, y0)
        ahead = None if exit_hint is None else _relative(exit_hint, x0, y0)
        size = _relative((x1, y1), x0, y0)
        rel, first, last = self._cached(*size, float(r), entry, ahead, self._phase(box, r, anchor))
        return rel, _placed(first, box), _placed(last, box)

    def __call__(
        self,
        bounds: Bounds,
        entry_point: Point,
        exit_hint: Point | None,
        r: float,
        origin: Point | None = None,
    ) -> np.ndarray:
        x0, y0, x1, y1 = map(float, bounds)
        return place(self.in_cell(bounds, entry_point, exit_hint, r, origin)[0], (x0, y0), (x1, y1))


def frozen(points: np.ndarray | list) -> np.ndarray:
    """A cached result: read-only, so that no caller can change what later cells get."""
    out = np.array(points, dtype=float).reshape(-1, 2)
    out.flags.writeable = False
    return out

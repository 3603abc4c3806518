"""A pattern computed once per cell shape: in the cell's own frame, cached, then placed.

The cells of one grid share their size and, relative to themselves, the few points the beacon
enters from (the previous cell's last point, a shared corner) and heads for (a neighbour's
centre), so a pattern computed in the cell's frame (south-west corner at (0, 0)) repeats: the
cache turns the per-cell cost into a dictionary look-up and one translation. Relative inputs are
rounded to 1e-9 m, far below any resolution; the placed points are clipped to the closed cell so
that rounding never puts one outside.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from functools import lru_cache

import numpy as np

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]
Compute = Callable[[float, float, float, Point, "Point | None", Hashable], np.ndarray]
Phase = Callable[[Bounds, float, Point], Hashable]
GRAIN = 1e-9  # m


def snap(v: float) -> float:
    """v to the nearest multiple of GRAIN (a cache key; faster than round(v, 9))."""
    return math.floor(v / GRAIN + 0.5) * GRAIN


def no_phase(bounds: Bounds, r: float, origin: Point) -> Hashable:
    """For patterns that depend on the cell alone (not on a lattice of the whole grid)."""
    return None


def framed(compute: Compute, phase: Phase = no_phase) -> Callable[..., np.ndarray]:
    """A registry pattern from `compute(w, h, r, entry, exit_hint, phase) -> points` in the cell's
    frame; `phase(bounds, r, origin)` says where the grid's lattice lies relative to the cell."""
    cached = lru_cache(maxsize=8192)(compute)

    def pattern(
        bounds: Bounds,
        entry_point: Point,
        exit_hint: Point | None,
        r: float,
        origin: Point | None = None,
    ) -> np.ndarray:
        x0, y0, x1, y1 = (float(b) for b in bounds)
        if not r > 0:
            raise ValueError(f"resolution {r} m must be > 0")
        anchor = (x0, y0) if origin is None else (float(origin[0]), float(origin[1]))
        entry = (snap(entry_point[0] - x0), snap(entry_point[1] - y0))
        ahead = None if exit_hint is None else (snap(exit_hint[0] - x0), snap(exit_hint[1] - y0))
        box = (x0, y0, x1, y1)
        rel = cached(snap(x1 - x0), snap(y1 - y0), float(r), entry, ahead, phase(box, r, anchor))
        out = rel + (x0, y0)
        np.minimum(out, (x1, y1), out=out)
        return np.maximum(out, (x0, y0), out=out)

    pattern.__module__, pattern.__doc__ = compute.__module__, compute.__doc__
    pattern.__qualname__ = pattern.__name__ = "pattern"
    return pattern


def frozen(points: np.ndarray | list) -> np.ndarray:
    """A cached result: read-only, so that no caller can change what later cells get."""
    out = np.array(points, dtype=float).reshape(-1, 2)
    out.flags.writeable = False
    return out

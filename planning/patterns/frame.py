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
# phase(bounds, r, origin): bounds (m, 4) of m cells, origin a point or (m, 2) -> m keys
Phase = Callable[[np.ndarray, float, Any], list[Hashable]]
GRAIN = 1e-9  # m


def snap(v: float) -> float:
    """v to the nearest multiple of GRAIN (a cache key; faster than round(v, 9))."""
    return math.floor(v / GRAIN + 0.5) * GRAIN


def snap_all(v: np.ndarray) -> np.ndarray:
    """snap() of every element: the same IEEE operations, for the keys of many cells at once."""
    return np.floor(v / GRAIN + 0.5) * GRAIN


def snapped_pairs(v: np.ndarray) -> list[Point]:
    """(m, 2) snapped to m tuples of Python floats (cache keys, as the one-cell path makes)."""
    return list(zip(*snap_all(v).T.tolist()))


def _relative(p: Point, x0: float, y0: float) -> Point:
    """p in the frame with its origin at (x0, y0), snapped."""
    return snap(p[0] - x0), snap(p[1] - y0)


def no_phase(bounds: np.ndarray, r: float, origin: Any) -> list[Hashable]:
    """For patterns that depend on the cell alone (not on a lattice of the whole grid)."""
    return [None] * len(bounds)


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


class _Cells:
    """The per-cell inputs of Framed.in_cells, made cache keys on demand, and the class of each
    cell: cells of one class have equal keys but for a chained entry."""

    def __init__(
        self,
        bounds: np.ndarray,
        entries: np.ndarray,
        chained: np.ndarray,
        exits: np.ndarray,
        phases: list[Hashable],
    ) -> None:
        low = bounds[:, :2]
        self.bounds, self.phases, self.chained = bounds, phases, chained.tolist()
        self.sizes, self.given, self.ahead = (
            snap_all(p - low) for p in (bounds[:, 2:], entries, exits)
        )
        ids: dict[Hashable, int] = {}  # equal as cache keys: one id
        phase = [ids.setdefault(p, len(ids)) for p in phases]
        move = np.sign(np.diff(low, axis=0, prepend=low[:1]))
        self.classes = _classes(
            np.column_stack(
                [self.sizes, self.ahead, phase, chained,
                 np.where(chained[:, None], move, self.given)]
            )
        ).tolist()  # fmt: skip

    def key(self, k: int, r: float, entry: Point) -> tuple:
        """Cell k's cache key entering at `entry` (in its frame)."""
        e, f = self.ahead[k].tolist()
        return (*self.sizes[k].tolist(), r, entry, None if e != e else (e, f), self.phases[k])

    def entry(self, k: int, end: Point | None) -> Point:
        """Cell k's entry: its given one, or where the cell before ends (`end`, in that cell's
        frame) where chained."""
        if not self.chained[k]:
            return tuple(self.given[k].tolist())
        x, y = _placed(end, tuple(self.bounds[k - 1].tolist()))
        return snap(x - float(self.bounds[k, 0])), snap(y - float(self.bounds[k, 1]))


def _classes(rows: np.ndarray) -> np.ndarray:
    """A class id per row: rows of equal bytes share one (equal values; -0.0 and 0.0 apart)."""
    rows = np.ascontiguousarray(rows, dtype=float)
    raw = rows.view(np.dtype((np.void, rows.itemsize * rows.shape[1]))).ravel()
    return np.unique(raw, return_inverse=True)[1].ravel()


class Framed:
    """A registry pattern from `compute(w, h, r, entry, exit_hint, phase) -> points` in the cell's
    frame; `phase(bounds, r, origin)` says where the grid's lattice lies relative to the cell."""

    def __init__(self, compute: Compute, phase: Phase = no_phase) -> None:
        self._cached = lru_cache(maxsize=8192)(lambda *key: _with_ends(compute(*key)))
        self._phase = phase
        self.__module__, self.__doc__ = compute.__module__, compute.__doc__

    def in_cells(
        self,
        bounds: np.ndarray,
        entries: np.ndarray,
        chained: np.ndarray,
        exits: np.ndarray,
        r: float,
        origin: Point | None = None,
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """Cells flown one after another (bounds (m, 4)): each one's points in its own frame
        (cached, read-only) and the first and last of them placed, (m, 2) each. A cell enters
        from entries[k], or where the cell before it ends where chained[k]; exits[k] is its exit
        hint (NaN: none). A complete trajectory walks on from the ends and places all cells at
        once.

        Why two walks: a grid's cells fall into a few classes (size, hint, phase, and the move
        from the cell before or the entry), so `_guess` looks each cell up by (pattern of the
        cell before, class); a chained entry is a float sum that could, in principle, round
        differently in another cell of the class, so every entry is then recomputed at once and
        compared, and `_exact` (one cache key per cell) walks again if one differs."""
        if not r > 0:
            raise ValueError(f"resolution {r} m must be > 0")
        r = float(r)
        low, high = bounds[:, :2], bounds[:, 2:]
        anchor = low if origin is None else (float(origin[0]), float(origin[1]))
        cells = _Cells(bounds, entries, chained, exits, self._phase(bounds, r, anchor))
        results, which = self._guess(cells, r)
        used = np.array([entry for _, entry in results]).reshape(-1, 2)
        last = place(np.array([res[2] for res, _ in results]).reshape(-1, 2)[which], low, high)
        k = np.flatnonzero(chained)
        if not (snap_all(last[k - 1] - low[k]) == used[which[k]]).all():
            results, which = self._exact(cells, r)
        # place() and _placed() differ at most in the sign of a zero, which no later use sees
        shapes, firsts, lasts = ([res[i] for res, _ in results] for i in range(3))
        ends = (place(np.array(p).reshape(-1, 2)[which], low, high) for p in (firsts, lasts))
        return [shapes[j] for j in which.tolist()], *ends

    def _guess(self, cells: _Cells, r: float) -> tuple[list, np.ndarray]:
        """Each cell's cached result, looked up by (result of the cell before, class): the
        distinct results (each with the entry of its key) and which one each cell gets."""
        memo: dict[tuple[int, int], int] = {}
        index: dict[int, int] = {}  # id of a cached result -> its place in `results`
        results: list = []
        which, prev = [], -1
        for k, (c, link) in enumerate(zip(cells.classes, cells.chained)):
            key = (prev if link else -1, c)
            j = memo.get(key)
            if j is None:
                entry = cells.entry(k, results[prev][0][2] if link else None)
                result = self._cached(*cells.key(k, r, entry))
                j = memo[key] = index.setdefault(id(result), len(results))
                if j == len(results):
                    results.append((result, entry))
            which.append(j)
            prev = j
        return results, np.array(which, dtype=np.int64)

    def _exact(self, cells: _Cells, r: float) -> tuple[list, np.ndarray]:
        """_guess's answer with one cache key per cell, every chained entry from the cell
        before."""
        results: list = []
        for k, link in enumerate(cells.chained):
            entry = cells.entry(k, results[-1][0][2] if link else None)
            results.append((self._cached(*cells.key(k, r, entry)), entry))
        return results, np.arange(len(results))

    def __call__(
        self,
        bounds: Bounds,
        entry_point: Point,
        exit_hint: Point | None,
        r: float,
        origin: Point | None = None,
    ) -> np.ndarray:
        box = np.array([bounds], dtype=float)
        entries = np.array([entry_point], dtype=float)
        exits = np.array([exit_hint if exit_hint is not None else (np.nan, np.nan)], dtype=float)
        rel = self.in_cells(box, entries, np.zeros(1, dtype=bool), exits, r, origin)[0][0]
        return place(rel, box[0, :2], box[0, 2:])


def frozen(points: np.ndarray | list) -> np.ndarray:
    """A cached result: read-only, so that no caller can change what later cells get."""
    out = np.array(points, dtype=float).reshape(-1, 2)
    out.flags.writeable = False
    return out

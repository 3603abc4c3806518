"""Complete trajectory: the global walk with a local trajectory inside each empty cell."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning.graph import ConnectivityGraph
from planning.patterns import Pattern


def true_runs(flags: np.ndarray) -> np.ndarray:
    """(k, 2) first and last index of each run of consecutive True values (e.g. broadcast legs)."""
    edges = np.diff(np.r_[0, np.asarray(flags).astype(np.int8), 0])
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1])


@dataclass(frozen=True)
class Trajectory:
    """A metric polyline that records which legs broadcast and which cell each point serves.

    points:    (N, 2) float, local metres (x east, y north, turned by the frame's
               rotation), in flying order.
    broadcast: (N-1,) bool, leg i (points[i] -> points[i+1]) belongs to a local trajectory, so
               the beacon broadcasts on it; transit and backtrack legs are False.
    cells:     (N,) int, the empty cell each point is served from: the cell it lies in (being
               covered or passed), or for the points of a join or of a mixed cell's excursion
               (planning.mixed) the empty cell they leave from, where the ways home start.
    spans:     (K, 3) int, one row per covered cell in the order it is covered (the empty cells,
               and with `--mixed cover` the mixed cells too):
               (cell id, index of the first point of its local trajectory, index of its last).
    """

    points: np.ndarray
    broadcast: np.ndarray
    cells: np.ndarray
    spans: np.ndarray

    @property
    def leg_lengths(self) -> np.ndarray:
        return np.hypot(*np.diff(self.points, axis=0).T)

    @property
    def length(self) -> float:
        return float(self.leg_lengths.sum())


def _on_segment(
    p: tuple[float, float], c: tuple[float, float], q: tuple[float, float], eps: float
) -> bool:
    """Whether c lies on the straight segment p -> q (within eps metres)."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    cx, cy = c[0] - p[0], c[1] - p[1]
    norm = math.hypot(dx, dy)
    if norm <= eps:
        return math.hypot(cx, cy) <= eps
    return abs(dx * cy - dy * cx) / norm <= eps and -eps <= (dx * cx + dy * cy) / norm <= norm + eps


def complete_trajectory(
    graph: ConnectivityGraph,
    walk: np.ndarray,
    pattern: Pattern,
    r: float,
    entry: tuple[float, float] | None = None,
) -> Trajectory:
    """Algorithm 4: fly the global walk; the first time the beacon enters an empty cell it flies
    that cell's local trajectory (`pattern` at resolution r), later visits (backtracks) just pass
    through the cell's centre.

    The polyline never leaves the union of empty cells: two edge-adjacent cells form a rectangle,
    so a straight leg between them is inside; a leg between diagonal neighbours is routed through
    their shared corner (a straight leg could cut the two other cells at that corner, which may be
    mixed or full). The corner point is left out when the leg passes through it anyway (centre to
    centre). `entry` (default: the first cell's centre) is where the beacon comes from, so the
    first cell's pattern starts near it. The walk needs only each local trajectory's ends
    (Pattern.in_cell); all of them are placed at once at the end.
    """
    walk = np.asarray(walk, dtype=np.int64)
    grid = graph.grid
    cells = graph.cells[walk]
    centres = grid.centres(cells).tolist()
    boxes = grid.bounds(cells)
    bounds = boxes.tolist()
    rows, cols = (a.tolist() for a in grid.rows_cols(cells))
    eps = 1e-9 * grid.cell_size
    covered = [False] * graph.n
    patterns: list[np.ndarray] = []  # each local trajectory's points, as in_cell gives them
    flown: list[int] = []  # the walk step of each
    singles: list[Sequence[float]] = []  # the points of the other pieces (one point each)
    pieces: list[tuple[int, int, bool]] = []  # in flying order: size, cell id, local trajectory
    here = tuple(centres[0]) if entry is None else (float(entry[0]), float(entry[1]))
    for i, (v, cell) in enumerate(zip(walk.tolist(), cells.tolist())):
        corner = None
        if i and rows[i] != rows[i - 1] and cols[i] != cols[i - 1]:
            a, b = centres[i - 1], centres[i]
            corner = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        first_visit = not covered[v]
        if first_visit:
            covered[v] = True
            nxt = tuple(centres[i + 1]) if i + 1 < len(walk) else None
            pts, first, last = pattern.in_cell(
                tuple(bounds[i]), corner or here, nxt, r, origin=grid.origin
            )
            patterns.append(pts)
            flown.append(i)
        else:
            first = last = tuple(centres[i])
        if corner is not None and not _on_segment(here, corner, first, eps):
            singles.append(corner)
            pieces.append((1, cell, False))
        if not first_visit:  # a backtrack: the centre, after the corner
            singles.append(centres[i])
        pieces.append((len(pts) if first_visit else 1, cell, first_visit))
        here = last
    sizes, owners, local = (np.array(c) for c in zip(*pieces))
    points = _points(pattern, patterns, boxes[flown], singles, np.repeat(local, sizes))
    return _assemble(points, sizes, owners, local)


def _points(
    pattern: Pattern,
    patterns: list[np.ndarray],
    boxes: np.ndarray,
    singles: list[Sequence[float]],
    in_pattern: np.ndarray,
) -> np.ndarray:
    """Every point in flying order (`in_pattern`: those of a local trajectory): the local
    trajectories placed in their cells (`boxes`, one each) at once, the other points as they are."""
    points = np.empty((len(in_pattern), 2))
    points[~in_pattern] = np.array(singles, dtype=float).reshape(-1, 2)
    lens = [len(p) for p in patterns]
    low, high = (np.repeat(boxes[:, k : k + 2], lens, axis=0) for k in (0, 2))
    points[in_pattern] = pattern.place(np.concatenate(patterns), low, high)
    return points


def _assemble(
    points: np.ndarray, sizes: np.ndarray, owners: np.ndarray, is_local: np.ndarray
) -> Trajectory:
    """The pieces' points (`sizes` of them each, in order): legs inside a local trajectory
    broadcast, legs between do not."""
    ends = np.cumsum(sizes)
    starts = ends - sizes
    inside = np.repeat(is_local, sizes)[1:]  # leg i ends at point i + 1, in that point's piece
    joins = np.zeros(int(ends[-1]) - 1, dtype=bool)
    joins[starts[1:] - 1] = True  # the leg into a piece's first point
    spans = np.column_stack([owners[is_local], starts[is_local], ends[is_local] - 1])
    return Trajectory(
        points=points,
        broadcast=inside & ~joins,
        cells=np.repeat(owners.astype(np.int64), sizes),
        spans=spans.astype(np.int64).reshape(-1, 3),
    )

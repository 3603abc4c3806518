"""Complete trajectory: the global walk with a local trajectory inside each empty cell."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planning.graph import ConnectivityGraph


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
    pattern: Callable[..., np.ndarray],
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
    first cell's pattern starts near it.
    """
    walk = np.asarray(walk, dtype=np.int64)
    grid = graph.grid
    cells = graph.cells[walk]
    centres = grid.centres(cells).tolist()
    bounds = grid.bounds(cells).tolist()
    rows, cols = (a.tolist() for a in grid.rows_cols(cells))
    eps = 1e-9 * grid.cell_size
    covered = np.zeros(graph.n, dtype=bool)
    pieces: list[np.ndarray] = []  # point arrays in flying order
    owners: list[int] = []  # the cell id each piece serves
    local: list[bool] = []  # whether a piece is a local trajectory (its inner legs broadcast)
    here = tuple(centres[0]) if entry is None else (float(entry[0]), float(entry[1]))
    for i, v in enumerate(walk.tolist()):
        corner = None
        if i and rows[i] != rows[i - 1] and cols[i] != cols[i - 1]:
            a, b = centres[i - 1], centres[i]
            corner = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        first_visit = not covered[v]
        if first_visit:
            covered[v] = True
            nxt = tuple(centres[i + 1]) if i + 1 < len(walk) else None
            pts = pattern(tuple(bounds[i]), corner or here, nxt, r, origin=grid.origin)
            pts = np.asarray(pts, dtype=float)
        else:
            pts = np.array([centres[i]])
        if corner is not None and not _on_segment(here, corner, tuple(pts[0]), eps):
            pieces.append(np.array([corner]))
            owners.append(int(cells[i]))
            local.append(False)
        pieces.append(pts)
        owners.append(int(cells[i]))
        local.append(first_visit)
        here = tuple(pts[-1])
    return _assemble(pieces, owners, local)


def _assemble(pieces: list[np.ndarray], owners: list[int], local: list[bool]) -> Trajectory:
    """Concatenate the pieces: legs inside a local trajectory broadcast, legs between do not."""
    sizes = np.array([len(p) for p in pieces], dtype=np.int64)
    ends = np.cumsum(sizes)
    starts = ends - sizes
    is_local = np.array(local, dtype=bool)
    inside = np.repeat(is_local, sizes)[1:]  # leg i ends at point i + 1, in that point's piece
    joins = np.zeros(int(ends[-1]) - 1, dtype=bool)
    joins[starts[1:] - 1] = True  # the leg into a piece's first point
    spans = np.column_stack([np.array(owners)[is_local], starts[is_local], ends[is_local] - 1])
    return Trajectory(
        points=np.concatenate(pieces),
        broadcast=inside & ~joins,
        cells=np.repeat(np.array(owners, dtype=np.int64), sizes),
        spans=spans.astype(np.int64).reshape(-1, 3),
    )

"""Complete trajectory: the global walk with a local trajectory inside each empty cell."""

from __future__ import annotations

import math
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
    (Pattern.in_cells); all of them are placed at once at the end.
    """
    walk = np.asarray(walk, dtype=np.int64)
    grid = graph.grid
    cells = graph.cells[walk]
    centres, boxes = grid.centres(cells), grid.bounds(cells)
    rows, cols = grid.rows_cols(cells)
    start = centres[0] if entry is None else np.array([float(entry[0]), float(entry[1])])
    first = np.zeros(len(walk), dtype=bool)
    first[np.unique(walk, return_index=True)[1]] = True
    diagonal = np.r_[False, (np.diff(rows) != 0) & (np.diff(cols) != 0)]
    corners = np.r_[centres[:1], (centres[:-1] + centres[1:]) / 2]  # only diagonal moves'
    flown = np.flatnonzero(first)
    pts, starts, ends = _local(
        pattern, walk, first, diagonal, corners, centres, boxes, start, r, grid.origin
    )
    begin, end = centres.copy(), centres.copy()  # where each step's piece begins and ends
    begin[flown], end[flown] = starts, ends
    here = np.r_[start[None], end[:-1]]
    eps = 1e-9 * grid.cell_size
    turns = np.flatnonzero(diagonal)
    keep = np.zeros(len(walk), dtype=bool)  # the corner point is flown before the step's piece
    keep[turns] = [
        not _on_segment(tuple(p), tuple(c), tuple(q), eps)
        for p, c, q in zip(here[turns].tolist(), corners[turns].tolist(), begin[turns].tolist())
    ]
    step = np.repeat(np.arange(len(walk)), 1 + keep)
    is_corner = np.zeros(len(step), dtype=bool)
    is_corner[np.cumsum(1 + keep)[keep] - 2] = True
    local = first[step] & ~is_corner
    sizes = np.ones(len(step), dtype=np.int64)
    sizes[local] = [len(p) for p in pts]
    singles = np.where(is_corner[:, None], corners[step], centres[step])[~local]
    points = _points(pattern, pts, boxes[flown], singles, np.repeat(local, sizes))
    return _assemble(points, sizes, cells[step], local)


def _local(
    pattern: Pattern,
    walk: np.ndarray,
    first: np.ndarray,
    diagonal: np.ndarray,
    corners: np.ndarray,
    centres: np.ndarray,
    boxes: np.ndarray,
    start: np.ndarray,
    r: float,
    origin: tuple[float, float],
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The local trajectory of each first visit (Pattern.in_cells) and its placed first and last
    point. It enters from the shared corner after a diagonal move, else from where the beacon is:
    the start, the centre of a cell it backtracked through, or the end of the local trajectory
    just flown (chained: known only once that one is chosen)."""
    flown = np.flatnonzero(first)
    before = np.maximum(flown - 1, 0)
    chained = (flown > 0) & first[before] & ~diagonal[flown]
    entries = np.where(diagonal[flown, None], corners[flown], centres[before])
    entries[flown == 0] = start
    exits = np.full((len(flown), 2), np.nan)
    ahead = flown + 1 < len(walk)
    exits[ahead] = centres[flown[ahead] + 1]
    return pattern.in_cells(boxes[flown], entries, chained, exits, r, origin)


def _points(
    pattern: Pattern,
    patterns: list[np.ndarray],
    boxes: np.ndarray,
    singles: np.ndarray,
    in_pattern: np.ndarray,
) -> np.ndarray:
    """Every point in flying order (`in_pattern`: those of a local trajectory): the local
    trajectories placed in their cells (`boxes`, one each) at once, the other points as they are."""
    points = np.empty((len(in_pattern), 2))
    points[~in_pattern] = singles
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

"""Best: the shortest flown walk this project finds, from the start to whichever cell ends it.

Up to CLOSURE_MAX vertices: an open-path TSP on the shortest-path closure of G (true metres
between cell centres), solved by fast-tsp; the walk flies each closure edge as its shortest path
in G, so every backtrack is a shortest path. An open path from a fixed start s is a tour through
one dummy city D: d(D, s) = 0 and d(D, v) = C for every other v with C above every closure
distance, so a tour that leaves D other than to s pays at least C more, more than any open path
can save (cutting an open path at s and joining its ends adds at most one closure distance).
Without a start d(D, v) = 0 for all v and both ends are free.

Above CLOSURE_MAX the closure does not fit (n^2 distances). The order is then built row by row:
a boustrophedon over the runs of consecutive empty cells of each row, depth first over the runs
that touch each other, sweeping into the branch left behind before two branches merge again
(the merge rule of the boustrophedon cell decomposition); moves between runs are shortest paths.
Its pieces between jumps are then reordered and flipped by 2-opt on their ends (untangle); the
shorter of the two flown walks is kept.

DFS and greedy walks are candidates too: the result is never longer than either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes import dfs, greedy
from planning.routes.shortest import adjacent, join, steps_distance
from planning.routes.walk import check_start, disconnected, walk_length

CLOSURE_MAX = 2500  # the closure: n^2 float64 + int32 predecessors + uint16 TSP matrix ~ 90 MB
EXACT_MAX = 19  # fast-tsp solves up to 20 cities (with D) exactly
UNITS = 60000  # largest integer distance handed to fast-tsp (it takes uint16)
BAND = 48  # columns per band of the sweep: branches around an obstacle stay this close
UNTANGLE_PASSES = 8  # 2-opt passes over the sweep's pieces (each about pieces^2 numpy work)


def plan(graph: ConnectivityGraph, start: int | None = None, *, seconds: float = 1.0) -> np.ndarray:
    """Shortest flown walk from `start` (default: free, the solver picks both ends). `seconds` is
    fast-tsp's budget on the largest closures (see closure_walk)."""
    first = check_start(graph, start, 0)
    count, labels = graph.components()
    if count > 1:
        raise disconnected(graph.n, int(np.count_nonzero(labels == labels[first])))
    first = None if start is None else first
    if graph.n == 1:
        return np.zeros(1, dtype=np.int64)
    if seconds <= 0:
        raise ValueError(f"parameter seconds={seconds:g} (fast-tsp's budget) must be > 0")
    if graph.n <= CLOSURE_MAX:
        ours = [closure_walk(graph, first, seconds)]
    else:
        order = sweep_order(graph, first)
        ours = [join(graph, order), join(graph, untangle(graph, order))]
    candidates = [*ours, dfs.plan(graph, first), greedy.plan(graph, first)]
    return min(candidates, key=lambda w: walk_length(graph, w))


def closure_walk(
    graph: ConnectivityGraph, start: int | None = None, seconds: float = 1.0
) -> np.ndarray:
    """fast-tsp's open path on the closure of G, flown along the closure's shortest paths; its
    budget is `seconds` at CLOSURE_MAX vertices, in proportion below (0.05 s at the least)."""
    import fast_tsp  # here, not at import: start-up (bench/startup.py)
    from scipy.sparse import csgraph

    from planning.tsp import tour as search

    n, l = graph.n, graph.grid.cell_size
    seconds = max(0.05, seconds * min(1.0, n / CLOSURE_MAX))
    dist, pred = csgraph.shortest_path(
        graph.matrix, method="D", directed=False, return_predecessors=True
    )
    scale = UNITS / 2 / max(float(dist.max()), l)
    big = int(np.ceil(float(dist.max()) * scale)) + 1
    cities = np.zeros((n + 1, n + 1), dtype=np.uint16)
    cities[:n, :n] = np.rint(dist * scale)
    if start is not None:
        cities[n, :n] = cities[:n, n] = big
        cities[n, start] = cities[start, n] = 0

    def path(a: int, b: int) -> np.ndarray:
        out = [b]
        while out[-1] != a:
            out.append(int(pred[a, out[-1]]))
        return np.array(out[::-1], dtype=np.int64)

    def solve() -> np.ndarray:
        if n + 1 <= EXACT_MAX + 1:
            tour = fast_tsp.solve_tsp_exact(cities.astype(np.int64).tolist())
        else:
            tour = search(cities, seconds)
        k = tour.index(n)
        order = np.array(tour[k + 1 :] + tour[:k], dtype=np.int64)
        return join(graph, _from(order, start, dist) if start is not None else order, path)

    walk = solve()
    if len(walk) > n and n + 1 > EXACT_MAX + 1:
        # A backtrack may be the budget's, not the graph's: one more search, the shorter kept.
        walk = min(walk, solve(), key=lambda w: walk_length(graph, w))
    return walk


def _from(order: np.ndarray, start: int, dist: np.ndarray) -> np.ndarray:
    """The open path `order` made to begin at `start`: reversed if start ends it; else (the solver
    left D next to another city) cut at start, joining the old ends, the cheaper way round."""
    if order[0] == start:
        return order
    if order[-1] == start:
        return order[::-1]
    i = int(np.flatnonzero(order == start)[0])
    ahead = np.r_[order[i:], order[:i]]  # adds order[-1] -> order[0], drops order[i-1] -> start
    back = np.r_[order[i::-1], order[i + 1 :]]  # adds order[0] -> order[i+1]
    cost_ahead = dist[order[-1], order[0]] - dist[order[i - 1], start]
    cost_back = dist[order[0], order[i + 1]] - dist[start, order[i + 1]]
    return ahead if cost_ahead <= cost_back else back


@dataclass(frozen=True)
class _Runs:
    """Runs of consecutive empty cells in a row of one band, sorted by (band, row, column): a
    run is a range of vertex indices (vertices are in row-major cell order)."""

    first: np.ndarray  # first vertex
    last: np.ndarray  # last vertex
    band: np.ndarray
    row: np.ndarray
    c0: np.ndarray  # first column
    c1: np.ndarray  # last column


def _runs(graph: ConnectivityGraph, start: int | None, band: int) -> _Runs:
    """The runs of G in bands of `band` columns; the start vertex begins a run of its own."""
    rows, cols = graph.grid.rows_cols(graph.cells)
    cut = (np.diff(rows) != 0) | (np.diff(cols) != 1) | (cols[1:] % band == 0)
    if start:
        cut[start - 1] = True
    first = np.r_[0, np.flatnonzero(cut) + 1]
    last = np.r_[first[1:] - 1, graph.n - 1]
    bands = cols[first] // band
    order = np.lexsort((cols[first], rows[first], bands))
    first, last = first[order], last[order]
    return _Runs(first, last, bands[order], rows[first], cols[first], cols[last])


def _touching(runs: _Runs, nrows: int, ncols: int, gap: int, step: int) -> tuple[list, list]:
    """For every run, the range [lo, hi) of the runs of its band in row + step that touch it
    (overlap with 4-adjacency, gap = 0; also diagonally, gap = 1). Runs do not overlap within a
    row, so both their first and their last columns sort the same way."""
    width = ncols + 2
    line = runs.band * nrows + runs.row
    key0, key1 = line * width + runs.c0 + 1, line * width + runs.c1 + 1
    target = (line + step) * width
    lo = np.searchsorted(key1, target + runs.c0 - gap + 1, side="left")
    hi = np.searchsorted(key0, target + runs.c1 + gap + 1, side="right")
    inside = (runs.row + step >= 0) & (runs.row + step < nrows)
    return lo.tolist(), np.where(inside, np.maximum(hi, lo), lo).tolist()


def sweep_order(graph: ConnectivityGraph, start: int | None = None, band: int = BAND) -> np.ndarray:
    """Every vertex once, in boustrophedon order over the runs (see the module docstring)."""
    grid = graph.grid
    runs = _runs(graph, start, band)
    gap = 1 if graph.adjacency == 8 else 0
    lo, hi = {}, {}
    for s in (-1, 1):
        lo[s], hi[s] = _touching(runs, grid.nrows, grid.ncols, gap, s)
    band_, row_, c0_, c1_ = (a.tolist() for a in (runs.band, runs.row, runs.c0, runs.c1))
    seen = np.zeros(len(runs.first), dtype=bool)
    cur = int(np.flatnonzero(runs.first == start)[0]) if start is not None else 0
    # the runs beside the start run in its row, if the start split a run (not bands' borders)
    beside = {}
    for other in (cur - 1, cur + 1):
        if 0 <= other < len(row_) and row_[other] == row_[cur] and band_[other] == band_[cur]:
            if c1_[other] + 1 == c0_[cur] or c1_[cur] + 1 == c0_[other]:
                beside.setdefault(cur, []).append(other)
                beside[other] = [cur]

    def unvisited(run: int, step: int) -> list[int]:
        if step == 0:
            return [b for b in beside.get(run, ()) if not seen[b]]
        return [b for b in range(lo[step][run], hi[step][run]) if not seen[b]]

    def entry(b: int, col: int) -> int:
        return min(abs(c0_[b] - col), abs(c1_[b] - col))

    seen[cur] = True
    visits, stack, step, col = [(cur, True)], [cur], 1, c1_[cur]
    while True:
        # prefer the row ahead, then the row behind; avoid merging into a run that still has
        # an unvisited branch beside us: sweep that branch first
        options = [(b, s) for s in (step, -step, 0) for b in unvisited(cur, s)]
        if options:
            b, s = min(options, key=lambda o: (bool(o[1] and unvisited(o[0], -o[1])),
                                               o[1] != step, entry(o[0], col)))  # fmt: skip
            branch = unvisited(b, -s) if s else []
            if branch:
                b, s = min(branch, key=lambda a: entry(a, col)), -s
        else:
            while stack and not any(unvisited(stack[-1], s) for s in (-1, 1, 0)):
                stack.pop()
            if stack:
                b, s = min(
                    ((a, s) for s in (-1, 1, 0) for a in unvisited(stack[-1], s)),
                    key=lambda o: abs(row_[o[0]] - row_[cur]) + entry(o[0], col),
                )
            else:
                b = _nearest_unvisited(runs, seen, band_[cur], row_[cur], col)
                if b < 0:
                    break
                s = 1 if 2 * row_[b] < grid.nrows else -1
        forward = abs(c0_[b] - col) <= abs(c1_[b] - col)
        seen[b] = True
        visits.append((b, forward))
        stack.append(b)
        cur, step, col = b, s or step, c1_[b] if forward else c0_[b]
    f, t = runs.first, runs.last
    order = np.concatenate(
        [np.arange(f[b], t[b] + 1) if fwd else np.arange(t[b], f[b] - 1, -1) for b, fwd in visits]
    )
    if len(order) < graph.n:
        raise disconnected(graph.n, len(order))
    return order


def _nearest_unvisited(runs: _Runs, seen: np.ndarray, band: int, row: int, col: int) -> int:
    """Where to go when the depth-first sweep of a band has no run left to reach: the nearest
    unvisited run of this band, else of the nearest band that has one; -1 when all are seen."""
    left = np.flatnonzero(~seen)
    if left.size == 0:
        return -1
    ahead = np.abs(runs.band[left] - band)
    left = left[ahead == ahead.min()]
    reach = np.abs(runs.row[left] - row) + np.minimum(
        np.abs(runs.c0[left] - col), np.abs(runs.c1[left] - col)
    )
    return int(left[np.argmin(reach)])


def untangle(
    graph: ConnectivityGraph, order: np.ndarray, passes: int = UNTANGLE_PASSES
) -> np.ndarray:
    """The order's pieces between jumps (consecutive vertices not adjacent in G), reordered and
    reversed by 2-opt on the grid distance between piece ends (a lower bound on the shortest path
    the jump flies), the first piece kept first. Why: almost all of the sweep's excess over
    (n - 1) l is its few thousand jumps; a piece-level 2-opt is numpy over pieces, not cells."""
    order = np.asarray(order, dtype=np.int64)
    jumps = np.flatnonzero(~adjacent(graph, order[:-1], order[1:]))
    if jumps.size < 2:
        return order
    firsts, lasts = np.r_[0, jumps + 1], np.r_[jumps, len(order) - 1]
    rows_cols = graph.grid.rows_cols
    head, tail = (np.stack(rows_cols(graph.cells[order[p]])) for p in (firsts, lasts))

    def apart(p: np.ndarray, q: np.ndarray) -> np.ndarray:  # grid_distance of (row, col) pairs
        return steps_distance(graph, *np.abs(p - q))

    # link[m]: from piece m to the next (0 after the last); reversing pieces reverses the links
    # inside, so only the two at the ends of a reversed range are computed anew
    link = np.r_[apart(tail[:, :-1], head[:, 1:]), 0.0]
    seq, flip = np.arange(len(firsts)), np.zeros(len(firsts), dtype=bool)
    k = len(seq)
    for _ in range(passes):
        improved = False
        for i in range(k - 1):
            old = link[i] + link[i + 1 :]
            new = apart(tail[:, i, None], tail[:, i + 1 :])
            new[:-1] += apart(head[:, i + 1, None], head[:, i + 2 :])
            gain = old - new
            j = int(np.argmax(gain))
            if gain[j] <= 1e-9:
                continue
            lo, hi = i + 1, i + 2 + j  # reverse pieces lo .. hi - 1
            seq[lo:hi], flip[lo:hi] = seq[lo:hi][::-1], ~flip[lo:hi][::-1]
            head[:, lo:hi], tail[:, lo:hi] = (
                tail[:, lo:hi][:, ::-1].copy(),
                head[:, lo:hi][:, ::-1].copy(),
            )
            link[lo : hi - 1] = link[lo : hi - 1][::-1].copy()
            link[lo - 1] = apart(tail[:, lo - 1], head[:, lo])
            if hi < k:
                link[hi - 1] = apart(tail[:, hi - 1], head[:, hi])
            improved = True
        if not improved:
            break
    pieces = [order[firsts[p] : lasts[p] + 1] for p in seq.tolist()]
    return np.concatenate([q[::-1] if f else q for q, f in zip(pieces, flip.tolist())])

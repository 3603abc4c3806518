"""Independent checks of planner output, written from the paper and the planners' docstrings
rather than from their code: neighbours come from the grid's states, not from the CSR graph."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import shapely

from planning.cells import EMPTY, Grid
from planning.graph import ConnectivityGraph


def open_corner(grid: Grid, r: int, c: int, dr: int, dc: int) -> bool:
    """Whether the corner cell (r, c) shares with its diagonal neighbour (r + dr, c + dc) is open
    (a grid without corner states has every corner open)."""
    if grid.corners is None:
        return True
    return bool(grid.corners[(r + max(dr, 0)) * (grid.ncols + 1) + c + max(dc, 0)])


def neighbours(grid: Grid, cell: int, adjacency: int) -> list[int]:
    """Empty cells adjacent to `cell`, by increasing id; a diagonal one only through an open
    corner (test_cells_graph checks the corner states against the geometry)."""
    r, c = divmod(cell, grid.ncols)
    out = []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if (dr, dc) == (0, 0) or (adjacency == 4 and dr and dc):
                continue
            if dr and dc and not open_corner(grid, r, c, dr, dc):
                continue
            rr, cc = r + dr, c + dc
            if (
                0 <= rr < grid.nrows
                and 0 <= cc < grid.ncols
                and grid.states[rr * grid.ncols + cc] == EMPTY
            ):
                out.append(rr * grid.ncols + cc)
    return sorted(out)


def empty_cells(grid: Grid) -> list[int]:
    return [int(i) for i in np.flatnonzero(grid.states == EMPTY)]


def check_walk(grid: Grid, walk_cells: list[int], adjacency: int) -> None:
    """Visits every empty cell, steps only between adjacent empty cells, ends on a first visit."""
    empty = set(empty_cells(grid))
    assert set(walk_cells) == empty
    for a, b in zip(walk_cells, walk_cells[1:]):
        assert b in neighbours(grid, a, adjacency), (
            f"{a} -> {b} is not a move between adjacent empty cells"
        )
    assert walk_cells.index(walk_cells[-1]) == len(walk_cells) - 1, (
        "the walk goes on after the last new cell"
    )


def replay_depth_first(grid: Grid, walk_cells: list[int], adjacency: int, pick) -> int:
    """Check a walk is a depth-first traversal whose forward moves follow `pick(candidates,
    visited)`, backtracking to the parent exactly when stuck. Returns the number of backtracks."""
    visited, stack, back = {walk_cells[0]}, [walk_cells[0]], 0
    for nxt in walk_cells[1:]:
        free = [c for c in neighbours(grid, stack[-1], adjacency) if c not in visited]
        if free:
            assert nxt == pick(free, visited), (
                f"at {stack[-1]}: went to {nxt}, the rule says {pick(free, visited)}"
            )
            visited.add(nxt)
            stack.append(nxt)
        else:
            stack.pop()
            assert stack and nxt == stack[-1], f"stuck at a cell, but {nxt} is not its parent"
            back += 1
    assert len(visited) == len(empty_cells(grid))
    return back


def dfs_pick(free: list[int], visited: set[int]) -> int:
    return min(free)


def greedy_rule(grid: Grid, adjacency: int):
    def pick(free: list[int], visited: set[int]) -> int:
        return min(
            free, key=lambda c: (sum(u not in visited for u in neighbours(grid, c, adjacency)), c)
        )

    return pick


def greedy_start(grid: Grid, adjacency: int) -> int:
    return min(empty_cells(grid), key=lambda c: (len(neighbours(grid, c, adjacency)), c))


def reference_aca(
    grid: Grid, adjacency: int, iter_max: int, alpha=0.5, beta=1.0, rho=0.9, Q=2.0, start=None
) -> list[int]:
    """Algorithm 3 as aca.py's docstring reads it, one ant after the other, in plain Python;
    with a `start` cell, only the walks of the ant starting there count.

    eta^alpha goes through numpy's power like the planner's (the two distances only), and the
    pheromone deposits are summed in ant order, so both compute the same floats bit for bit.
    """
    cells = empty_cells(grid)
    n, l = len(cells), grid.cell_size
    nb = {c: neighbours(grid, c, adjacency) for c in cells}

    def diagonal(a: int, b: int) -> bool:
        return a // grid.ncols != b // grid.ncols and a % grid.ncols != b % grid.ncols

    eta_a = dict(
        zip((False, True), ((1.0 / np.array([l, l * math.hypot(1, 1)])) ** alpha).tolist())
    )
    tau = {(a, b): 1.0 for a in cells for b in nb[a]}
    best = (math.inf, None)
    for _ in range(iter_max):
        weight = {e: eta_a[diagonal(*e)] * tau[e] ** beta for e in tau}
        ants = []
        for s in cells:
            visited, stack, walk, chosen, straight, diag = {s}, [s], [s], [], 0, 0
            while len(visited) < n:
                u = stack[-1]
                free = [c for c in nb[u] if c not in visited]
                if free:
                    v = max(free, key=lambda c: (weight[(u, c)], -c))
                    chosen.append((u, v))
                    visited.add(v)
                    stack.append(v)
                else:
                    stack.pop()
                    assert stack, "disconnected"
                    v = stack[-1]
                diag += diagonal(u, v)
                straight += not diagonal(u, v)
                walk.append(v)
            ants.append((l * (straight + math.sqrt(2.0) * diag), walk, chosen))
        mine = [a for a in ants if start is None or a[1][0] == start]
        length, walk, _ = min(mine, key=lambda a: a[0])  # first minimum: lowest start id
        if length < best[0]:
            best = (length, walk)
        deposit: dict[tuple[int, int], float] = defaultdict(float)
        for length, _, chosen in ants:
            for e in chosen:
                deposit[e] += Q / length
        tau = {(a, b): rho * t + (deposit[(a, b)] + deposit[(b, a)]) for (a, b), t in tau.items()}
    return best[1]


def empty_union(graph: ConnectivityGraph):
    return shapely.union_all(graph.grid.boxes(graph.cells))


def check_inside_empty_cells(graph: ConnectivityGraph, points: np.ndarray) -> None:
    """The polyline never leaves the union of the (closed) empty cells."""
    union = empty_union(graph).buffer(1e-6 * graph.grid.cell_size)
    line = shapely.LineString(points) if len(points) > 1 else shapely.Point(points[0])
    assert union.covers(line), (
        f"the trajectory leaves the empty cells by {line.difference(union).length:.3g} m"
    )


def check_planner_walk(
    grid: Grid, name: str, walk_cells: list[int], adjacency: int, start: int | None = None
) -> None:
    """A valid walk that starts at `start` (None: where the planner's algorithm says) and follows
    its rule (DFS: lowest cell id; greedy: fewest unvisited neighbours; ACA is checked against
    reference_aca instead)."""
    check_walk(grid, walk_cells, adjacency)
    if start is not None:
        assert walk_cells[0] == start
    if name == "dfs":
        assert start is not None or walk_cells[0] == min(empty_cells(grid))
        replay_depth_first(grid, walk_cells, adjacency, dfs_pick)
    elif name == "greedy":
        assert start is not None or walk_cells[0] == greedy_start(grid, adjacency)
        replay_depth_first(grid, walk_cells, adjacency, greedy_rule(grid, adjacency))

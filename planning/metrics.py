"""The paper's measures (Section IV.B): cell and node counts, eqs. (1)-(5), and true lengths.

The paper counts every global move as l and every local trajectory as eq. (3); the true lengths
are those of the polylines actually planned (diagonal moves are l*sqrt(2), SCAN lanes, transits).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely

from planning.cells import EMPTY, MIXED, Grid
from planning.graph import ConnectivityGraph
from planning.routes.walk import walk_length
from planning.trajectory import Trajectory
from planning.workspace import Workspace


def lower_bound(n: int, l: float) -> float:
    """Eq. (1): a Hamilton path, (n - 1) l."""
    return (n - 1) * l


def global_length(n: int, m: int, l: float) -> float:
    """Eq. (2): (n - 1 + m) l, m backtracks."""
    return (n - 1 + m) * l


def local_length(n: int, l: float, r: float) -> float:
    """Eq. (3): n SCAN local trajectories at resolution r, n l (l / r + 2)."""
    return n * l * (l / r + 2)


def complete_length(n: int, m: int, l: float, r: float) -> float:
    """Eq. (4): (3n + m - 1 + n l / r) l = eq. (2) + eq. (3)."""
    return global_length(n, m, l) + local_length(n, l, r)


def complete_lower_bound(n: int, l: float, r: float) -> float:
    """Eq. (5): eq. (4) with m = 0."""
    return complete_length(n, 0, l, r)


def backtracks(n: int, walk: np.ndarray) -> int:
    """m = moves - (n - 1): every move beyond one per newly visited vertex."""
    return len(walk) - 1 - (n - 1)


def certified_lower_bound(graph: ConnectivityGraph, start: int | None = None) -> float:
    """A length in metres no walk covering G (from vertex `start`, or from any) can beat.

    Entry bound: every vertex but the start is first entered by a move of its own, at least as
    long as its shortest edge, so length >= sum of those minima (without a start, less the
    largest one); this is (n - 1) l and more wherever a cell is joined only diagonally.
    Colour bound, 4-adjacency: colour cell (row + col) mod 2; every move changes colour, so the
    k + 1 positions of a k-move walk alternate colours, at most ceil((k + 1) / 2) of one. To visit
    N_a cells of colour a takes k + 1 >= 2 N_a - 1 positions, and 2 N_a if the walk starts on the
    other colour: k >= 2 max(N_a, N_b) - 2 moves of l, and k >= 2 N_a - 1 from a start of colour b.
    A G of several components is flown with joins through C_free (planning.components), which
    may enter any cell from any colour: then only (n - 1) l holds (distinct centres are l apart).
    """
    n, l = graph.n, graph.grid.cell_size
    if n <= 1:
        return 0.0
    if graph.components()[0] > 1:
        return (n - 1) * l
    shortest = np.minimum.reduceat(graph.weights, graph.indptr[:-1])
    entry = float(shortest.sum()) - (
        float(shortest.max()) if start is None else float(shortest[start])
    )
    if graph.adjacency != 4:
        return entry
    rows, cols = graph.grid.rows_cols(graph.cells)
    colour = (rows + cols) % 2
    count = np.bincount(colour, minlength=2)
    moves = 2 * int(count.max()) - 2
    if start is not None:
        moves = max(moves, 2 * int(count[1 - colour[start]]) - 1)
    return max(entry, moves * l)


def global_report(graph: ConnectivityGraph, walk: np.ndarray) -> dict[str, Any]:
    """The global trajectory's figures: walk as cell ids, moves, backtracks, lengths, eq. (1), the
    certified lower bound on any walk from the same start and the walk's gap to it."""
    n, l = graph.n, graph.grid.cell_size
    m = backtracks(n, walk)
    length, bound = walk_length(graph, walk), certified_lower_bound(graph, int(walk[0]))
    return {
        "walk": graph.cells[np.asarray(walk, dtype=np.int64)].tolist(),
        "moves": len(walk) - 1,
        "backtracks": m,
        "length_m": length,
        "paper_length_m": global_length(n, m, l),
        "lower_bound_m": lower_bound(n, l),
        "certified_lower_bound_m": bound,
        "gap_to_bound_pct": 100.0 * (length - bound) / bound if bound > 0 else 0.0,
    }


def complete_report(
    graph: ConnectivityGraph, walk: np.ndarray, trajectory: Trajectory, r: float
) -> dict[str, Any]:
    """The complete trajectory's true length (split into local and transit) and eqs. (4)-(5)."""
    n, l = graph.n, graph.grid.cell_size
    m = backtracks(n, walk)
    legs = trajectory.leg_lengths
    paper, lower = complete_length(n, m, l, r), complete_lower_bound(n, l, r)
    length = float(legs.sum())
    return {
        "length_m": length,
        "local_length_m": float(legs[trajectory.broadcast].sum()),
        "transit_length_m": float(legs[~trajectory.broadcast].sum()),
        "paper_length_m": paper,
        "paper_lower_bound_m": lower,
        "paper_excess_pct": 100.0 * (paper - lower) / lower,
        "excess_pct": 100.0 * (length - lower) / lower,
        "points": len(trajectory.points),
    }


def coverage_report(ws: Workspace, grid: Grid, trajectory: Trajectory) -> dict[str, Any]:
    """Cells that got a local trajectory, by state, and the useful nodes lying in them: the
    paper's localizable count is "in an empty cell", this one is "in a covered cell", so it
    leaves out pockets and counts mixed cells that `--mixed cover` flew."""
    covered = np.unique(trajectory.spans[:, 0])
    states = grid.states[covered]
    pts = shapely.points(ws.nodes) if len(ws.nodes) else np.array([], dtype=object)
    useful = shapely.covers(ws.scene_free, pts) if len(pts) else np.zeros(0, dtype=bool)
    inside = np.isin(grid.cell_of(ws.nodes), covered) & useful
    total = int(np.count_nonzero(useful))
    return {
        "cells": {
            "empty": int(np.count_nonzero(states == EMPTY)),
            "mixed": int(np.count_nonzero(states == MIXED)),
        },
        "useful_nodes_in_covered_cells": int(np.count_nonzero(inside)),
        "useful_share_in_covered_cells": inside.sum() / total if total else None,
    }

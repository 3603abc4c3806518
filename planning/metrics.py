"""The paper's measures (Section IV.B): cell and node counts, eqs. (1)-(5), and true lengths.

The paper counts every global move as l and every local trajectory as eq. (3); the true lengths
are those of the polylines actually planned (diagonal moves are l*sqrt(2), SCAN lanes, transits).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planning.graph import ConnectivityGraph
from planning.trajectory import Trajectory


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


def walk_length(graph: ConnectivityGraph, walk: np.ndarray) -> float:
    """True centre-to-centre length of a flown walk in metres."""
    c = graph.centres()[np.asarray(walk, dtype=np.int64)]
    return float(np.hypot(*np.diff(c, axis=0).T).sum())


def global_report(graph: ConnectivityGraph, walk: np.ndarray) -> dict[str, Any]:
    """The global trajectory's figures: walk as cell ids, moves, backtracks, lengths."""
    n, l = graph.n, graph.grid.cell_size
    m = backtracks(n, walk)
    return {
        "walk": graph.cells[np.asarray(walk, dtype=np.int64)].tolist(),
        "moves": len(walk) - 1,
        "backtracks": m,
        "length_m": walk_length(graph, walk),
        "paper_length_m": global_length(n, m, l),
        "lower_bound_m": lower_bound(n, l),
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

"""What the planners share: the start vertex, the error of a disconnected graph, a walk's length."""

from __future__ import annotations

import numpy as np

from planning.graph import ConnectivityGraph


def check_start(graph: ConnectivityGraph, start: int | None, default: int) -> int:
    """The start vertex a planner uses; refuses an empty graph or a vertex that does not exist."""
    if graph.n == 0:
        raise ValueError("the connectivity graph has no vertices (no empty cells)")
    start = default if start is None else int(start)
    if not 0 <= start < graph.n:
        raise ValueError(f"start vertex {start} is not a vertex of the graph (n = {graph.n})")
    return start


def disconnected(n: int, reached: int) -> ValueError:
    """The error a planner raises when its walk cannot reach every vertex (assumption 3 fails)."""
    return ValueError(
        f"the connectivity graph is not connected: only {reached} of {n} vertices reachable"
    )


def walk_length(graph: ConnectivityGraph, walk: np.ndarray) -> float:
    """True centre-to-centre length of a flown walk in metres."""
    c = graph.grid.centres(graph.cells[np.asarray(walk, dtype=np.int64)])
    return float(np.hypot(*np.diff(c, axis=0).T).sum())

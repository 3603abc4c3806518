"""The depth-first skeleton Algorithms 1 and 2 share: move on while there is an unvisited
neighbour, backtrack to the parent when stuck, stop as soon as every vertex is visited."""

from __future__ import annotations

from collections.abc import Callable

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


def depth_first_walk(
    graph: ConnectivityGraph,
    start: int,
    choose: Callable[[int, list[bool]], int],
) -> np.ndarray:
    """Flown walk of a depth-first traversal from `start`.

    choose(curr, visited) returns the unvisited neighbour of curr to visit next, or -1 when there
    is none (then the walk backtracks to curr's parent). Plain Python lists: the traversal is
    inherently sequential and list indexing beats numpy scalar access by an order of magnitude.
    """
    n = graph.n
    visited = [False] * n
    parent = [-1] * n
    visited[start] = True
    walk = [start]
    curr, seen = start, 1
    while seen < n:
        k = choose(curr, visited)
        if k >= 0:
            parent[k] = curr
            visited[k] = True
            seen += 1
            curr = k
        else:
            curr = parent[curr]
            if curr < 0:
                raise disconnected(n, seen)
        walk.append(curr)
    return np.array(walk, dtype=np.int64)


def walk_length(graph: ConnectivityGraph, walk: np.ndarray) -> float:
    """True centre-to-centre length of a flown walk in metres."""
    c = graph.grid.centres(graph.cells[np.asarray(walk, dtype=np.int64)])
    return float(np.hypot(*np.diff(c, axis=0).T).sum())

"""Algorithm 2: global trajectory by the greedy strategy.

Start at a vertex of minimum degree; then always move to the unvisited neighbour that has the
fewest unvisited neighbours left (the pseudo-code's line 17 and the issue; the paper's prose says
"the most", which contradicts its own pseudo-code), and backtrack to the parent when stuck.
degree(i) is kept as the number of unvisited neighbours of i (lines 9-13, 23-27). Ties, for the
start and for every step, go to the lowest cell id.
"""

from __future__ import annotations

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes.walk import check_start, disconnected


def plan(graph: ConnectivityGraph, start: int | None = None) -> np.ndarray:
    """Flown walk of Algorithm 2 from `start` (default: the lowest-id vertex of minimum degree).

    One plain Python loop over lists (the walk is inherently sequential; list indexing beats
    numpy scalar access by an order of magnitude). degree[v] is v's count of unvisited
    neighbours for every v, so a vertex with none is left without scanning its neighbours."""
    n = graph.n
    start = check_start(graph, start, int(np.argmin(graph.degree)) if n else 0)
    nbrs = graph.neighbour_lists
    degree = graph.degree.tolist()
    visited = [False] * n
    parent = [-1] * n
    walk, curr, seen = [start], start, 1
    visited[start] = True
    for u in nbrs[start]:
        degree[u] -= 1
    while seen < n:
        if degree[curr]:
            k, fewest = -1, n
            for u in nbrs[curr]:  # sorted by cell id: strict < keeps the lowest id on ties
                if degree[u] < fewest and not visited[u]:
                    k, fewest = u, degree[u]
            parent[k], visited[k] = curr, True
            for u in nbrs[k]:
                degree[u] -= 1
            seen += 1
            curr = k
        else:
            curr = parent[curr]
            if curr < 0:
                raise disconnected(n, seen)
        walk.append(curr)
    return np.array(walk, dtype=np.int64)

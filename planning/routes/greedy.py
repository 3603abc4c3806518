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
from planning.routes.walk import check_start, depth_first_walk


def plan(graph: ConnectivityGraph, start: int | None = None) -> np.ndarray:
    """Flown walk of Algorithm 2 from `start` (default: the lowest-id vertex of minimum degree)."""
    start = check_start(graph, start, int(np.argmin(graph.degree)) if graph.n else 0)
    nbrs = graph.neighbour_lists
    degree = graph.degree.tolist()

    def mark(v: int) -> None:
        for u in nbrs[v]:
            degree[u] -= 1

    def fewest_unvisited(curr: int, visited: list[bool]) -> int:
        best, best_degree = -1, len(degree)
        for u in nbrs[curr]:  # sorted by cell id: strict < keeps the lowest id on ties
            if not visited[u] and degree[u] < best_degree:
                best, best_degree = u, degree[u]
        if best >= 0:
            mark(best)
        return best

    mark(start)
    return depth_first_walk(graph, start, fewest_unvisited)

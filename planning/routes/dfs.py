"""Algorithm 1: global trajectory by depth-first search.

Reading of the pseudo-code: vertex 1 is the vertex of the lowest cell id, and "any element of S"
is the unvisited neighbour of the lowest cell id, so the walk is reproducible.
"""

from __future__ import annotations

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes.walk import check_start, depth_first_walk


def plan(graph: ConnectivityGraph, start: int | None = None) -> np.ndarray:
    """Flown walk of Algorithm 1 from `start` (default: the vertex of the lowest cell id)."""
    start = check_start(graph, start, 0)
    nbrs = graph.neighbour_lists
    # Neighbours only ever become visited, so each list is scanned once: a cursor per vertex.
    cursor = [0] * graph.n

    def lowest_unvisited(curr: int, visited: list[bool]) -> int:
        row, p = nbrs[curr], cursor[curr]
        while p < len(row) and visited[row[p]]:
            p += 1
        cursor[curr] = p
        return row[p] if p < len(row) else -1

    return depth_first_walk(graph, start, lowest_unvisited)

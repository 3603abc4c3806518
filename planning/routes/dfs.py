"""Algorithm 1: global trajectory by depth-first search.

Reading of the pseudo-code: vertex 1 is the vertex of the lowest cell id, and "any element of S"
is the unvisited neighbour of the lowest cell id, so the walk is reproducible.

scipy's depth_first_order follows exactly this rule: from the vertex on top of its stack it goes
to the first unvisited vertex of the CSR row, and G's rows are sorted by cell id. It gives the
first visits and their parents; the backtracks between them (up the parent chain) are derived
from those at once (backtracks).
"""

from __future__ import annotations

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes.walk import check_start, disconnected


def plan(graph: ConnectivityGraph, start: int | None = None) -> np.ndarray:
    """Flown walk of Algorithm 1 from `start` (default: the vertex of the lowest cell id)."""
    from scipy.sparse import csgraph  # here, not at import: start-up (bench/startup.py)

    start = check_start(graph, start, 0)
    order, parent = csgraph.depth_first_order(
        graph.matrix, start, directed=True, return_predecessors=True
    )
    if len(order) < graph.n:
        raise disconnected(graph.n, len(order))
    return backtracks(order.astype(np.int64), parent.astype(np.int64))


def depths(order: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """Each vertex's depth in the search tree rooted at order[0], by pointer doubling: log2 of
    the deepest depth numpy passes instead of one Python step per vertex."""
    up = parent.copy()
    up[order[0]] = order[0]
    depth = (up != np.arange(len(up))).astype(np.int64)  # the distance to `up`
    while True:
        far = up[up]
        if np.array_equal(far, up):
            return depth
        depth += depth[up]
        up = far


def backtracks(order: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """The flown walk of a depth-first search from its first visits `order` and their `parent`:
    after the k-th visit the walk climbs the parent chain to the next visit's parent. The
    ancestor at depth d of the k-th visit is the last visit up to k at depth d (a DFS keeps its
    path on a stack), found by one searchsorted over the visits sorted by (depth, position)."""
    n = len(order)
    depth = depths(order, parent)
    at = depth[order]  # of each visit, in visiting order
    steps = at[:-1] - depth[parent[order[1:]]] + 1  # the visit itself, then one per climb
    k = np.repeat(np.arange(n - 1), steps)
    up = np.arange(len(k)) - np.repeat(np.cumsum(steps) - steps, steps)
    keys = at * n + np.arange(n)
    sorter = np.argsort(keys)
    last = np.searchsorted(keys[sorter], (at[k] - up) * n + k, side="right") - 1
    return np.r_[order[sorter[last]], order[-1]]

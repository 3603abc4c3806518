"""Shortest backtracks: moves between cells the walk does not join directly, flown as shortest
paths in the connectivity graph instead of the paper's chain of parents (`--backtrack shortest`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes.walk import disconnected, walk_length

if TYPE_CHECKING:
    from scipy import sparse


def grid_distance(graph: ConnectivityGraph, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A lower bound in metres on any path in G between cells a and b (cell ids): the octile
    distance with 8-adjacency, the Manhattan distance with 4-adjacency."""
    (ra, ca), (rb, cb) = graph.grid.rows_cols(a), graph.grid.rows_cols(b)
    return steps_distance(graph, np.abs(ra - rb), np.abs(ca - cb))


def steps_distance(graph: ConnectivityGraph, dr: np.ndarray, dc: np.ndarray) -> np.ndarray:
    """grid_distance between cells dr rows and dc columns apart."""
    if graph.adjacency == 4:
        return graph.grid.cell_size * (dr + dc)
    return graph.grid.cell_size * (np.maximum(dr, dc) + (np.sqrt(2.0) - 1) * np.minimum(dr, dc))


class ShortestPaths:
    """Shortest paths in G between given vertices, searched in a window of the grid around the
    pair and certified: the window grows until every path that leaves it is provably no shorter
    (its length is at least grid_distance via the ring just outside the window). The cost of a
    search grows with the pair's distance, not with n, so 10^6-vertex graphs stay cheap."""

    def __init__(self, graph: ConnectivityGraph) -> None:
        self.graph = graph
        grid = graph.grid
        self.vertex = np.full(grid.size, -1, dtype=np.int64)
        self.vertex[graph.cells] = np.arange(graph.n)
        self.rows, self.cols = grid.rows_cols(graph.cells)
        self._known: dict[tuple[int, int], np.ndarray] = {}
        self._slot = np.full(graph.n, -1, dtype=np.int32)  # a window's own vertex numbers

    def path(self, a: int, b: int) -> np.ndarray:
        """Vertices of a shortest path a -> b, both included (read-only: each pair is searched
        once, the joins of best and --backtrack shortest ask for many of the same pairs)."""
        known = self._known.get((a, b))
        if known is None:
            known = self._known[a, b] = self._search(a, b)
            known.flags.writeable = False
        return known

    def _search(self, a: int, b: int) -> np.ndarray:
        from scipy.sparse import csgraph  # here, not at import: start-up (bench/startup.py)

        g, grid = self.graph, self.graph.grid
        lo_r, hi_r = sorted((int(self.rows[a]), int(self.rows[b])))
        lo_c, hi_c = sorted((int(self.cols[a]), int(self.cols[b])))
        margin = 2
        while True:
            r0, r1 = max(lo_r - margin, 0), min(hi_r + margin, grid.nrows - 1)
            c0, c1 = max(lo_c - margin, 0), min(hi_c + margin, grid.ncols - 1)
            cells = (np.arange(r0, r1 + 1)[:, None] * grid.ncols + np.arange(c0, c1 + 1)).ravel()
            ids = self.vertex[cells]
            ids = ids[ids >= 0]
            sub = self._window(ids)
            ia, ib = np.searchsorted(ids, (a, b))
            dist, pred = csgraph.dijkstra(sub, indices=ia, return_predecessors=True)
            whole = (r0, r1, c0, c1) == (0, grid.nrows - 1, 0, grid.ncols - 1)
            if whole or dist[ib] <= self._outside(a, b, (r0, r1, c0, c1)) + 1e-9:
                break
            margin *= 2
        if not np.isfinite(dist[ib]):
            raise disconnected(g.n, int(np.isfinite(dist).sum()))
        out = [ib]
        while out[-1] != ia:
            out.append(pred[out[-1]])
        return ids[np.array(out[::-1])]

    def _window(self, ids: np.ndarray) -> sparse.csr_matrix:
        """G restricted to the vertices `ids` (increasing), as G.matrix[ids][:, ids] but straight
        from the CSR arrays: scipy's fancy indexing was most of a search's cost."""
        from scipy import sparse

        g, slot = self.graph, self._slot
        starts, counts = g.indptr[ids], g.degree[ids]
        ends = np.cumsum(counts)
        flat = np.arange(int(ends[-1])) + np.repeat(starts - (ends - counts), counts)
        slot[ids] = np.arange(len(ids), dtype=np.int32)
        local = slot[g.indices[flat]]
        slot[ids] = -1
        keep = local >= 0
        indptr = np.r_[0, np.cumsum(keep, dtype=np.int32)][np.r_[0, ends]]
        shape = (len(ids), len(ids))
        return sparse.csr_matrix((g.weights[flat[keep]], local[keep], indptr), shape=shape)

    def _outside(self, a: int, b: int, box: tuple[int, int, int, int]) -> float:
        """The shortest any a -> b path through a cell just outside the window can be."""
        grid = self.graph.grid
        r0, r1, c0, c1 = box
        rr = np.arange(r0 - 1, r1 + 2)
        cc = np.arange(c0 - 1, c1 + 2)
        ring_r = np.concatenate([np.full(len(cc), r0 - 1), np.full(len(cc), r1 + 1), rr, rr])
        ring_c = np.concatenate([cc, cc, np.full(len(rr), c0 - 1), np.full(len(rr), c1 + 1)])
        ok = (ring_r >= 0) & (ring_r < grid.nrows) & (ring_c >= 0) & (ring_c < grid.ncols)
        ring = ring_r[ok] * grid.ncols + ring_c[ok]
        if ring.size == 0:
            return np.inf
        ca, cb = self.graph.cells[a], self.graph.cells[b]
        return float(
            (grid_distance(self.graph, ca, ring) + grid_distance(self.graph, ring, cb)).min()
        )


def adjacent(graph: ConnectivityGraph, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether vertices a and b (arrays) are joined by an edge of G."""
    (ra, ca), (rb, cb) = graph.grid.rows_cols(graph.cells[a]), graph.grid.rows_cols(graph.cells[b])
    dr, dc = np.abs(ra - rb), np.abs(ca - cb)
    near = (dr <= 1) & (dc <= 1) & (dr + dc > 0)
    return near & (dr + dc == 1) if graph.adjacency == 4 else near


def join(
    graph: ConnectivityGraph,
    order: np.ndarray,
    path: Callable[[int, int], np.ndarray] | None = None,
) -> np.ndarray:
    """The flown walk through `order`: each move between non-adjacent consecutive vertices becomes
    path(a, b), a shortest path in G (default: graph.shortest_paths.path). Every vertex of G is an
    empty cell, so a path may pass over any of them; the walk ends where every vertex is seen."""
    order = np.asarray(order, dtype=np.int64)
    jumps = np.flatnonzero(~adjacent(graph, order[:-1], order[1:]))
    if jumps.size == 0:
        return order
    path = path or graph.shortest_paths.path
    pieces, last = [], 0
    for j in jumps.tolist():
        pieces.append(order[last:j])
        pieces.append(path(int(order[j]), int(order[j + 1]))[:-1])
        last = j + 1
    pieces.append(order[last:])
    walk = np.concatenate(pieces)
    # a path may pass over cells the order reaches later, the last ones too: stop at the last new
    return walk[: int(first_visits(walk).max()) + 1]


def first_visits(walk: np.ndarray) -> np.ndarray:
    """Positions in the walk where a vertex is visited for the first time, in order."""
    _, first = np.unique(walk, return_index=True)
    return np.sort(first)


def shortest_backtracks(graph: ConnectivityGraph, walk: np.ndarray) -> np.ndarray:
    """The walk with every backtrack flown as a shortest path in G instead of the parent chain:
    the first visits keep their order, the moves between two consecutive ones become a shortest
    path (only where it is shorter, so a walk never gets longer). A shortest path may pass over a
    cell the walk had not reached yet; that cell is then first visited earlier."""
    walk = np.asarray(walk, dtype=np.int64)
    order = walk[first_visits(walk)]
    shorter = join(graph, order)
    return shorter if walk_length(graph, shorter) < walk_length(graph, walk) else walk

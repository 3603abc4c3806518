"""Connectivity graph G: vertices are empty cells, edges join adjacent empty cells (Fig. 1).

A move between diagonal neighbours flies through their shared corner (see trajectory.py), so it is
an edge only where that corner is open (cells.py): where obstacles or the fence pinch the corner
shut, the gap is narrower than the clearance (zero wide at clearance 0) and the way is not one.

Stored as CSR arrays so 10^5+ cells stay cheap. Vertex v is cell `cells[v]`; vertices are in
increasing cell id and every neighbour list is sorted by cell id, so "lowest cell id first" tie
breaking is just "first in the list".
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from geo.errors import InputError
from planning.cells import EMPTY, Grid

if TYPE_CHECKING:
    from scipy import sparse

    from planning.routes.shortest import ShortestPaths

# (drow, dcol) of the 4 edge neighbours, then the 4 diagonal ones (Fig. 1a, 1b)
_OFFSETS = ((-1, 0), (0, -1), (0, 1), (1, 0), (-1, -1), (-1, 1), (1, -1), (1, 1))


@dataclass(frozen=True)
class ConnectivityGraph:
    """Undirected graph of empty cells in CSR form; weights are centre-to-centre metres."""

    grid: Grid
    adjacency: int  # 4 or 8
    cells: np.ndarray  # (n,) cell id of each vertex, increasing
    indptr: np.ndarray  # (n + 1,)
    indices: np.ndarray  # neighbour vertices, sorted by cell id within each row
    weights: np.ndarray  # edge length in metres, aligned with indices

    @property
    def n(self) -> int:
        return len(self.cells)

    @cached_property
    def degree(self) -> np.ndarray:
        return np.diff(self.indptr)

    def neighbours(self, v: int) -> np.ndarray:
        return self.indices[self.indptr[v] : self.indptr[v + 1]]

    @cached_property
    def neighbour_lists(self) -> list[list[int]]:
        """Python lists of neighbours: the fastest form for the inherently sequential planners."""
        ind = self.indices.tolist()
        ptr = self.indptr.tolist()
        return [ind[ptr[v] : ptr[v + 1]] for v in range(self.n)]

    def vertex_of(self, cell_ids: np.ndarray) -> np.ndarray:
        """Vertex index of each cell id, -1 for a cell that is not an empty cell."""
        cell_ids = np.asarray(cell_ids, dtype=np.int64)
        if self.n == 0:
            return np.full(cell_ids.shape, -1, dtype=np.int64)
        pos = np.minimum(np.searchsorted(self.cells, cell_ids), self.n - 1)
        return np.where(self.cells[pos] == cell_ids, pos, -1)

    @cached_property
    def matrix(self) -> sparse.csr_matrix:
        from scipy import sparse  # here, not at import: scipy costs start-up (bench/startup.py)

        return sparse.csr_matrix((self.weights, self.indices, self.indptr), shape=(self.n, self.n))

    @cached_property
    def shortest_paths(self) -> ShortestPaths:
        """The graph's shortest-path searches, one per pair of vertices however often asked."""
        from planning.routes.shortest import ShortestPaths  # routes build on this module

        return ShortestPaths(self)

    def centres(self) -> np.ndarray:
        return self.grid.centres(self.cells)

    def components(self) -> tuple[int, np.ndarray]:
        """Number of connected components and the component label of each vertex."""
        from scipy.sparse import csgraph

        count, labels = csgraph.connected_components(self.matrix, directed=False)
        return int(count), labels

    def require_connected(self, source: str = "") -> None:
        """The paper's assumption 3: refuse a graph whose empty cells are not all connected."""
        count, labels = self.components()
        if count <= 1:
            return
        sizes = np.bincount(labels)
        order = np.argsort(-sizes, kind="stable")
        parts = ", ".join(
            f"#{k + 1}: {sizes[c]} cell{'s' if sizes[c] > 1 else ''} from cell "
            f"{self.cells[np.flatnonzero(labels == c)[0]]}"
            for k, c in enumerate(order[:6])
        )
        more = f", and {count - 6} more" if count > 6 else ""
        raise InputError(
            f"{source}: at {self.grid.cell_size:g} m cells the empty cells form {count} separate "
            f"connectivity-graph components ({parts}{more}); a smaller cell size may join them "
            "unless obstacles wall them off (joining components by transits is not supported yet)"
        )


def build_graph(grid: Grid, adjacency: int = 8) -> ConnectivityGraph:
    """Vectorized construction: one numpy pass per neighbour offset."""
    if adjacency not in (4, 8):
        raise InputError(f"adjacency must be 4 or 8, not {adjacency}")
    cells = np.flatnonzero(grid.states == EMPTY)
    vertex = np.full(grid.size, -1, dtype=np.int64)
    vertex[cells] = np.arange(len(cells))
    rows, cols = grid.rows_cols(cells)
    src, dst, w = [], [], []
    for dr, dc in _OFFSETS[:adjacency]:
        r, c = rows + dr, cols + dc
        ok = (r >= 0) & (r < grid.nrows) & (c >= 0) & (c < grid.ncols)
        if dr and dc and grid.corners is not None:  # the corner shared with the diagonal cell
            corner = (rows + max(dr, 0)) * (grid.ncols + 1) + cols + max(dc, 0)
            ok &= grid.corners[corner]
        nb = np.full(len(cells), -1, dtype=np.int64)
        nb[ok] = vertex[r[ok] * grid.ncols + c[ok]]
        has = nb >= 0
        src.append(np.flatnonzero(has))
        dst.append(nb[has])
        w.append(np.full(int(has.sum()), grid.cell_size * np.hypot(dr, dc)))
    s, d, wt = np.concatenate(src), np.concatenate(dst), np.concatenate(w)
    order = np.lexsort((d, s))  # row-major, neighbours by vertex = by cell id
    s, d, wt = s[order], d[order], wt[order]
    indptr = np.zeros(len(cells) + 1, dtype=np.int64)
    np.cumsum(np.bincount(s, minlength=len(cells)), out=indptr[1:])
    return ConnectivityGraph(grid, adjacency, cells, indptr, d, wt)

"""Fixed cell decomposition: square cells classified empty / mixed / full (the paper, III.A).

The grid is anchored at the south-west corner of the area's bounding box. GeoJSON coordinates
are rounded to about a centimetre, so the area boundary gets a tolerance: a border cell that sticks
out of the area by less than it is still inside, and the column/row counts ignore a sliver
narrower than it. Obstacles get no tolerance: a thin pole makes its cell mixed.

With a clearance the cells decompose the workspace's planning area and grown obstacles; that area
is first shrunk by the tolerance, so that a border cell sticking out by less than the tolerance
still keeps the clearance from the fence.

A grid corner is open when it lies inside C_free, farther than the tolerance from its boundary: a
move between diagonal neighbours passes through their shared corner, and a closed corner is where
obstacles (or the fence) pinch that way shut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from geo.errors import InputError
from planning.workspace import Workspace

OUTSIDE, EMPTY, MIXED, FULL = -1, 0, 1, 2
# Overlaps below this many square metres are projection round-off, not geometry: a cell whose
# edge an obstacle touches must stay empty even when the two edges differ by a nanometre.
AREA_EPS = 1e-6
STATE_NAMES = {EMPTY: "empty", MIXED: "mixed", FULL: "full"}


@dataclass(frozen=True)
class Grid:
    """The cells of one decomposition. Cell id = row * ncols + col; row 0 south, col 0 west."""

    origin: tuple[float, float]  # south-west corner, local metres
    cell_size: float
    ncols: int
    nrows: int
    states: np.ndarray  # (nrows * ncols,) int8: OUTSIDE (dropped), EMPTY, MIXED or FULL
    # ((nrows + 1) * (ncols + 1),) bool, corner id = row * (ncols + 1) + col: the corner is open.
    # Only corners shared by two diagonal empty cells are tested; None: all open (a bare grid).
    corners: np.ndarray | None = None

    @property
    def size(self) -> int:
        return self.ncols * self.nrows

    def counts(self) -> dict[str, int]:
        """Number of empty, mixed and full cells (dropped cells are not cells of C)."""
        return {name: int(np.count_nonzero(self.states == s)) for s, name in STATE_NAMES.items()}

    def ids_with(self, state: int) -> np.ndarray:
        return np.flatnonzero(self.states == state)

    def rows_cols(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.divmod(np.asarray(ids, dtype=np.int64), self.ncols)

    def centres(self, ids: np.ndarray) -> np.ndarray:
        """(k, 2) centres of the given cells."""
        rows, cols = self.rows_cols(ids)
        l = self.cell_size
        return np.column_stack(
            [self.origin[0] + (cols + 0.5) * l, self.origin[1] + (rows + 0.5) * l]
        )

    def bounds(self, ids: np.ndarray) -> np.ndarray:
        """(k, 4) xmin, ymin, xmax, ymax of the given cells."""
        lo = self.centres(ids) - self.cell_size / 2
        return np.column_stack([lo, lo + self.cell_size])

    def boxes(self, ids: np.ndarray) -> np.ndarray:
        """The given cells as an array of shapely polygons."""
        b = self.bounds(ids)
        return shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3])

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """Cell id containing each point (-1 off the grid); a point on a shared edge goes north/east."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        col = np.floor((xy[:, 0] - self.origin[0]) / self.cell_size).astype(np.int64)
        row = np.floor((xy[:, 1] - self.origin[1]) / self.cell_size).astype(np.int64)
        ok = (col >= 0) & (col < self.ncols) & (row >= 0) & (row < self.nrows)
        return np.where(ok, row * self.ncols + col, -1)


def _interior_hits(cells: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Which cells share interior with some obstacle (touching its boundary only does not count)."""
    hit = np.zeros(len(cells), dtype=bool)
    if len(obstacles) == 0:
        return hit
    tree = shapely.STRtree(obstacles)
    pairs = tree.query(cells, predicate="intersects")
    touch = tree.query(cells, predicate="touches")
    n = len(obstacles)
    interior = np.setdiff1d(pairs[0] * n + pairs[1], touch[0] * n + touch[1])
    c, o = np.divmod(interior, n)
    inside = shapely.covers(obstacles[o], cells[c])  # a hit without the costly intersection
    hit[c[inside]] = True
    c, o = c[~inside], o[~inside]
    overlap = shapely.area(shapely.intersection(cells[c], obstacles[o]))
    hit[c[overlap > AREA_EPS]] = True
    return hit


def _free_areas(cells: np.ndarray, ws: Workspace) -> np.ndarray:
    """Area of each cell's intersection with C_free, from the obstacles that touch the cell only.

    Why: intersecting a cell with the whole of C_free costs the vertices of every obstacle in the
    area, which grow with it (quadratic at 10^6 cells). The connected parts of the obstacle union
    are disjoint, so the covered area of a cell is the sum of its overlaps with the parts an
    STRtree finds for it; free area = (cell within the planning area) - covered area.
    """
    area = ws.planning_area
    shapely.prepare(area)
    clipped = cells.copy()
    out = ~shapely.covers(area, cells)
    clipped[out] = shapely.intersection(cells[out], area)
    free = shapely.area(clipped)
    parts = shapely.get_parts(ws.obstacle_union)
    if len(parts) == 0:
        return free
    c, o = shapely.STRtree(parts).query(clipped, predicate="intersects")
    # a part that covers the cell takes all of it (free area 0 up to round-off either way)
    covered = shapely.area(clipped[c])
    cut = np.flatnonzero(~shapely.covers(parts[o], clipped[c]))
    covered[cut] = shapely.area(shapely.intersection(clipped[c[cut]], parts[o[cut]]))
    return free - np.bincount(c, weights=covered, minlength=len(cells))


def _open_corners(grid: Grid, ws: Workspace, gap: float) -> np.ndarray:
    """Which corners shared by two diagonal empty cells lie in C_free, more than `gap` from its
    boundary (the others are all left open: no move passes through them)."""
    empty = np.zeros((grid.nrows + 2, grid.ncols + 2), dtype=bool)  # padded: corner (i, j) has
    empty[1:-1, 1:-1] = (grid.states == EMPTY).reshape(grid.nrows, grid.ncols)  # cells around
    sw, se, nw, ne = empty[:-1, :-1], empty[:-1, 1:], empty[1:, :-1], empty[1:, 1:]
    ids = np.flatnonzero(((sw & ne) | (se & nw)).ravel())
    corners = np.ones((grid.nrows + 1) * (grid.ncols + 1), dtype=bool)
    if len(ids):
        row, col = np.divmod(ids, grid.ncols + 1)
        l = grid.cell_size
        pts = shapely.points(grid.origin[0] + col * l, grid.origin[1] + row * l)
        edge = shapely.boundary(ws.free)
        shapely.prepare(edge)
        corners[ids] = shapely.covers(ws.free, pts) & ~shapely.dwithin(edge, pts, gap)
    return corners


def decompose(ws: Workspace, cell_size: float, tolerance: float = 0.01) -> Grid:
    """Classify every cell of the grid over the area's bounding box, vectorized with shapely."""
    if not (cell_size > 0 and math.isfinite(cell_size)):
        raise InputError(f"{ws.source}: cell size {cell_size} m must be a positive number")
    if tolerance < 0:
        raise InputError(f"{ws.source}: tolerance {tolerance} m must be >= 0")
    area = ws.planning_area
    if area.is_empty:
        raise InputError(
            f"{ws.source}: a clearance of {ws.clearance:g} m from the boundary leaves no area"
        )
    corner_gap = max(tolerance, 1e-6 * cell_size)
    if ws.clearance > 0 and tolerance > 0:
        area = shapely.buffer(area, -tolerance)  # a cell sticking out stays inside the margin
    x0, y0, x1, y1 = area.bounds
    width, height = x1 - x0, y1 - y0
    if cell_size > min(width, height) + tolerance:
        raise InputError(
            f"{ws.source}: cell size {cell_size:g} m is larger than the area "
            f"({width:.1f} m x {height:.1f} m)"
        )
    ncols = max(1, math.ceil((width - tolerance) / cell_size))
    nrows = max(1, math.ceil((height - tolerance) / cell_size))
    grid = Grid((x0, y0), float(cell_size), ncols, nrows, np.full(ncols * nrows, OUTSIDE, np.int8))
    ids = np.arange(grid.size)
    cells = grid.boxes(ids)

    shapely.prepare(area)
    area_tol = shapely.buffer(area, tolerance, join_style="mitre") if tolerance > 0 else area
    shapely.prepare(area_tol)
    inside = shapely.covers(area_tol, cells)
    in_c = inside.copy()
    edge = np.flatnonzero(~inside & shapely.intersects(area, cells))
    in_c[edge] = shapely.area(shapely.intersection(cells[edge], area)) > AREA_EPS
    empty = in_c & inside & ~_interior_hits(cells, ws.grown)

    states = np.full(grid.size, OUTSIDE, np.int8)
    states[empty] = EMPTY
    rest = np.flatnonzero(in_c & ~empty)
    if len(rest):
        # Full = the cell's intersection with C_free has no area.
        free_area = _free_areas(cells[rest], ws)
        states[rest] = np.where(free_area <= AREA_EPS, FULL, MIXED)
    grid = Grid(grid.origin, grid.cell_size, ncols, nrows, states)
    corners = _open_corners(grid, ws, corner_gap)
    return Grid(grid.origin, grid.cell_size, ncols, nrows, states, corners)


def node_counts(ws: Workspace, grid: Grid) -> dict[str, int]:
    """Nodes total / useless / useful / localizable.

    Useless nodes lie in C_obst, which here includes nodes outside the area C (no beacon may go
    there either); useful nodes lie in C_free. Both are the scene's own: a node within the
    clearance of a building is still a node a beacon can serve. Localizable is the paper's
    one-hop measure: a useful node lying in an empty cell.
    """
    pts = shapely.points(ws.nodes) if len(ws.nodes) else np.array([], dtype=object)
    useful = shapely.covers(ws.scene_free, pts) if len(pts) else np.zeros(0, dtype=bool)
    cell = grid.cell_of(ws.nodes)
    in_empty = np.zeros(len(cell), dtype=bool)
    on_grid = cell >= 0
    in_empty[on_grid] = grid.states[cell[on_grid]] == EMPTY
    return {
        "total": int(len(pts)),
        "useless": int(np.count_nonzero(~useful)),
        "useful": int(np.count_nonzero(useful)),
        "localizable": int(np.count_nonzero(useful & in_empty)),
    }

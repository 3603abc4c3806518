"""Transits: shortest obstacle-free ways between home and any point of the route, through C_free.

One Dijkstra from home's empty cell on the connectivity graph gives every empty cell its way home
and an upper bound on that way's length and waypoint count. Components of the graph that C_free
connects are bridged by shortest C_free paths (planning.freepaths, the machinery that joins the
complete trajectory), and a way is pulled taut inside C_free (string pulling), so it never leaves
the free space the cells were decomposed from. A home outside C_free (the road beside a field)
flies the shortest obstacle-free way to the nearest empty cell; `corridor` is what the inclusion
fence must add for it.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from geo.errors import InputError
from planning.clearance import boundary_cells
from planning.freepaths import free_paths, length
from planning.graph import ConnectivityGraph
from planning.workspace import Workspace

# A default home is put this far inside C_free: the distance ArduPilot keeps from the fence
# (FENCE_MARGIN, AC_FENCE_MARGIN_DEFAULT = 2 m in libraries/AC_Fence/AC_Fence.h).
HOME_INSET_M = 2.0
# Half-width of the inclusion-fence corridor around the way from an outside home to the area.
CORRIDOR_M = 10.0
_ENTRY_CANDIDATES = 16  # nearest empty cells an outside home tries to reach
# The farthest a home point may lie outside the area. Why 1 km: a multicopter at 5 m/s spends
# over 3 minutes each way on it, a fifth of a 30-minute battery before any cell is covered, and a
# home farther out is almost surely a wrong file (another site, or lat/lon swapped).
MAX_HOME_DISTANCE_M = 1000.0
# String pulling tests every later point within this many, and points at doubling steps beyond.
TAUT_WINDOW = 64
# Route points tested at once by bounds: their temporaries (a cell box, flags and indices per
# point) took 430 MB above the route at 10^6 cells (3.9 million points) when tested all at once.
_BOUNDS_BLOCK = 250_000
# A cell grown by this much inside C_free needs no sight test from its centre (round-off).
CELL_SLACK_M = 1e-3
TAUT_CHUNK = 4  # tried points tested at once, farthest first


def segments_between(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Shapely segments starts[k] -> ends[k]."""
    return shapely.linestrings(np.stack([starts, ends], axis=1).reshape(-1, 2, 2))


def default_home(ws: Workspace) -> tuple[float, float]:
    """Home when the scene gives none: the area's boundary point nearest its centroid, moved
    HOME_INSET_M inside the largest part of C_free. It depends on the scene alone, never on the
    cell size or the planner."""
    parts = list(getattr(ws.free, "geoms", [ws.free]))
    if not parts or ws.free.is_empty:
        raise InputError(f"{ws.source}: the area has no free space left around its obstacles")
    edge = shapely.shortest_line(ws.area.boundary, ws.area.centroid).coords[0]
    largest = max(parts, key=lambda p: p.area)
    inner = shapely.buffer(largest, -HOME_INSET_M)
    target = largest if inner.is_empty else inner
    x, y = shapely.shortest_line(target, Point(edge)).coords[0]
    return float(x), float(y)


def corridor(path: np.ndarray, width: float = CORRIDOR_M) -> Polygon:
    """The inclusion-fence corridor (local metres) around a way from home: `width` either side."""
    path = np.asarray(path, dtype=float)
    line = shapely.linestrings(path) if len(path) > 1 else shapely.points(path[0])
    return shapely.buffer(line, width)


def _outer_space(ws: Workspace, home: np.ndarray) -> shapely.Geometry:
    """Where the way from an outside home may go: around the area and home, off the obstacles."""
    hull = shapely.convex_hull(shapely.union(ws.area, Point(home)))
    return shapely.difference(shapely.buffer(hull, CORRIDOR_M), ws.obstacle_union)


def entry(
    ws: Workspace, graph: ConnectivityGraph, home: np.ndarray
) -> tuple[int, np.ndarray, bool]:
    """Where the beacon enters the cells from home: a vertex of G, the obstacle-free path home ..
    that vertex's centre (just [home] when home lies in its cell), and whether that path leaves
    C_free (home outside the area or inside its clearance)."""
    home = np.asarray(home, dtype=float)
    v = int(graph.vertex_of(graph.grid.cell_of(home[None, :]))[0])
    if v >= 0:
        return v, home[None, :], False
    where = f"{ws.source}: the home point"
    away = float(shapely.distance(ws.area, Point(home)))
    if away > MAX_HOME_DISTANCE_M:
        raise InputError(
            f"{where} lies {away / 1000:.1f} km from the area, more than the "
            f"{MAX_HOME_DISTANCE_M:g} m a flight to it may take: is it the right file?"
        )
    if shapely.contains(ws.obstacle_union, Point(home)):
        raise InputError(f"{where} lies inside an obstacle; move it")
    inside = bool(shapely.covers(ws.free, Point(home)))
    space = ws.free if inside else _outer_space(ws, home)
    centres = graph.centres()
    near = np.argsort(np.hypot(*(centres - home).T), kind="stable")[:_ENTRY_CANDIDATES]
    ways = free_paths(space).paths(home, centres[near])
    found = [(length(w), k) for k, w in enumerate(ways) if w is not None]
    if not found:
        raise InputError(f"{where} cannot reach the empty cells without crossing an obstacle")
    k = min(found)[1]
    return int(near[k]), ways[k], not inside


class Transits:
    """Shortest obstacle-free ways between home and any point of the route.

    One Dijkstra from home's empty cell on the connectivity graph (with C_free bridges between
    its components) gives, for every empty cell, the way home and an upper bound on its length
    and waypoint count. `corridor` is the fence corridor an outside home needs (else None).
    """

    def __init__(self, graph: ConnectivityGraph, ws: Workspace, home: tuple[float, float]) -> None:
        from scipy import sparse  # here, not at import: scipy costs start-up (bench/startup.py)
        from scipy.sparse import csgraph

        self.graph = graph
        self.workspace = ws
        self.free = free = ws.free
        self.source = ws.source
        self.home = np.asarray(home, dtype=float)
        self.centres = graph.centres()
        self.paths = free_paths(free)
        self.home_v, way_in, self.outside = entry(ws, graph, self.home)
        self.entry = list(way_in[1:-1])
        self.corridor = corridor(way_in) if self.outside else None
        self.bridges = self._bridges()
        rows = [a for a, b in self.bridges] + [b for a, b in self.bridges]
        cols = [b for a, b in self.bridges] + [a for a, b in self.bridges]
        w = [length(p) for p in self.bridges.values()] * 2
        matrix = graph.matrix + sparse.csr_matrix((w, (rows, cols)), shape=graph.matrix.shape)
        dist, self.pred = csgraph.dijkstra(
            matrix, directed=False, indices=self.home_v, return_predecessors=True
        )
        self.dist = dist + length(way_in)
        lift = _lifting(np.where(np.isfinite(dist) & (self.pred >= 0), self.pred, -1))
        self.depth = _root_sums(lift, (lift[0] != np.arange(graph.n)).astype(np.int64))  # edges
        self.hops = self._hops(dist, lift)
        self._pred = self.pred.tolist()
        empty = np.zeros(0, np.int64)
        self._tested: tuple[np.ndarray, np.ndarray, np.ndarray, dict[int, np.ndarray]] = (
            empty,
            np.zeros((0, 2)),
            empty,
            {},
        )
        self._ways: dict[tuple[int, float, float], np.ndarray] = {}
        self._sight: dict[tuple[float, float, float, float], bool] = {}

    def _bridges(self) -> dict[tuple[int, int], np.ndarray]:
        """A shortest C_free path from home's cell to the nearest cell of each other component."""
        count, labels = self.graph.components()
        if count == 1:
            return {}
        start = self.centres[self.home_v]
        gap = np.hypot(*(self.centres - start).T)
        others = [c for c in range(count) if c != labels[self.home_v]]
        reps = [int(np.flatnonzero(labels == c)[np.argmin(gap[labels == c])]) for c in others]
        ways = self.paths.paths(start, self.centres[reps])
        if any(w is None for w in ways):
            raise InputError(f"{self.source}: part of the route cannot be reached from home")
        return {(self.home_v, r): w for r, w in zip(reps, ways)}

    def _hops(self, dist: np.ndarray, lift: list[np.ndarray]) -> np.ndarray:
        """Number of waypoints on the way home from each vertex (-1: unreachable): each vertex's
        depth in the shortest-path tree, a bridge counting its inner points, by pointer doubling
        (log n numpy passes instead of a Python step per vertex)."""
        up = lift[0]
        step = (up != np.arange(self.graph.n)).astype(np.int64)
        for (a, b), bridge in self.bridges.items():
            for u, p in ((a, b), (b, a)):
                if up[u] == p:
                    step[u] += len(bridge) - 2
        return np.where(np.isfinite(dist), _root_sums(lift, step) + 1, -1)

    def _vertices(self, cells: np.ndarray) -> np.ndarray:
        v = self.graph.vertex_of(cells)
        if (v < 0).any() or (self.hops[np.maximum(v, 0)] < 0).any():
            raise InputError(f"{self.source}: part of the route cannot be reached from home")
        return v

    def _detours(self, v: np.ndarray, points: np.ndarray) -> dict[int, np.ndarray]:
        """The ways from a vertex's centre to its point that cannot be straight (the point is
        not in sight: a point of a join between components), by index: C_free shortest paths."""
        v = np.asarray(v)
        test = np.flatnonzero(~self._in_free_cell(v, points))
        blind = test[~self.paths.clear(self.centres[v[test]], points[test])]
        blind = blind[
            ~shapely.covers(self.free, segments_between(self.centres[v[blind]], points[blind]))
        ]
        ways = {}
        for u in np.unique(v[blind]):
            ks = blind[v[blind] == u]
            for k, w in zip(ks, self.paths.paths(self.centres[u], points[ks])):
                if w is not None:  # else the point is outside C_free by the area tolerance
                    ways[int(k)] = w
        return ways

    @cached_property
    def _near_boundary(self) -> tuple[np.ndarray, np.ndarray]:
        """A superset of the cells that, grown by CELL_SLACK_M, meet C_free's boundary, as a
        bool grid [col, row] padded to hold all of C_free (planning.clearance's grid of boundary
        pieces, with twice the slack for its round-off; no geometry per cell), and the padding
        (cols, rows) before the grid's cell 0."""
        grid, cell = self.graph.grid, self.graph.grid.cell_size
        lo, hi = np.split(shapely.bounds(self.free), 2)
        size = np.array([grid.ncols, grid.nrows])
        pad = np.maximum(np.ceil((grid.origin - lo) / cell), 0).astype(np.int64) + 2
        end = np.maximum(np.ceil((hi - grid.origin) / cell).astype(np.int64), size) + 2
        origin = np.asarray(grid.origin) - pad * cell
        near = boundary_cells(self.free, origin, cell, tuple(pad + end), 2 * CELL_SLACK_M)
        return near, pad

    def _in_free_cell(self, v: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Whether each point lies in vertex v's cell and that cell, grown by CELL_SLACK_M, in
        C_free's interior (it meets no edge of C_free's boundary and its centre is inside):
        then the segment from the centre is clear without a test (the cell is convex), and the
        tests of the many points far from any obstacle are saved. A cell only near the boundary
        is tested as if crossed: its points are tested, and found clear, one by one."""
        u, back = np.unique(v, return_inverse=True)
        rows, cols = self.graph.grid.rows_cols(self.graph.cells[u])
        near, pad = self._near_boundary
        crossed = near[cols + pad[0], rows + pad[1]]
        centre = self.centres[u]
        inner = (~crossed & shapely.contains_xy(self.free, centre[:, 0], centre[:, 1]))[back]
        box = self.graph.grid.bounds(self.graph.cells[u])[back]
        return inner & np.all((points >= box[:, :2]) & (points <= box[:, 2:]), axis=1)

    def bounds(self, cells: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per route point: an upper bound on the transit length home and on its waypoints
        (straight from its cell's centre, as arrays; the few detours one by one)."""
        v = self._vertices(cells)
        points = np.asarray(points, dtype=float)
        extra = np.hypot(*(points - self.centres[v]).T)
        hops = np.zeros(len(v), dtype=np.int64)
        detours = {}
        for lo in range(0, len(v), _BOUNDS_BLOCK):  # each point on its own: blocks cap memory
            part = self._detours(v[lo : lo + _BOUNDS_BLOCK], points[lo : lo + _BOUNDS_BLOCK])
            detours.update({lo + k: w for k, w in part.items()})
        for k, w in detours.items():
            extra[k], hops[k] = length(w), len(w) - 2
        self._remember_last_legs(cells, points, detours)
        return self.dist[v] + extra, self.hops[v] + hops + len(self.entry)

    def path_from_home(self, xy: np.ndarray, cell: int) -> np.ndarray:
        """Polyline home -> xy, obstacle-free, pulled taut; kept, as the split and the sorties
        ask for the same ways (read-only: do not modify the returned array)."""
        key = (int(cell), float(xy[0]), float(xy[1]))
        if key not in self._ways:
            self._ways[key] = self._path_from_home(np.asarray(xy, dtype=float), key)
        return self._ways[key]

    def _remember_last_legs(
        self, cells: np.ndarray, points: np.ndarray, detours: dict[int, np.ndarray]
    ) -> None:
        """Keep the points `bounds` tested (sorted by cell) and the detours it found: the ways
        home of the same points then need no sight test again."""
        order = np.argsort(cells, kind="stable")
        self._tested = (np.asarray(cells)[order], points[order], order, detours)

    def _last_leg(self, v: int, xy: np.ndarray, cell: int) -> np.ndarray:
        """The way from vertex v's centre to xy (straight if in sight, else a detour)."""
        cells, points, order, detours = self._tested
        lo, hi = np.searchsorted(cells, [cell, cell + 1])
        same = np.flatnonzero((points[lo:hi] == xy).all(axis=1))
        if len(same):
            known = detours.get(int(order[lo + same[0]]))
        else:
            known = self._detours(np.array([v]), xy[None, :]).get(0)
        return np.array([self.centres[v], xy]) if known is None else known

    def _path_from_home(self, xy: np.ndarray, key: tuple[int, float, float]) -> np.ndarray:
        v = int(self._vertices(np.array([key[0]]))[0])
        last = self._last_leg(v, xy, key[0])
        pts = np.vstack([self.home, *self.entry, self._chain_points(v), last[1:]])
        return self._taut(pts, len(self.entry) + 1 if self.outside else 0)

    def _chain_points(self, v: int) -> np.ndarray:
        """The centres home's vertex .. v on the shortest-path tree, a bridge's inner points
        between its two ends (a Python walk over a list: numpy scalar indexing costs more)."""
        pred, chain = self._pred, [v]
        while chain[-1] != self.home_v:
            chain.append(pred[chain[-1]])
        chain.reverse()
        inserts = []  # (position in chain after which, inner points)
        for (a, b), bridge in self.bridges.items():
            for u, w, inner in ((a, b, bridge[1:-1]), (b, a, bridge[-2:0:-1])):
                k = int(self.depth[u])  # chain[k] is v's ancestor at u's depth
                if k + 1 < len(chain) and chain[k] == u and chain[k + 1] == w:
                    inserts.append((k, inner))
        pieces, start = [], 0
        for k, inner in sorted(inserts, key=lambda e: e[0]):
            pieces += [self.centres[chain[start : k + 1]], inner]
            start = k + 1
        pieces.append(self.centres[chain[start:]])
        return np.vstack(pieces)

    def _taut(self, pts: np.ndarray, first: int) -> np.ndarray:
        """String pulling: from each kept point, jump to the farthest later point seen in C_free.
        The first `first` legs (an outside home's way in) stay as they are. Later points are
        tried all within TAUT_WINDOW and at doubling steps beyond it, so a way across a large
        area costs about TAUT_WINDOW + log(points) segment tests per kept point, not all points;
        they are tested farthest first, TAUT_CHUNK at a time, as the farthest seen is the jump
        (the points as tuples: the few tested per jump cost less than numpy's calls)."""
        xy = list(map(tuple, pts.tolist()))
        out = xy[: first + 1]
        i = first
        while i < len(xy) - 1:
            i = i + self._jump(xy, i)
            out.append(xy[i])
        way = np.array(out)
        keep = np.r_[True, np.any(np.diff(way, axis=0) != 0, axis=1)]
        return way[keep]

    def _jump(self, xy: list[tuple[float, float]], i: int) -> int:
        """How far ahead of point i the farthest tried point in sight is (1 if none is)."""
        rest = len(xy) - 1 - i
        ahead = list(range(1, min(rest, TAUT_WINDOW) + 1))
        if rest > TAUT_WINDOW:
            far = 2 * TAUT_WINDOW
            while far < rest:
                ahead.append(far)
                far *= 2
            ahead.append(rest)
        for hi in range(len(ahead), 0, -TAUT_CHUNK):
            tried = ahead[max(hi - TAUT_CHUNK, 0) : hi][::-1]
            for step, seen in zip(tried, self._sees([xy[i] + xy[i + k] for k in tried])):
                if seen:
                    return step
        return 1

    def _sees(self, segs: list[tuple[float, ...]]) -> list[bool]:
        """Whether each segment (x0, y0, x1, y1) lies in C_free; kept, as the ways home of nearby
        points share most of their chains and so test the same segments (three in four). A
        segment that meets an obstacle apart from C_free leaves it: only the others are covers'."""
        todo = [seg for seg in segs if seg not in self._sight]
        if todo:
            lines = shapely.linestrings(np.array(todo).reshape(-1, 2, 2))
            seen = np.zeros(len(todo), dtype=bool)
            tested = np.ones(len(todo), dtype=bool)
            if self._walls is not None:
                tested = ~shapely.intersects(self._walls, lines)
            if tested.any():
                seen[tested] = shapely.covers(self.free, lines[tested])
            self._sight.update(zip(todo, seen.tolist()))
        return [self._sight[seg] for seg in segs]

    @cached_property
    def _walls(self) -> shapely.Geometry | None:
        """The scene's own obstacles, prepared, if none meets C_free (a clearance keeps them
        apart): a segment into one surely leaves C_free, and that test costs a few microseconds
        where covers costs tens; None if they meet C_free (no clearance) or there are none."""
        ws = self.workspace
        if not len(ws.obstacles) or ws.clearance <= 0:
            return None
        walls = ws.obstacle_union_original
        shapely.prepare(walls)
        return None if shapely.intersects(self.free, walls) else walls


def _lifting(up: np.ndarray) -> list[np.ndarray]:
    """The 2**k-th ancestor of every vertex of a tree (parent `up`, -1 at roots), k = 0, 1, ..
    until every vertex points at its root (a root points at itself)."""
    lift = [np.where(up >= 0, up, np.arange(len(up)))]
    while not np.array_equal(lift[-1][lift[-1]], lift[-1]):
        lift.append(lift[-1][lift[-1]])
    return lift


def _root_sums(lift: list[np.ndarray], step: np.ndarray) -> np.ndarray:
    """Per vertex: the sum of `step` over it and its ancestors below the root (pointer doubling,
    log(depth) numpy passes)."""
    total = step
    for up in lift[:-1]:
        total = total + total[up]
    return total

"""Transits: shortest obstacle-free ways between home and any point of the route, through C_free.

One Dijkstra from home's empty cell on the connectivity graph gives every empty cell its way home
and an upper bound on that way's length and waypoint count; a way is then pulled taut inside
C_free (string pulling), so it never leaves the free space the cells were decomposed from.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.sparse import csgraph

from geo.errors import InputError
from planning.graph import ConnectivityGraph
from planning.workspace import Workspace


def segments(start: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Shapely segments from one point to each of several."""
    return shapely.linestrings(np.stack([np.broadcast_to(start, ends.shape), ends], axis=1))


class Transits:
    """Shortest obstacle-free ways between home and any point of the route.

    One Dijkstra from home's empty cell on the connectivity graph gives, for every empty cell,
    the way home and an upper bound on its length and waypoint count.
    """

    def __init__(
        self, graph: ConnectivityGraph, ws: Workspace, home: tuple[float, float], fence: bool
    ) -> None:
        self.graph = graph
        self.free = free = ws.free
        self.obstacles = ws.obstacle_union
        self.home = np.asarray(home, dtype=float)
        self.centres = graph.centres()
        home_v = int(graph.vertex_of(graph.grid.cell_of(self.home[None, :]))[0])
        # A home outside every empty cell is joined to the nearest empty cell it sees directly.
        self.outside = not bool(shapely.covers(free, shapely.points(self.home)))
        if self.outside and fence:
            raise InputError(
                f"home ({self.home[0]:.1f}, {self.home[1]:.1f}) m is outside the area or inside "
                "an obstacle: the vehicle could not arm inside the geofence; move home or plan "
                "without a geofence (fence False)"
            )
        self.entry: list[np.ndarray] = []
        if home_v < 0:
            home_v = self._visible_vertex()
            self.entry = [self.centres[home_v]]
        dist, self.pred = csgraph.dijkstra(
            graph.matrix, directed=False, indices=home_v, return_predecessors=True
        )
        self.home_v = home_v
        self.dist = dist + float(np.hypot(*(self.centres[home_v] - self.home)))
        self.hops = self._hops(dist)

    def _visible_vertex(self) -> int:
        order = np.argsort(np.hypot(*(self.centres - self.home).T), kind="stable")
        lines = segments(self.home, self.centres[order])
        if self.outside:
            ok = ~shapely.relate_pattern(lines, self.obstacles, "T********")
        else:
            ok = shapely.covers(self.free, lines)
        if not ok.any():
            raise InputError(
                f"home ({self.home[0]:.1f}, {self.home[1]:.1f}) m: no empty cell can be reached "
                "in a straight line without crossing an obstacle"
            )
        return int(order[np.argmax(ok)])

    def _hops(self, dist: np.ndarray) -> np.ndarray:
        """Number of graph vertices on the way home from each vertex (-1: unreachable)."""
        hops = np.full(self.graph.n, -1, dtype=np.int64)
        hops[self.home_v] = 1
        for v in np.argsort(dist, kind="stable"):
            p = self.pred[v]
            if p >= 0 and np.isfinite(dist[v]):
                hops[v] = hops[p] + 1
        return hops

    def _vertices(self, cells: np.ndarray, what: str) -> np.ndarray:
        v = self.graph.vertex_of(cells)
        if (v < 0).any() or (self.hops[v] < 0).any():
            bad = int(np.asarray(cells)[(v < 0) | (self.hops[np.maximum(v, 0)] < 0)][0])
            raise InputError(f"{what}: cell {bad} cannot be reached from home through empty cells")
        return v

    def bounds(self, cells: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per route point: an upper bound on the transit length home and on its waypoints."""
        v = self._vertices(cells, "route")
        length = self.dist[v] + np.hypot(*(points - self.centres[v]).T)
        return length, self.hops[v] + len(self.entry)

    def path_from_home(self, xy: np.ndarray, cell: int) -> np.ndarray:
        """Polyline home -> xy, obstacle-free, pulled taut."""
        v = int(self._vertices(np.array([cell]), "route")[0])
        chain = [v]
        while chain[-1] != self.home_v:
            chain.append(int(self.pred[chain[-1]]))
        pts = np.vstack([self.home, *self.entry, self.centres[chain[::-1]], xy])
        return self._taut(pts)

    def _taut(self, pts: np.ndarray) -> np.ndarray:
        """String pulling: from each kept point, jump to the farthest later point seen in C_free."""
        first = 1 if self.outside else 0  # the entry segment of an outside home stays as it is
        out = [pts[i] for i in range(first + 1)]
        i = first
        while i < len(pts) - 1:
            seen = np.flatnonzero(shapely.covers(self.free, segments(pts[i], pts[i + 1 :])))
            i = i + 1 + (int(seen[-1]) if len(seen) else 0)
            out.append(pts[i])
        pts = np.array(out)
        keep = np.r_[True, np.any(np.diff(pts, axis=0) != 0, axis=1)]
        return pts[keep]

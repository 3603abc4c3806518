"""Shortest obstacle-free paths through a polygonal free space (C_free): a visibility graph.

A shortest path through a polygon with holes bends only at the polygon's reflex corners (the
convex corners of obstacles and the inward corners of the area), so those corners are the graph's
nodes. Each is pushed NODE_OFFSET_M into the free space: a path then never grazes a corner, and
the corners of a finely segmented round obstacle (an obstacle grown by a clearance) can be thinned
to those that survive a SIMPLIFY_M simplification while the chords between the pushed nodes still
clear it. Two nodes are joined if they see each other and the edge is tangent to the boundary at
both ends (no shortest path uses any other edge); scipy's Dijkstra does the rest.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

SIMPLIFY_M = 0.25
NODE_OFFSET_M = 0.5
_EPS = 1e-6  # metres a query segment is shortened by, so that an end on the boundary is allowed
# A query point this close outside the space (a cell corner within the area tolerance, projection
# round-off) is searched from its nearest point of the space.
_SNAP_M = 0.1
_PAIRS_PER_BLOCK = 2_000_000  # node pairs tested at once (memory, not speed)
# Above this many nodes the whole visibility graph costs minutes (its pairs grow as nodes^2:
# 17,095 nodes on the 10 km x 10 km bench scene at 3 m clearance), so each path is searched among
# the nodes of an ellipse round its ends instead (FreePaths._windowed); at or below it, one graph
# and one tree serve all.
WINDOW_NODES = 2000
_WINDOW_SLACK = 0.01  # the first ellipse: paths up to 1 % longer than the straight line


def _cross(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    return d[..., 0] * v[..., 1] - d[..., 1] * v[..., 0]


def _side(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """-1, 0 or 1: the side of direction d that v lies on (0 within a nanoradian: collinear)."""
    sin = _cross(d, v) / np.maximum(np.hypot(*d.T) * np.hypot(*v.T), 1e-300)
    return np.where(np.abs(sin) < 1e-9, 0.0, np.sign(sin))


def _corners(space: Polygon | MultiPolygon) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reflex corners of the space pushed inside it, and their ring neighbours moved with them."""
    nodes, prevs, nexts = [], [], []
    simple = shapely.simplify(space, SIMPLIFY_M)
    for part in getattr(simple, "geoms", [simple]):
        part = orient(part, 1.0)  # the free space on the left of every ring
        for ring in (part.exterior, *part.interiors):
            c = np.asarray(ring.coords)[:-1]
            p, q = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
            din, dout = c - p, q - c
            reflex = _cross(din, dout) < 0
            n1 = np.column_stack([-din[:, 1], din[:, 0]]) / np.hypot(*din.T)[:, None]
            n2 = np.column_stack([-dout[:, 1], dout[:, 0]]) / np.hypot(*dout.T)[:, None]
            bis = n1 + n2
            bis /= np.maximum(np.hypot(*bis.T), 1e-12)[:, None]
            m = c + NODE_OFFSET_M * bis
            # A neighbour that is a node too is taken where it was pushed: the edge between the
            # two is then exactly tangent at both.
            for out, k, far in ((prevs, 1, p), (nexts, -1, q)):
                pushed = np.roll(reflex, k)[:, None]
                out.append(np.where(pushed, np.roll(m, k, axis=0), m + far - c)[reflex])
            nodes.append(m[reflex])
    nodes_a = np.concatenate(nodes) if nodes else np.zeros((0, 2))
    keep = shapely.contains_xy(space, nodes_a[:, 0], nodes_a[:, 1]) if len(nodes_a) else []
    return nodes_a[keep], np.concatenate(prevs)[keep], np.concatenate(nexts)[keep]


class FreePaths:
    """Shortest paths between any two points of one free space, on its visibility graph."""

    def __init__(self, space: Polygon | MultiPolygon) -> None:
        self.space = space
        shapely.prepare(space)
        self.boundary = shapely.boundary(space)
        shapely.prepare(self.boundary)
        self.nodes, self._prev, self._next = _corners(space)

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The visibility graph (rows, columns, lengths; both directions), built on the first
        path not in straight sight: a plan whose ways are all straight never needs it."""
        return self._edges_among(np.arange(len(self.nodes)))

    def _edges_among(
        self, ids: np.ndarray, via: tuple[np.ndarray, np.ndarray] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The visibility graph of the nodes `ids` (indices into `ids`, both directions). With
        `via` = (|a - node|, |node - t|) per node and a length bound L, only the edges p-q that
        a path a .. t of length at most L can use: |a-p| + |p-q| + |q-t| <= L one way round."""
        nodes, prev, nxt = self.nodes[ids], self._prev[ids], self._next[ids]
        n = len(ids)
        rows, cols = [], []
        block = max(1, _PAIRS_PER_BLOCK // max(n, 1))
        for start in range(0, n, block):
            i, j = np.nonzero(np.triu(np.ones((min(block, n - start), n), bool), start + 1))
            i = i + start
            if via is not None:
                (to_a, to_t), bound = via
                detour = np.minimum(to_a[i] + to_t[j], to_a[j] + to_t[i])
                near = detour + np.hypot(*(nodes[i] - nodes[j]).T) <= bound
                i, j = i[near], j[near]
            tangent = np.ones(len(i), bool)
            for k, other in ((i, j), (j, i)):
                dk = nodes[other] - nodes[k]
                before = _side(dk, prev[k] - nodes[k])
                tangent &= before * _side(dk, nxt[k] - nodes[k]) >= 0
            i, j = i[tangent], j[tangent]
            seen = self.clear(nodes[i], nodes[j])
            rows.append(i[seen])
            cols.append(j[seen])
        r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        w = np.hypot(*(nodes[c] - nodes[r]).T)
        return np.r_[r, c], np.r_[c, r], np.r_[w, w]

    def clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each straight segment a[k] -> b[k] stays inside the space (ends may touch its
        boundary; a segment that runs along the boundary counts as blocked)."""
        a, b = np.broadcast_arrays(np.asarray(a, float).reshape(-1, 2), np.asarray(b, float))
        d = b - a
        length = np.hypot(*d.T)
        u = d / np.maximum(length, _EPS)[:, None]
        long = length > 2 * _EPS
        lines = shapely.linestrings(np.stack([a + u * _EPS, b - u * _EPS], axis=1)[long])
        ok = shapely.dwithin(self.space, shapely.points(a), _EPS)
        mid = (a[long] + b[long]) / 2
        ok[long] &= ~shapely.intersects(self.boundary, lines)
        ok[long] &= shapely.contains_xy(self.space, mid[:, 0], mid[:, 1])
        return ok

    def paths(self, a: np.ndarray, targets: np.ndarray) -> list[np.ndarray | None]:
        """The shortest path from a to each target (a polyline a .. target), None if none. The
        visibility graph is searched only if some target is not in straight sight of a."""
        given_a = np.asarray(a, float)
        given = np.asarray(targets, float).reshape(-1, 2)
        a, targets = self._snap(given_a[None, :])[0], self._snap(given)
        direct = self.clear(a, targets)
        windowed = len(self.nodes) > WINDOW_NODES
        tree = self._tree(a) if not direct.all() and not windowed else None
        out: list[np.ndarray | None] = []
        for t, straight in zip(targets, direct):
            if straight:
                out.append(np.array([given_a, t]))
            elif windowed:
                out.append(self._windowed(given_a, a, t))
            else:
                out.append(self._via_nodes(given_a, t, tree))
        for w, t in zip(out, given):
            if w is not None:
                w[-1] = t
        return out

    def _tree(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dijkstra from a over the visibility graph (a is node n): distances, predecessors."""
        return self._tree_over(a, self.nodes, self.edges)

    def _tree_over(
        self, a: np.ndarray, nodes: np.ndarray, edges: tuple[np.ndarray, np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Dijkstra from a over the visibility graph `edges` of `nodes` (a is node n)."""
        from scipy import sparse  # here, not at import: scipy costs start-up (bench/startup.py)
        from scipy.sparse import csgraph

        n = len(nodes)
        sees = np.flatnonzero(self.clear(a, nodes)) if n else np.zeros(0, np.int64)
        r, c, w = edges
        lengths = np.hypot(*(nodes[sees] - a).T)
        graph = sparse.csr_matrix(
            (
                np.r_[w, lengths, lengths],
                (np.r_[r, sees, np.full(len(sees), n)], np.r_[c, np.full(len(sees), n), sees]),
            ),
            shape=(n + 1, n + 1),
        )
        return csgraph.dijkstra(graph, indices=n, return_predecessors=True)

    def _via_nodes(
        self,
        given_a: np.ndarray,
        t: np.ndarray,
        tree: tuple[np.ndarray, np.ndarray],
        nodes: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """The shortest path given_a .. t through `nodes` (default: all) of `tree`, None if none."""
        dist, pred = tree
        nodes = self.nodes if nodes is None else nodes
        n = len(nodes)
        seen = np.flatnonzero(self.clear(t, nodes)) if n else np.zeros(0, np.int64)
        cost = dist[seen] + np.hypot(*(nodes[seen] - t).T)
        if not len(seen) or not np.isfinite(cost.min()):
            return None
        chain = [int(seen[np.argmin(cost)])]
        while chain[-1] != n:
            chain.append(int(pred[chain[-1]]))
        return np.vstack([given_a, nodes[chain[-2::-1]], t])

    def _windowed(self, given_a: np.ndarray, a: np.ndarray, t: np.ndarray) -> np.ndarray | None:
        """The shortest path a .. t searched among the nodes of the ellipse {p: |a-p| + |p-t| <=
        L} and the edges p-q with |a-p| + |p-q| + |q-t| <= L, certified: a path that bends at a
        node or flies an edge left out is longer than L, so a path found no longer than L is the
        shortest of all. Else L becomes the found path's length (whose edges are then all in:
        the next search certifies), or doubles while none is found, until nothing is left out."""
        to_a, to_t = np.hypot(*(self.nodes - a).T), np.hypot(*(self.nodes - t).T)
        far = to_a + to_t
        # no pair is left out above this: every node and every edge between them is open
        everything = float(to_a.max() + to_t.max() + np.hypot(*np.ptp(self.nodes, axis=0)))
        bound = float(np.hypot(*(t - a))) * (1.0 + _WINDOW_SLACK)
        while True:
            ids = np.flatnonzero(far <= bound)
            nodes = self.nodes[ids]
            edges = self._edges_among(ids, ((to_a[ids], to_t[ids]), bound))
            way = self._via_nodes(given_a, t, self._tree_over(a, nodes, edges), nodes)
            flown = length(np.vstack([a, way[1:]])) if way is not None else 0.0  # from a itself
            if way is not None and flown <= bound:
                return way
            if way is None and bound >= everything:
                return None
            # a path found: its own length admits all its edges, so the next window certifies
            bound = flown if way is not None else 2.0 * bound

    def _snap(self, pts: np.ndarray) -> np.ndarray:
        """Points just outside the space moved onto it (within _SNAP_M); the rest as they are."""
        pts = pts.copy()
        geoms = shapely.points(pts)
        near = np.flatnonzero(
            ~shapely.covers(self.space, geoms) & shapely.dwithin(self.space, geoms, _SNAP_M)
        )
        for k in near:
            pts[k] = shapely.shortest_line(self.space, geoms[k]).coords[0]
        return pts

    def path(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The shortest path a .. b through the space, None if the space does not connect them."""
        return self.paths(a, np.asarray(b, float)[None, :])[0]


_CACHE: dict[bytes, FreePaths] = {}


def free_paths(space: Polygon | MultiPolygon) -> FreePaths:
    """The visibility graph of `space`, built once: planning and the transits of one mission ask
    for the same C_free (and an outside home's wider space), so the last two are kept."""
    key = shapely.to_wkb(space)
    if key not in _CACHE:
        if len(_CACHE) >= 2:
            del _CACHE[next(iter(_CACHE))]
        _CACHE[key] = FreePaths(space)
    return _CACHE[key]


def length(path: np.ndarray) -> float:
    """Length of a polyline in metres."""
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0

"""Plan for localization by placement: the virtual beacon points first, then the tour through them.

Why: a covering trajectory broadcasts everywhere, while a node only needs 3 non-collinear beacons
within radio range R (at flight altitude h: within rho = sqrt(R^2 - h^2) horizontally). So the
points are chosen first and toured after, as the paper's refs [18] (K-coverage: virtual beacons,
then the shortest touring path) and [14] (the beacons an area needs, then a TSP) do. The points
are a set multi-cover of candidates on a triangular lattice over C_free (the clearance applied):
greedily the candidate that serves most targets still short of 3 beacons (the useful nodes, or
samples of the free area without nodes); where the points a target hears are collinear, a point
off their line is added. The beacon then flies the shortest closed tour
from home through the points (fast-tsp on the shortest obstacle-free distances of C_free's
visibility graph, planning.freepaths), broadcasting only at them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from geo.errors import InputError
from planning.freepaths import FreePaths, free_paths
from planning.graph import ConnectivityGraph
from planning.localize import LocalizeSettings, area_sample, estimate
from planning.tsp import tour as search
from planning.workspace import Workspace

# Candidate lattice spacing as a fraction of the horizontal radius rho: finer lets the greedy
# choice put points where they serve most, at more candidates to weigh.
LATTICE_FRACTION = 0.25
# A point is taken to reach only this much inside rho, so that lat/lon rounding and the frame's
# projection cannot put a target just beyond R.
RANGE_MARGIN_M = 0.5
# A point added to break a collinear set lies at least this many times min_spread off its line.
OFF_LINE_FACTOR = 3.0
REPAIR_ROUNDS = 10
_TSP_UNITS = 60000  # largest integer distance handed to fast-tsp (it takes uint16)


@dataclass(frozen=True)
class Placement:
    """The chosen virtual beacons in flying order, and the tour that visits them."""

    points: np.ndarray  # (k, 2) local metres, in tour order
    path: np.ndarray  # (M, 2) first point .. last point, obstacle-free in C_free
    beacon: np.ndarray  # (M,) bool: path[i] is a chosen point
    subject: str  # "nodes" or "covered area"
    targets: int  # useful nodes (or free-area samples) to serve
    served: int  # of them hearing 3 non-collinear chosen points (sharp range R, as chosen)
    candidates: int
    lattice_m: float
    radius_m: float  # rho, the horizontal reach of a point

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.path, axis=0).T).sum())

    def to_json(self) -> dict[str, Any]:
        return {
            "points": len(self.points),
            "subject": self.subject,
            "targets": self.targets,
            "served": self.served,
            "candidates": self.candidates,
            "lattice_m": self.lattice_m,
            "radius_m": self.radius_m,
            "tour_length_m": self.length_m,
        }


def horizontal_radius(settings: LocalizeSettings, altitude: float) -> float:
    """rho: how far on the ground a beacon at `altitude` is heard (3-D range R)."""
    if altitude >= settings.range_m:
        raise InputError(
            f"flight.altitude {altitude:g}: at or above localization.range_m "
            f"{settings.range_m:g}, so no node on the ground hears a beacon"
        )
    return math.sqrt(settings.range_m**2 - altitude**2)


def lattice(free: shapely.Geometry, spacing: float) -> np.ndarray:
    """A triangular lattice of points inside `free`: rows `spacing` * sqrt(3) / 2 apart, every
    other row shifted by half a spacing."""
    x0, y0, x1, y1 = free.bounds
    ys = np.arange(y0 + spacing / 4, y1, spacing * math.sqrt(3) / 2)
    xs = np.arange(x0 + spacing / 4, x1, spacing)
    gx = xs[None, :] + (np.arange(len(ys)) % 2)[:, None] * spacing / 2
    gy = np.broadcast_to(ys[:, None], gx.shape)
    gx, gy = gx.ravel(), gy.ravel()
    inside = shapely.contains_xy(free, gx, gy)
    return np.column_stack([gx[inside], gy[inside]])


def targets(ws: Workspace, settings: LocalizeSettings) -> tuple[np.ndarray, str]:
    """What must localize, as planning.localize.localize counts it: the useful nodes, else
    samples of the free area."""
    if len(ws.nodes):
        useful = shapely.covers(ws.scene_free, shapely.points(ws.nodes))
        return ws.nodes[useful], "nodes"
    return area_sample(ws, settings.sample_spacing_m, settings.range_m)[0], "covered area"


def _reach(points: np.ndarray, candidates: np.ndarray, radius: float) -> Any:
    """(T, C) sparse 0/1 matrix: target t is within `radius` of candidate c."""
    from scipy import sparse
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).sparse_distance_matrix(
        cKDTree(candidates), radius, output_type="ndarray"
    )
    ones = np.ones(len(pairs), dtype=np.float64)
    return sparse.csr_matrix((ones, (pairs["i"], pairs["j"])), shape=(len(points), len(candidates)))


def _greedy(reach: Any, need: np.ndarray, chosen: np.ndarray) -> None:
    """Set multi-cover: add (to `chosen`, in place) the candidate that serves most targets with
    need > 0 until no candidate serves any; each choice lowers its targets' need by one."""
    csc = reach.tocsc()
    while True:
        gain = csc.T @ (need > 0).astype(np.float64)
        gain[chosen] = 0.0
        best = int(np.argmax(gain))
        if gain[best] <= 0:
            return
        chosen[best] = True
        hit = csc.indices[csc.indptr[best] : csc.indptr[best + 1]]
        need[hit] = np.maximum(need[hit] - 1, 0)


def _off_line(
    pts: np.ndarray, candidates: np.ndarray, chosen: np.ndarray, reach: Any, min_spread: float
) -> Any:
    """The reach matrix of the targets in `pts` restricted to the candidates that lie off the line
    of the chosen points each hears (their principal axis through their centroid)."""
    rows, cols = reach.nonzero()
    heard = chosen[cols]
    n = reach.shape[0]
    count = np.bincount(rows[heard], minlength=n)
    at = candidates[cols[heard]]
    cx = np.bincount(rows[heard], at[:, 0], n) / np.maximum(count, 1)
    cy = np.bincount(rows[heard], at[:, 1], n) / np.maximum(count, 1)
    dx, dy = at[:, 0] - cx[rows[heard]], at[:, 1] - cy[rows[heard]]
    sxx = np.bincount(rows[heard], dx * dx, n)
    sxy = np.bincount(rows[heard], dx * dy, n)
    syy = np.bincount(rows[heard], dy * dy, n)
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # the principal axis of each target's points
    ux, uy = np.cos(angle), np.sin(angle)
    ox, oy = candidates[cols, 0] - cx[rows], candidates[cols, 1] - cy[rows]
    off = np.abs(ux[rows] * oy - uy[rows] * ox) >= OFF_LINE_FACTOR * max(min_spread, 1e-9)
    keep = off & ~chosen[cols]
    from scipy import sparse

    return sparse.csr_matrix(
        (np.ones(int(keep.sum())), (rows[keep], cols[keep])), shape=reach.shape
    )


def choose_points(
    pts: np.ndarray,
    candidates: np.ndarray,
    settings: LocalizeSettings,
    altitude: float,
    radius: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The chosen candidates (bool mask) and which targets they serve (localizable by
    planning.localize.estimate with a sharp range), greedily: 3-cover, then repairs of the
    targets whose heard points are collinear."""
    sharp = LocalizeSettings(range_m=settings.range_m, min_spread_m=settings.min_spread_m)
    reach = _reach(pts, candidates, radius - RANGE_MARGIN_M)
    reachable = np.asarray(reach.sum(axis=1)).ravel().astype(np.int64)
    chosen = np.zeros(len(candidates), dtype=bool)
    _greedy(reach, np.minimum(reachable, 3), chosen)

    def served() -> np.ndarray:
        beacons = np.column_stack([candidates[chosen], np.full(int(chosen.sum()), altitude)])
        return estimate(pts, beacons, sharp).localizable

    ok = served()
    for _ in range(REPAIR_ROUNDS):
        fail = np.flatnonzero(~ok & (reachable >= 3))  # fewer candidates: never servable
        if not len(fail):
            break
        sub = _off_line(pts[fail], candidates, chosen, reach[fail], settings.min_spread_m)
        before = int(chosen.sum())
        _greedy(sub, np.ones(len(fail), dtype=np.int64), chosen)
        if int(chosen.sum()) == before:
            break
        ok = served()
    return chosen, ok


def _distances(paths: FreePaths, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shortest obstacle-free distances between all `points` through the visibility graph
    (points joined to every node and point they see), its predecessors and the graph's
    vertices (the nodes, then the points)."""
    from scipy import sparse
    from scipy.sparse import csgraph

    nodes, n, k = paths.nodes, len(paths.nodes), len(points)
    r, c, w = paths.edges
    pi, ni = (a.ravel() for a in np.meshgrid(np.arange(k), np.arange(n), indexing="ij"))
    seen = paths.clear(points[pi], nodes[ni]) if n else np.zeros(0, bool)
    a, b = np.triu_indices(k, 1)
    direct = paths.clear(points[a], points[b])
    rows = np.r_[r, pi[seen] + n, a[direct] + n]
    cols = np.r_[c, ni[seen], b[direct] + n]
    vertices = np.vstack([nodes, points])
    weights = np.hypot(*(vertices[rows] - vertices[cols]).T)
    graph = sparse.csr_matrix((weights, (rows, cols)), shape=(n + k, n + k))
    dist, pred = csgraph.dijkstra(
        graph, directed=False, indices=np.arange(n, n + k), return_predecessors=True
    )
    return dist[:, n:], pred, vertices


def tour(
    ws: Workspace, points: np.ndarray, home: tuple[float, float], seconds: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed tour home -> every point -> home, shortest by fast-tsp on the obstacle-free
    distances: the points in flying order, the polyline from the first to the last, and which
    of its vertices are points. Points C_free does not connect to home are refused."""
    paths = free_paths(ws.free)
    here = np.asarray(home, dtype=float)
    if not shapely.covers(ws.free, shapely.points(here)):  # the transits fly the way in
        here = np.asarray(shapely.shortest_line(ws.free, shapely.points(here)).coords[0])
    cities = np.vstack([here[None, :], points])
    dist, pred, vertices = _distances(paths, cities)
    if not np.isfinite(dist[0]).all():
        far = int((~np.isfinite(dist[0])).sum())
        raise InputError(f"{ws.source}: {far} chosen beacon points cannot be reached from home")
    scale = _TSP_UNITS / max(float(dist.max()), 1.0)
    matrix = np.rint(dist * scale).astype(np.uint16)
    order = search(matrix, seconds, converge=False) if len(cities) > 3 else list(range(len(cities)))
    k = order.index(0)
    order = np.array(order[k + 1 :] + order[:k], dtype=np.int64)  # after home, before home
    n = len(paths.nodes)

    def way(a: int, b: int) -> list[int]:
        out = [b + n]
        while out[-1] != a + n:
            out.append(int(pred[a, out[-1]]))
        return out[::-1]

    chain = [int(order[0]) + n]
    for a, b in zip(order[:-1], order[1:]):
        chain += way(int(a), int(b))[1:]
    chain_a = np.array(chain)
    return cities[order], vertices[chain_a], chain_a >= n


def place(
    ws: Workspace,
    settings: LocalizeSettings,
    altitude: float,
    home: tuple[float, float],
    fraction: float = LATTICE_FRACTION,
) -> Placement:
    """Choose the virtual beacon points for `ws` and the tour through them."""
    radius = horizontal_radius(settings, altitude)
    spacing = fraction * radius
    candidates = lattice(_home_part(ws.free, home), spacing)
    pts, subject = targets(ws, settings)
    if not len(candidates) or not len(pts):
        raise InputError(f"{ws.source}: no free space to place virtual beacons in, or no target")
    chosen, ok = choose_points(pts, candidates, settings, altitude, radius)
    if not chosen.any():
        raise InputError(f"{ws.source}: no target lies within {radius:.1f} m of the free space")
    points, path, beacon = tour(ws, candidates[chosen], home)
    return Placement(
        points=points,
        path=path,
        beacon=beacon,
        subject=subject,
        targets=len(pts),
        served=int(ok.sum()),
        candidates=len(candidates),
        lattice_m=spacing,
        radius_m=radius,
    )


def _home_part(free: shapely.Geometry, home: tuple[float, float]) -> shapely.Geometry:
    """The part of C_free home flies in (the nearest to a home outside it): only points there
    can be toured without crossing an obstacle."""
    parts = shapely.get_parts(free)
    return parts[int(np.argmin(shapely.distance(parts, shapely.points(home))))]


def serving_cells(graph: ConnectivityGraph, points: np.ndarray) -> np.ndarray:
    """The cell each point is flown from for the transits (planning.transits reaches a point from
    its cell's centre): its own cell when empty, else the empty cell of the nearest centre."""
    from scipy.spatial import cKDTree

    own = graph.grid.cell_of(points)
    nearest = graph.cells[cKDTree(graph.centres()).query(points)[1]]
    return np.where(graph.vertex_of(own) >= 0, own, nearest)

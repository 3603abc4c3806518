"""Coverage by long transects: lanes r apart across the whole of C_free, each flown whole.

Why: SCAN inside each cell costs l^2/r + (l - r) per cell, 9-25 % above the sweep limit
area(C_free) / r (planning.coverage) before any transit, and the cells leave the free space of
mixed cells uncovered. Lanes r apart across all of C_free (after the clearance), the first r/2
inside its edge (planning.patterns.lanes.offsets), clipped to C_free less a turn margin, give
lane segments whose total is about the sweep limit; what remains is to fly them in an order that
keeps the joints short. The segments' ends and home are the cities of one closed tour (fast-tsp)
in which each segment's two ends are joined at no cost and every other pair costs a constant
more than its (estimated) C_free distance, so the tour flies each segment whole; ends are joined
straight where C_free holds the straight leg, else by the shortest path through C_free
(planning.freepaths), so the route keeps the clearance everywhere. The lanes run along the angle that gives the
shortest route among a few (along x, along y, along the sides of C_free's minimum rotated
rectangle).

In the paper's vocabulary: every empty cell a broadcast leg passes is covered (the spans say
by which leg), each point serves the empty cell it lies in (else the nearest one in its part of
C_free), so the mission stage builds sorties and ways home from it unchanged. Parts of C_free
other than the one holding home cannot be reached without leaving C_free and are left out.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon

from geo.errors import InputError
from planning.components import Pocket, select, subgraph
from planning.coverage import sweep_limit
from planning.freepaths import FreePaths, free_paths
from planning.graph import ConnectivityGraph
from planning.patterns.lanes import offsets
from planning.trajectory import Trajectory
from planning.transits import default_home, entry, segments_between
from planning.tsp import tour as search
from planning.workspace import Workspace

# Lanes end this far inside C_free. Why: a multicopter passes a waypoint on an arc that starts one
# acceptance radius before it (ArduPilot's WPNAV_RADIUS default, 2 m; mission/fly/vehicle.py), and
# on the sharp turn at a lane end beside a slanted edge the kinematic vehicle swings out by about
# that much: a lane ending on the clearance itself would be flown up to 2 m inside it.
TURN_MARGIN_M = 2.0
# Lane ends are pulled this far along the lane inside the margin: an end computed on its boundary
# may lie a rounding error outside it.
LANE_INSET_M = 1e-3
SHORTEST_LANE_M = 1e-2  # shorter clipped pieces are tips, covered from around them
TSP_SECONDS = 1.0  # fast-tsp's budget per lane angle (it stops earlier once converged)
_UNITS = 65535  # fast-tsp's largest distance
NEAREST = 12  # lane ends tested for a straight joint to each (_Distances)
DETOUR = 2.0  # how much longer than straight a joint around an obstacle is guessed to be


@dataclass(frozen=True)
class Route:
    """A closed route from home over every lane segment: the points after home in flying order,
    which legs broadcast, and the lane angle in degrees."""

    points: np.ndarray  # (N, 2)
    broadcast: np.ndarray  # (N - 1,)
    angle: float
    segments: int
    lanes_m: float

    @property
    def length(self) -> float:
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum())


def _rotate(xy: np.ndarray, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    return np.asarray(xy, float) @ np.array([[c, s], [-s, c]])


def lane_segments(space: Polygon, r: float, angle: float) -> np.ndarray:
    """(S, 2, 2) ends of the lanes at `angle` degrees: lanes r apart, the first and last r/2
    inside the space's extent across them (lanes.offsets closes the gap), clipped to the space
    shrunk by TURN_MARGIN_M."""
    turned = affinity.rotate(space, -angle, origin=(0.0, 0.0))
    x0, y0, x1, y1 = turned.bounds
    ys = np.array(offsets(y0, y1, r, y0))
    turned = shapely.buffer(turned, -TURN_MARGIN_M)
    lines = shapely.linestrings(
        np.stack([np.column_stack([np.full_like(ys, x0 - 1), ys]),
                  np.column_stack([np.full_like(ys, x1 + 1), ys])], axis=1)
    )  # fmt: skip
    parts = shapely.get_parts(shapely.intersection(lines, turned))
    parts = parts[(shapely.get_type_id(parts) == 1) & (shapely.length(parts) >= SHORTEST_LANE_M)]
    b = shapely.bounds(parts).reshape(-1, 4)
    y = (b[:, 1] + b[:, 3]) / 2
    ends = np.stack([np.column_stack([b[:, 0] + LANE_INSET_M, y]),
                     np.column_stack([b[:, 2] - LANE_INSET_M, y])], axis=1)  # fmt: skip
    return _rotate(ends.reshape(-1, 2), angle).reshape(-1, 2, 2)


class _Distances:
    """C_free distances between points (lane ends, home) for ordering them, and the paths the
    chosen joints fly. Each point's NEAREST nearest points are tested for a straight leg inside
    C_free; a pair without one costs DETOUR times its distance (a guess that keeps the tour off
    it), and a joint the tour takes anyway is flown on the shortest C_free path (FreePaths.path),
    so a leg never leaves C_free whatever the guess."""

    def __init__(self, space: Polygon, paths: FreePaths, pts: np.ndarray) -> None:
        from scipy.spatial import cKDTree  # here, not at import: start-up (bench/startup.py)

        self.pts, self.paths = pts, paths
        n = len(pts)
        near = cKDTree(pts).query(pts, k=min(n, NEAREST + 1))[1].reshape(n, -1)
        pairs = np.sort(np.column_stack([np.repeat(np.arange(n), near.shape[1]), near.ravel()]), 1)
        i, j = np.unique(pairs[pairs[:, 0] != pairs[:, 1]], axis=0).reshape(-1, 2).T
        a, b = pts[i], pts[j]
        # covered: a joint along the boundary; clear: an end a rounding error off it
        ok = shapely.covers(space, segments_between(a, b)) | paths.clear(a, b)
        self.straight = np.zeros((n, n), bool)
        self.straight[i[ok], j[ok]] = True
        self.straight |= self.straight.T
        euclid = np.hypot(*(pts[:, None, :] - pts[None, :, :]).T).T
        self.dist = np.where(self.straight, euclid, DETOUR * euclid)

    def path(self, i: int, j: int) -> np.ndarray:
        """The points strictly between point i and point j on the joint flown between them."""
        if self.straight[i, j]:
            return np.zeros((0, 2))
        way = self.paths.path(self.pts[i], self.pts[j])
        if way is None:
            raise ValueError("C_free does not connect two lane ends of one part")
        return way[1:-1]


def _tour(dist: np.ndarray, pairs: int, seconds: float) -> np.ndarray:
    """A closed tour over the cities (2 per segment, then home) that flies each segment whole:
    the two ends of a segment cost 0, every other pair a constant more than its distance."""
    n = len(dist)
    scale = (_UNITS / 3) / max(float(dist.max()), 1.0)
    cities = np.rint(dist * scale) + _UNITS // 3
    ends = np.arange(pairs)
    cities[2 * ends, 2 * ends + 1] = cities[2 * ends + 1, 2 * ends] = 0
    np.fill_diagonal(cities, 0)
    cities = np.minimum(cities, _UNITS).astype(np.int64)
    tour = np.asarray(search(cities, seconds) if n > 3 else np.arange(n))
    at = int(np.flatnonzero(tour == n - 1)[0])
    order = np.roll(tour, -at)[1:]  # home first, then dropped
    if np.any(order[0::2] // 2 != order[1::2] // 2):
        raise ValueError("the tour split a lane segment")  # the constant was too small
    return order


def route(ws: Workspace, space: Polygon, home: np.ndarray, r: float, angle: float) -> Route:
    """The closed route from home over the lanes at `angle`, every leg inside `space`."""
    seg = lane_segments(space, r, angle)
    if not len(seg):
        raise InputError(f"{ws.source}: no lane of {r:g} m fits the free space")
    pts = np.vstack([seg.reshape(-1, 2), home[None, :]])
    d = _Distances(space, free_paths(ws.free), pts)
    order = _tour(d.dist, len(seg), TSP_SECONDS)
    pieces, flags = [pts[order[:1]]], []
    for k in range(1, len(order)):
        a, b = int(order[k - 1]), int(order[k])
        lane = k % 2 == 1
        inner = np.zeros((0, 2)) if lane else d.path(a, b)
        pieces += [inner, pts[[b]]]
        flags += [lane or bool(d.straight[a, b])] * (len(inner) + 1)
    lanes_m = float(np.hypot(*(seg[:, 1] - seg[:, 0]).T).sum())
    return Route(np.vstack(pieces), np.array(flags, bool), angle, len(seg), lanes_m)


def candidate_angles(space: Polygon) -> list[float]:
    """Along x, along y and along the sides of the minimum rotated rectangle (degrees, [0, 180))."""
    box = np.asarray(shapely.minimum_rotated_rectangle(space).exterior.coords)
    sides = np.degrees(np.arctan2(*(box[1:3] - box[0:2])[:, ::-1].T)) % 180.0
    out: list[float] = []
    for a in [0.0, 90.0, *np.round(sides, 6).tolist()]:
        if all(abs(a - b) > 1e-6 for b in out):
            out.append(float(a))
    return out


def _part_of(ws: Workspace, home: np.ndarray) -> Polygon:
    """The part of C_free that holds (or, outside it, is nearest to) a point."""
    parts = shapely.get_parts(ws.free)
    part = parts[int(np.argmin(shapely.distance(parts, Point(home))))]
    shapely.prepare(part)
    return part


def best_route(ws: Workspace, space: Polygon, home: np.ndarray, r: float) -> Route:
    """The shortest route, home to home, among the candidate angles."""
    near = np.asarray(shapely.shortest_line(space, Point(home)).coords[0])
    routes = [route(ws, space, near, r, a) for a in candidate_angles(space)]
    return min(routes, key=lambda t: t.length + _gap(home, t.points[0]) + _gap(t.points[-1], home))


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.hypot(*(np.asarray(b) - np.asarray(a))))


def served_cells(graph: ConnectivityGraph, space: Polygon, points: np.ndarray) -> np.ndarray:
    """(N,) the empty cell each point serves: its own, else the one nearest to it whose centre
    lies in the same part of C_free (that cell's way home reaches it through C_free)."""
    v = graph.vertex_of(graph.grid.cell_of(points))
    centres = graph.centres()
    mine = np.flatnonzero(shapely.contains_xy(space, centres[:, 0], centres[:, 1]))
    pool = mine if len(mine) else np.arange(graph.n)
    lost = np.flatnonzero(v < 0)
    if len(lost):
        gap = np.hypot(*(points[lost, None] - centres[None, pool]).transpose(2, 0, 1))
        v[lost] = pool[np.argmin(gap, axis=1)]
    return graph.cells[v]


def spans(graph: ConnectivityGraph, points: np.ndarray, broadcast: np.ndarray) -> np.ndarray:
    """(K, 3) each empty cell a broadcast leg passes, in the order first passed: (cell id, the
    leg's first point, its last)."""
    legs = np.flatnonzero(broadcast)
    boxes = graph.grid.boxes(graph.cells)
    hit_leg, hit_v = shapely.STRtree(boxes).query(
        segments_between(points[legs], points[legs + 1]), predicate="intersects"
    )
    order = np.lexsort((hit_v, hit_leg))
    vs, first = np.unique(hit_v[order], return_index=True)
    leg = legs[hit_leg[order][first]]
    seq = np.argsort(leg, kind="stable")
    return np.column_stack([graph.cells[vs[seq]], leg[seq], leg[seq] + 1]).astype(np.int64)


def plan_transects(
    ws: Workspace, graph: ConnectivityGraph, r: float
) -> tuple[ConnectivityGraph, Trajectory, np.ndarray, dict[str, Any], list[Pocket]]:
    """The transect route as a complete trajectory (its first lane end to its last; the mission
    adds the ways from and to home) on the planned graph (the components of G that C_free
    reaches from home's entry cell; the others are pockets, as the cells mode lists them), the
    empty cells in the order it covers them (vertices of the planned graph), its report
    section and the pockets."""
    t0 = time.perf_counter()
    home = np.asarray(ws.home or default_home(ws), dtype=float)
    v = entry(ws, graph, home)[0]
    start = graph.centres()[v]
    keep, pockets = select(graph, free_paths(ws.free), v, 0.0)
    planned = subgraph(graph, np.sort(np.concatenate(keep)))
    space = _part_of(ws, start)
    try:
        best = best_route(ws, space, home, r)
    except ValueError as exc:
        raise InputError(f"{ws.source}: transects: {exc}") from None
    pts = best.points
    covered = spans(planned, pts, best.broadcast)
    trajectory = Trajectory(pts, best.broadcast, served_cells(planned, space, pts), covered)
    legs = trajectory.leg_lengths
    limit = sweep_limit(ws, r)
    report = {
        "angle_deg": best.angle,
        "segments": best.segments,
        "lanes_m": best.lanes_m,
        "sweep_limit_m": limit,
        "length_over_sweep_limit": float(legs.sum()) / limit,  # without the ways from home
        "free_part_m2": float(space.area),
        "free_left_out_m2": float(ws.free.area - space.area),
        "covered_empty_cells": len(covered),
        "seconds": time.perf_counter() - t0,
    }
    walk = planned.vertex_of(covered[:, 0])
    return planned, trajectory, walk, report, pockets

"""The clearance a path keeps, as written and as a multicopter flies it.

Measured against the scene's own obstacles and area (not the grown ones the planner used), so
the figures are what a pilot would measure on the map. A multicopter passes a waypoint without
hold time on an arc that cuts the corner on the inside (see mission/fly/vehicle.py); the arc lies
in the triangle of the corner and the two points `radius` metres back and ahead on its legs, so a
turn whose triangle leaves C_free is one the flown path would cut into the clearance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from planning.workspace import Workspace

_OUTSIDE_STEP_M = 0.1  # sampling of the parts of a leg outside the area, for their depth


def legs(points: np.ndarray) -> np.ndarray:
    """The straight legs of a polyline as shapely segments (zero-length legs as they are)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return (
        shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
        if len(pts) > 1
        else shapely.points(pts)
    )


def leg_clearances(points: np.ndarray, ws: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """Per leg: distance to the nearest obstacle (inf without obstacles) and to the area
    boundary, negative by the depth the leg reaches outside the area."""
    segs = legs(points)
    if len(ws.obstacles):
        to_obstacles = shapely.distance(segs, ws.obstacle_union_original)
    else:
        to_obstacles = np.full(len(segs), np.inf)
    to_fence = shapely.distance(segs, shapely.boundary(ws.area))
    out = np.flatnonzero(~shapely.covers(ws.area, segs))
    for i in out:  # rare (a home outside the area): how far out the leg goes
        outside = shapely.segmentize(shapely.difference(segs[i], ws.area), _OUTSIDE_STEP_M)
        depth = shapely.distance(shapely.points(shapely.get_coordinates(outside)), ws.area)
        to_fence[i] = -float(np.max(depth, initial=0.0))
    return to_obstacles, to_fence


@dataclass(frozen=True)
class Clearance:
    """The clearance asked for and the smallest one the paths' legs achieve (None: nothing
    to measure against)."""

    required_m: float
    min_to_obstacles_m: float | None
    min_to_fence_m: float | None


def clearance_report(paths: Sequence[np.ndarray], ws: Workspace) -> Clearance:
    """The clearance asked for and the smallest one achieved by the given paths' legs."""
    pts = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths if len(p)]
    obstacles, fence = zip(*(leg_clearances(p, ws) for p in pts)) if pts else ((), ())
    low_obstacles = float(np.min(np.concatenate(obstacles), initial=np.inf))
    return Clearance(
        ws.clearance,
        low_obstacles if np.isfinite(low_obstacles) else None,
        float(np.min(np.concatenate(fence))) if pts else None,
    )


def turn_regions(points: np.ndarray, radius: float) -> np.ndarray:
    """Per inner vertex: the triangle (back on the leg in, corner, ahead on the leg out) that a
    turn rounded `radius` metres before and after the corner (at most half of either leg)
    stays in; straight on, the piece of the path itself."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 3:
        return np.empty(0, dtype=object)
    d = np.diff(pts, axis=0)
    length = np.hypot(*d.T)
    unit = d / np.maximum(length, 1e-12)[:, None]
    a = np.minimum(radius, 0.5 * np.minimum(length[:-1], length[1:]))[:, None]
    corner = pts[1:-1]
    ring = np.stack([corner - a * unit[:-1], corner, corner + a * unit[1:]], axis=1)
    u, w = ring[:, 1] - ring[:, 0], ring[:, 2] - ring[:, 0]
    twice_area = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    flat = twice_area <= 1e-12 * np.maximum(a[:, 0], 1.0) ** 2
    regions = np.empty(len(ring), dtype=object)
    regions[~flat] = shapely.polygons(ring[~flat])
    regions[flat] = shapely.linestrings(ring[flat])
    return regions


def cut_turns(points: np.ndarray, free: shapely.Geometry, radius: float) -> np.ndarray:
    """(N,) bool: the vertex's rounded turn would leave `free` (never the two ends)."""
    flags = np.zeros(len(points), dtype=bool)
    regions = turn_regions(points, radius)
    if len(regions):
        flags[1:-1] = ~shapely.covers(free, regions)
    return flags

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
# Legs this near an obstacle are measured one by one (a clearance is a few metres); if none is,
# the least distance is the nearest obstacle's of all legs.
_NEAR_M = 50.0


def legs(points: np.ndarray) -> np.ndarray:
    """The straight legs of a polyline as shapely segments (zero-length legs as they are)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return (
        shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
        if len(pts) > 1
        else shapely.points(pts)
    )


def leg_clearances(segs: np.ndarray, ws: Workspace) -> tuple[float, float]:
    """Of the legs (shapely segments): the least distance to an obstacle (inf without obstacles)
    and to the area boundary, negative by the depth a leg reaches outside the area. Obstacles
    through a spatial index: only the legs within _NEAR_M of one are measured, unless none is."""
    low = np.inf
    if len(ws.obstacles) and len(segs):
        tree = shapely.STRtree(ws.obstacles)
        leg, obstacle = tree.query(segs, "dwithin", distance=_NEAR_M)
        if len(leg):
            low = float(shapely.distance(segs[leg], ws.obstacles[obstacle]).min())
        else:
            low = float(tree.query_nearest(segs, return_distance=True)[1].min())
    to_fence = shapely.distance(segs, shapely.boundary(ws.area))
    out = np.flatnonzero(~shapely.covers(ws.area, segs))
    for i in out:  # rare (a home outside the area): how far out the leg goes
        outside = shapely.segmentize(shapely.difference(segs[i], ws.area), _OUTSIDE_STEP_M)
        depth = shapely.distance(shapely.points(shapely.get_coordinates(outside)), ws.area)
        to_fence[i] = -float(np.max(depth, initial=0.0))
    return low, float(np.min(to_fence, initial=np.inf))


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
    if not pts:
        return Clearance(ws.clearance, None, None)
    obstacles, fence = leg_clearances(np.concatenate([legs(p) for p in pts]), ws)
    return Clearance(ws.clearance, obstacles if np.isfinite(obstacles) else None, fence)


def corner_regions(
    before: np.ndarray, corner: np.ndarray, after: np.ndarray, radius: float
) -> np.ndarray:
    """Per corner (`corner` between `before` and `after`, (k, 2) each): the triangle (back on the
    leg in, corner, ahead on the leg out) that a turn rounded `radius` metres before and after
    the corner (at most half of either leg) stays in; straight on, the piece of the path."""
    d_in, d_out = corner - before, after - corner
    len_in, len_out = np.hypot(*d_in.T), np.hypot(*d_out.T)
    u_in = d_in / np.maximum(len_in, 1e-12)[:, None]
    u_out = d_out / np.maximum(len_out, 1e-12)[:, None]
    a = np.minimum(radius, 0.5 * np.minimum(len_in, len_out))[:, None]
    ring = np.stack([corner - a * u_in, corner, corner + a * u_out], axis=1)
    u, w = ring[:, 1] - ring[:, 0], ring[:, 2] - ring[:, 0]
    twice_area = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    flat = twice_area <= 1e-12 * np.maximum(a[:, 0], 1.0) ** 2
    regions = np.empty(len(ring), dtype=object)
    regions[~flat] = shapely.polygons(ring[~flat])
    regions[flat] = shapely.linestrings(ring[flat])
    return regions


def cut_turns(
    points: np.ndarray, free: shapely.Geometry, radius: float, at: np.ndarray | None = None
) -> np.ndarray:
    """(N,) bool: the vertex's rounded turn would leave `free` (never the two ends). With `at`
    (inner vertex indices) only those are tested, the others left False: a sortie whose inner
    route points were tested with the whole route tests its transits and joins alone."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    flags = np.zeros(len(pts), dtype=bool)
    if len(pts) < 3:
        return flags
    k = np.arange(1, len(pts) - 1) if at is None else np.asarray(at, dtype=np.int64)
    if len(k):
        flags[k] = ~shapely.covers(free, corner_regions(pts[k - 1], pts[k], pts[k + 1], radius))
    return flags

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
from scipy import ndimage

from planning.workspace import Workspace

_OUTSIDE_STEP_M = 0.1  # sampling of the parts of a leg outside the area, for their depth
# Legs whose boxes come this near an obstacle's (or a boundary segment's) are measured one by
# one (a clearance is a few metres); if none of them is within half of it, the least distance is
# the nearest obstacle's of all legs (the boundary's of all legs).
_NEAR_M = 50.0
# cut_turns at scale: the grid of cells clear of C_free's boundary, at most this many cells a side,
# and the slack (m) on a turn's reach for the rounding of its points and of the cell bounds.
_GRID_CELLS = 2048
_GRID_SLACK_M = 1e-6
# clearance_report at scale: the legs it measures are those whose boxes come this near an
# obstacle's or a boundary edge's box (a clearance is a few metres), if that decides.
_REPORT_NEAR_M = 10.0


def leg_ends(xy: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2, 2): the ends of the straight legs of polylines given as their vertices, in order,
    and the polyline of each vertex (no leg from one polyline's end to the next one's start);
    and the polyline of each leg."""
    same = line[:-1] == line[1:]
    return np.stack([xy[:-1][same], xy[1:][same]], axis=1), line[:-1][same]


def boundary_leg_ends(geometry: shapely.Geometry) -> np.ndarray:
    """(n, 2, 2): the ends of the edges of a geometry's boundary (a polygon's rings)."""
    parts = shapely.get_parts(shapely.boundary(geometry))
    return leg_ends(*shapely.get_coordinates(parts, return_index=True))[0]


def _path_legs(paths: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of polylines: the (n, 2, 2) ends of their legs in order, the polyline of each leg, and the
    (k, 2) points of the one-point polylines."""
    pts = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths]
    sizes = np.array([len(p) for p in pts], dtype=np.int64)
    joined = np.concatenate([np.empty((0, 2)), *pts])
    ends, line = leg_ends(joined, np.repeat(np.arange(len(pts)), sizes))
    return ends, line, joined[(np.cumsum(sizes) - sizes)[sizes == 1]]


def legs_of(paths: Sequence[np.ndarray]) -> np.ndarray:
    """The straight legs of polylines as shapely segments, in one shapely call (a call per path
    costs more than its legs at a thousand sorties): zero-length legs as they are, a one-point
    path as its point, the legs of each path in order and the one-point paths last."""
    ends, _, alone = _path_legs(paths)
    return np.concatenate([shapely.linestrings(ends), shapely.points(alone)])


def legs(points: np.ndarray) -> np.ndarray:
    """The straight legs of one polyline (see legs_of)."""
    return legs_of([points])


def _near_min(segs: np.ndarray, tree: shapely.STRtree, targets: np.ndarray) -> float | None:
    """The least distance from the legs (`tree` indexes them) to the targets, if some leg is
    within _NEAR_M / 2 of one (None: none is): only the legs whose boxes come within _NEAR_M of
    a target's are measured, and a leg left out is farther whatever the boxes' rounding."""
    x0, y0, x1, y1 = shapely.bounds(targets).T
    boxes = shapely.box(x0 - _NEAR_M, y0 - _NEAR_M, x1 + _NEAR_M, y1 + _NEAR_M)
    target, leg = tree.query(boxes)
    low = float(np.min(shapely.distance(segs[leg], targets[target]), initial=np.inf))
    return low if low <= _NEAR_M / 2 else None


def _to_obstacles(segs: np.ndarray, tree: shapely.STRtree, obstacles: np.ndarray) -> float:
    """The least distance from the legs to an obstacle (inf without obstacles)."""
    if not len(obstacles):
        return np.inf
    low = _near_min(segs, tree, obstacles)
    if low is None:
        low = float(shapely.STRtree(obstacles).query_nearest(segs, return_distance=True)[1].min())
    return low


def _to_fence(segs: np.ndarray, tree: shapely.STRtree, area: shapely.Geometry) -> float:
    """The least distance from the legs to the area boundary, negative by the depth a leg
    reaches outside the area."""
    boundary = shapely.boundary(area)
    out = np.flatnonzero(~shapely.covers(area, segs))
    if not len(out):
        low = _near_min(segs, tree, shapely.linestrings(boundary_leg_ends(area)))
        if low is not None:
            return low
    to_fence = shapely.distance(segs, boundary)
    for i in out:  # rare (a home outside the area): how far out the leg goes
        outside = shapely.segmentize(shapely.difference(segs[i], area), _OUTSIDE_STEP_M)
        depth = shapely.distance(shapely.points(shapely.get_coordinates(outside)), area)
        to_fence[i] = -float(np.max(depth, initial=0.0))
    return float(np.min(to_fence, initial=np.inf))


def leg_clearances(segs: np.ndarray, ws: Workspace) -> tuple[float, float]:
    """Of the legs (shapely segments): the least distance to an obstacle (inf without obstacles)
    and to the area boundary, negative by the depth a leg reaches outside the area. Both through
    a spatial index of the legs: only the legs near an obstacle or the boundary are measured."""
    if not len(segs):
        return np.inf, np.inf
    tree = shapely.STRtree(segs)
    shapely.prepare(ws.area)  # covers of every leg
    return _to_obstacles(segs, tree, ws.obstacles), _to_fence(segs, tree, ws.area)


@dataclass(frozen=True)
class Clearance:
    """The clearance asked for and the smallest one the paths' legs achieve (None: nothing
    to measure against)."""

    required_m: float
    min_to_obstacles_m: float | None
    min_to_fence_m: float | None


def clearance_report(paths: Sequence[np.ndarray], ws: Workspace) -> Clearance:
    """The clearance asked for and the smallest one achieved by the given paths' legs: from
    the legs near an obstacle or the boundary where that decides it (_near_clearances), else
    from every leg."""
    pts = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths if len(p)]
    if not pts:
        return Clearance(ws.clearance, None, None)
    near = _near_clearances(pts, ws)
    obstacles, fence = near if near is not None else leg_clearances(legs_of(pts), ws)
    return Clearance(ws.clearance, obstacles if np.isfinite(obstacles) else None, fence)


def _near_clearances(pts: list[np.ndarray], ws: Workspace) -> tuple[float, float] | None:
    """leg_clearances of every leg of the paths, measured on the legs whose boxes come within
    _REPORT_NEAR_M of an obstacle's or a boundary edge's box alone (and the one-point paths),
    or None where those cannot decide: a leg farther from the boundary's boxes cannot cross it,
    so it lies inside if its start does, and a least distance up to _REPORT_NEAR_M is one of
    theirs. Why: at a thousand sorties, a segment geometry per leg is most of the report."""
    ends, line, alone = _path_legs(pts)
    lo, hi = _boxes(ends)
    near = _boxes_near(lo, hi, *_boxes(boundary_leg_ends(ws.area)), _REPORT_NEAR_M)
    # A run of far legs of one path is joined and crosses no boundary: its first start decides.
    far = ~near
    first = far & ~np.r_[False, far[:-1] & (line[1:] == line[:-1])]
    shapely.prepare(ws.area)
    if not shapely.intersects_xy(ws.area, ends[first, 0, 0], ends[first, 0, 1]).all():
        return None  # a leg far from the boundary lies outside the area
    if len(ws.obstacles):
        boxes = shapely.bounds(ws.obstacles)
        near |= _boxes_near(lo, hi, boxes[:, :2], boxes[:, 2:], _REPORT_NEAR_M)
    segs = np.concatenate([shapely.linestrings(ends[near]), shapely.points(alone)])
    obstacles, fence = leg_clearances(segs, ws)
    if (len(ws.obstacles) and obstacles > _REPORT_NEAR_M) or fence > _REPORT_NEAR_M:
        return None
    return obstacles, fence


def _boxes(ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (n, 2) low and high corners of the boxes of segments given by their (n, 2, 2) ends."""
    return np.minimum(ends[:, 0], ends[:, 1]), np.maximum(ends[:, 0], ends[:, 1])


def _boxes_near(
    lo: np.ndarray, hi: np.ndarray, t_lo: np.ndarray, t_hi: np.ndarray, margin: float
) -> np.ndarray:
    """(n,) bool, a superset of the boxes (lo, hi: (n, 2) corners) that come within `margin`
    of a target box: the grown targets marked on a grid (one cell more a side, for the
    rounding), each box tested by the marks it spans through a summed-area table."""
    if not len(t_lo) or not len(lo):
        return np.zeros(len(lo), dtype=bool)
    origin = np.minimum(lo.min(axis=0), t_lo.min(axis=0) - margin)
    top = np.maximum(hi.max(axis=0), t_hi.max(axis=0) + margin)
    cell = max(margin, float(np.max(top - origin)) / _GRID_CELLS)
    shape = np.floor((top - origin) / cell).astype(np.int64) + 3

    def index(xy: np.ndarray, shift: int) -> np.ndarray:
        return np.clip(np.floor((xy - origin) / cell).astype(np.int64) + 1 + shift, 0, shape - 1)

    a, b = index(t_lo - margin, -1), index(t_hi + margin, 1) + 1
    diff = np.zeros(shape + 1, dtype=np.int64)
    for x, y, sign in ((a[:, 0], a[:, 1], 1), (b[:, 0], a[:, 1], -1), (a[:, 0], b[:, 1], -1),
                       (b[:, 0], b[:, 1], 1)):  # fmt: skip
        np.add.at(diff, (x, y), sign)
    marked = diff.cumsum(axis=0).cumsum(axis=1)[: shape[0], : shape[1]] > 0
    table = np.zeros(shape + 1, dtype=np.int64)
    table[1:, 1:] = marked.cumsum(axis=0).cumsum(axis=1)
    i, j = index(lo, 0), index(hi, 0) + 1
    spanned = table[j[:, 0], j[:, 1]] - table[i[:, 0], j[:, 1]] - table[j[:, 0], i[:, 1]]
    return spanned + table[i[:, 0], i[:, 1]] > 0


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


def boundary_cells(
    free: shapely.Geometry, origin: np.ndarray, cell: float, shape: tuple[int, int], reach: float
) -> np.ndarray:
    """(nx, ny) bool grid: the cells that some point within `reach` of free's boundary may lie in
    (a superset). Each boundary edge in pieces no longer than a cell, each piece's box grown by
    `reach` marks every cell it overlaps: numpy over the pieces, no geometry per cell."""
    ends = boundary_leg_ends(free)
    a, b = ends[:, 0], ends[:, 1]
    n = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / cell)).astype(np.int64)
    seg = np.repeat(np.arange(len(n)), n)
    t = (np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n))[:, None] / n[seg][:, None]
    p0, p1 = a[seg] + (b - a)[seg] * t, a[seg] + (b - a)[seg] * (t + 1.0 / n[seg][:, None])
    lo = np.floor((np.minimum(p0, p1) - reach - origin) / cell).astype(np.int64)
    hi = np.floor((np.maximum(p0, p1) + reach - origin) / cell).astype(np.int64)
    grid = np.zeros(shape, dtype=bool)
    span = int((cell + 2 * reach) // cell) + 2
    for dx in range(span):
        for dy in range(span):
            ix, iy = lo[:, 0] + dx, lo[:, 1] + dy
            keep = (ix <= hi[:, 0]) & (iy <= hi[:, 1])
            grid[ix[keep], iy[keep]] = True
    return grid


def _far_inside(
    free: shapely.Geometry, pts: np.ndarray, reach: float
) -> tuple[np.ndarray, np.ndarray]:
    """Of the points: those whose disc of `reach` surely misses free's boundary (`far`), and
    whether each lies in free (valid where far). Why: a disc clear of the boundary lies all in
    free or all out, so a turn inside it needs no covers test; the cells clear of the boundary
    fall into connected pieces each on one side, so one point a piece is tested."""
    bounds = shapely.bounds(free)
    lo = np.minimum(bounds[:2], pts.min(axis=0))
    hi = np.maximum(bounds[2:], pts.max(axis=0))
    cell = max(4.0 * reach, float(np.max(hi - lo)) / _GRID_CELLS)
    origin = lo - reach - cell
    shape = tuple(np.floor((hi + reach + cell - origin) / cell).astype(np.int64) + 1)
    clear = ~boundary_cells(free, origin, cell, shape, reach)
    at = np.floor((pts - origin) / cell).astype(np.int64)
    far = clear[at[:, 0], at[:, 1]]
    piece = ndimage.label(clear)[0][at[:, 0], at[:, 1]]
    _, first, back = np.unique(piece[far], return_index=True, return_inverse=True)
    one = pts[far][first]
    inside = np.zeros(len(pts), dtype=bool)
    inside[far] = shapely.intersects_xy(free, one[:, 0], one[:, 1])[back.reshape(-1)]
    return far, inside


def cut_turns(
    points: np.ndarray, free: shapely.Geometry, radius: float, at: np.ndarray | None = None
) -> np.ndarray:
    """(N,) bool: the vertex's rounded turn would leave `free` (never the two ends). With `at`
    (inner vertex indices) only those are tested, the others left False: a sortie whose inner
    route points were tested with the whole route tests its transits and joins alone. Many
    corners (more than free has vertices): those far from free's boundary by their point alone
    (_far_inside), the rest, and any on a zero-length leg, by covers of their turn's region."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    flags = np.zeros(len(pts), dtype=bool)
    if len(pts) < 3:
        return flags
    k = np.arange(1, len(pts) - 1) if at is None else np.asarray(at, dtype=np.int64)
    many = len(k) > shapely.get_num_coordinates(free) and not shapely.is_empty(free)
    if many and shapely.get_type_id(free) in (3, 6):
        far, inside = _far_inside(free, pts[k], radius * (1 + 1e-9) + _GRID_SLACK_M)
        far &= np.any(pts[k - 1] != pts[k], axis=1) & np.any(pts[k + 1] != pts[k], axis=1)
        flags[k[far]] = ~inside[far]
        k = k[~far]
    if len(k):
        flags[k] = ~shapely.covers(free, corner_regions(pts[k - 1], pts[k], pts[k + 1], radius))
    return flags

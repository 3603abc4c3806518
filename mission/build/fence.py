"""The geofence: the area as inclusion polygon(s), the obstacles as exclusion polygons, made to fit
the autopilot's fence storage.

Why: a real street map has hundreds of building vertices, and an autopilot stores a few dozen;
a fence it refuses at upload protects nothing. Exclusion polygons are merged and simplified
outward only: each one still covers its obstacles, reaches at most `margin` m beyond them, and
keeps `margin` m from the path the vehicle flies, so the fence never stands on the mission.
Where even that fence does not fit (a quarter of a city), each sortie carries a fence of its own:
an inclusion polygon around the path it flies, and exclusion polygons only for the obstacles
that polygon encloses (sortie_fence).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.firmware import FIRMWARES, FenceCapacity
from mission.model import FencePolygon
from mission.report import FenceReport
from planning.clearance import legs
from planning.workspace import Workspace

_MITRE_LIMIT = 2.0  # a mitred corner of a buffer by b stays within 2 b of the obstacle
_GROWTH = (0.0, 0.125, 0.25, 0.5, 1.0)  # fractions of the margin tried, smallest first


@dataclass(frozen=True)
class Fence:
    """Fence polygons in local metres: inclusion (the area) and exclusion (the obstacles)."""

    inclusion: tuple[Polygon, ...]
    exclusion: tuple[Polygon, ...]

    @property
    def vertices(self) -> int:
        return _vertices([*self.inclusion, *self.exclusion])

    def cost(self, capacity: FenceCapacity) -> float:
        """Storage used, in vertices."""
        polygons = len(self.inclusion) + len(self.exclusion)
        return self.vertices + capacity.per_polygon * polygons


def _vertices(polygons: list[Polygon]) -> int:
    """Vertices as the fence protocol sends them: open rings, one item a vertex."""
    return int(sum(len(p.exterior.coords) - 1 for p in polygons))


def _parts(geometry: BaseGeometry) -> list[Polygon]:
    """The polygons of a geometry, as their outer rings (a fence polygon has no holes)."""
    polys = shapely.get_parts(geometry)
    return [Polygon(p.exterior) for p in polys if isinstance(p, Polygon) and not p.is_empty]


def _pieces(geometry: BaseGeometry) -> shapely.STRtree:
    """A spatial index of a geometry's straight legs (its other parts as they are): a fence
    polygon is tested against the few legs near it, not against every flown path."""
    parts = shapely.get_parts(geometry)
    lines = shapely.get_type_id(parts) == 1
    xy, part = shapely.get_coordinates(parts[lines], return_index=True)
    same = part[:-1] == part[1:]
    segs = shapely.linestrings(np.stack([xy[:-1][same], xy[1:][same]], axis=1)).reshape(-1)
    return shapely.STRtree(np.concatenate([segs, parts[~lines]]))


def _outlines(
    obstacles: list[Polygon], grow: float, keep_clear: shapely.STRtree | None, gap: float
) -> list[Polygon]:
    """Obstacles merged where their buffers by grow / 3 meet, each merged outline simplified by
    up to grow / 3: with mitred corners (at most twice the buffer) it stays within `grow` of its
    obstacles and, the tolerance being below the buffer, still covers them (checked). Then its
    convex hull, then its oriented bounding box (4 vertices) replace it where they stay within
    `grow` of the obstacles. An outline that does not cover its obstacles, or comes within `gap`
    of `keep_clear`, gives way to its obstacles' own outlines."""
    obs = np.array(obstacles, dtype=object)
    third = grow / 3.0
    grown = shapely.buffer(obs, third, join_style="mitre", mitre_limit=_MITRE_LIMIT)
    merged = np.array(_parts(shapely.union_all(grown)), dtype=object)
    # Every obstacle lies in exactly one merged outline (the outlines are disjoint).
    at, owner = shapely.STRtree(merged).query(shapely.point_on_surface(obs), predicate="within")
    label = np.empty(len(obs), dtype=np.int64)
    label[at] = owner

    def covering(polys: np.ndarray) -> np.ndarray:
        bad = ~(shapely.is_valid(polys) & (shapely.get_type_id(polys) == 3))
        np.logical_or.at(bad, label, ~shapely.covers(polys[label], obs))
        return ~bad

    def clear(polys: np.ndarray) -> np.ndarray:
        return np.ones(len(polys), bool) if keep_clear is None else ~_touch(keep_clear, polys, gap)

    simple = shapely.simplify(merged, 0.99 * third, preserve_topology=True)
    candidate = np.where(covering(simple), simple, merged)
    if grow > 0:  # fewer vertices still: the oriented bounding box or hull, if within `grow`
        reach = shapely.get_parts(shapely.union_all(shapely.buffer(obs, grow * (1 + 1e-9))))
        inside, part = shapely.STRtree(reach).query(
            shapely.point_on_surface(candidate), predicate="within"
        )
        near = np.zeros(len(candidate), dtype=np.int64)
        near[inside] = part
        for shape in (shapely.convex_hull, shapely.minimum_rotated_rectangle):
            box = shape(candidate)
            fits = shapely.covers(reach[near], box) & clear(box) & (shapely.get_type_id(box) == 3)
            candidate = np.where(fits, box, candidate)
    own = np.bincount(label, shapely.get_num_coordinates(obs), len(merged))
    ok = covering(candidate) & clear(candidate) & (shapely.get_num_coordinates(candidate) < own)
    return [*candidate[ok], *obs[~ok[label]]]


def _hulls(polygons: tuple[Polygon, ...], keep_clear: shapely.STRtree, gap: float) -> list[Polygon]:
    """Polygons that overlap or touch replaced by the convex hull of their union, again and again,
    wherever that hull keeps `gap` from `keep_clear`; elsewhere they stay as they are."""
    polys = np.array(polygons, dtype=object)
    while True:
        parts = shapely.get_parts(shapely.union_all(polys))  # holes kept: a hole may hold the path
        hulls = shapely.convex_hull(parts)
        clear = ~_touch(keep_clear, hulls, gap) & (shapely.get_type_id(hulls) == 3)
        at, part = shapely.STRtree(parts).query(shapely.point_on_surface(polys), predicate="within")
        label = np.empty(len(polys), dtype=np.int64)
        label[at] = part
        step = np.concatenate([hulls[clear], polys[~clear[label]]])
        if len(step) == len(polys) and shapely.area(step).sum() <= shapely.area(polys).sum() * (
            1 + 1e-12
        ):
            return list(step)  # nothing merged, no hull added
        polys = step


def fit_fence(
    area: BaseGeometry,
    obstacles: list[Polygon],
    capacity_vertices: float,
    margin: float = 0.0,
    keep_clear: BaseGeometry | None = None,
    per_polygon: float = 0.0,
    source: str = "",
) -> Fence:
    """The fence with the fewest changes that fits `capacity_vertices` (+ `per_polygon` a polygon).

    Tried in turn: every obstacle as it is; obstacles merged where they touch; merged and
    simplified outward within 1/8, 1/4, 1/2 and all of `margin` of their obstacles (each result
    covers its obstacles); with `keep_clear` (the flown path), convex hulls of those. A merged
    polygon or hull never comes within `margin` of `keep_clear` (touches it when `margin` is 0).
    The area's own polygons are kept as they are.
    Raises InputError (one line) when even the last step does not fit.
    """
    capacity = FenceCapacity(capacity_vertices, per_polygon)
    inclusion = tuple(_parts(area))
    near = [p for o in obstacles if shapely.intersects(o, area) for p in _parts(o)]
    fence = Fence(inclusion, tuple(near))
    if fence.cost(capacity) <= capacity.vertices:
        return fence
    pieces = None if keep_clear is None else _pieces(keep_clear)
    for share in _GROWTH if near else ():
        fence = min(
            fence,
            Fence(inclusion, tuple(_outlines(near, share * margin, pieces, margin))),
            key=lambda f: f.cost(capacity),
        )
        if fence.cost(capacity) <= capacity.vertices:
            return fence
    if pieces is not None and near:  # the flown path bounds the fence, not the obstacles
        fence = min(
            fence,
            Fence(inclusion, tuple(_hulls(fence.exclusion, pieces, margin))),
            key=lambda f: f.cost(capacity),
        )
        if fence.cost(capacity) <= capacity.vertices:
            return fence
    name = f"{source}: " if source else ""
    polygons = len(fence.inclusion) + len(fence.exclusion)
    raise InputError(
        f"{name}the geofence needs {fence.vertices} vertices in {polygons} polygons (storage for "
        f"{fence.cost(capacity):g}, obstacles merged and simplified within {margin:.2f} m) but "
        f"the autopilot stores {capacity.vertices:g}; use --no-fence"
    )


def fence_polygons(fence: Fence, frame: LocalFrame) -> tuple[FencePolygon, ...]:
    """The fence in lat/lon, rings open as QGroundControl writes them."""

    def ring(polygon: Polygon, inclusion: bool) -> FencePolygon:
        lon, lat = frame.to_wgs84(*np.asarray(polygon.exterior.coords)[:-1].T)
        return FencePolygon(tuple(zip(lat.tolist(), lon.tolist())), inclusion)

    return tuple(
        [ring(p, True) for p in fence.inclusion] + [ring(p, False) for p in fence.exclusion]
    )


# How far a merged exclusion polygon may reach beyond its obstacles, and how far any changed one
# keeps from the flown path (near the path, obstacles stay as they are); also the least distance
# from a sortie's path to its own fence (at most 2/3 of the clearance, see sortie_fence).
FENCE_MARGIN_M = 2.0  # ArduPilot FENCE_MARGIN default (libraries/AC_Fence/AC_Fence.h)
_ARC_SEGS = 2  # segments per quarter circle of the buffers a sortie fence starts from
# The path's margin, which the fence keeps off (exact distances to the path's legs), is the margin
# by this factor: the headroom a buffer of the path at quad_segs 8 needed to keep the margin with
# its chords (GEOS rounds a turn's arc to whole segments, so a chord spans up to 3/4 of a quarter
# circle / quad_segs), kept so that no fence comes closer than it did with that buffer.
_KEEP_SEGS = 8
_CHORD = 1.0 / math.cos(0.75 * math.pi / (2 * _KEEP_SEGS))


def _ccw_ring(polygon: Polygon) -> np.ndarray:
    """The exterior ring of a polygon, open and counter-clockwise."""
    return np.asarray(shapely.geometry.polygon.orient(Polygon(polygon.exterior)).exterior.coords)[
        :-1
    ]


def simplify_between(
    ring: np.ndarray,
    inner: np.ndarray,
    outer: BaseGeometry,
    reach: float = 0.0,
    off: np.ndarray | None = None,
    off_reach: float = 0.0,
) -> np.ndarray:
    """Vertices of an open counter-clockwise ring dropped while its polygon keeps more than
    `reach` off every geometry of `inner` (touching them when `reach` is 0), inside `outer` and
    more than `off_reach` off every geometry of `off` (the ring must start between them). Why
    not Douglas-Peucker: that moves the boundary both ways by its tolerance, onto the path or
    into a building; here a convex vertex goes only if the triangle it cuts off misses `inner`,
    a reflex one only if the triangle it fills lies in `outer` and misses `off`, and neither if
    another vertex lies in that triangle (the ring stays simple). Each pass drops the smallest
    such triangles, no two within two vertices; an ear is tested again only when one of its
    vertices changed (vertices are only ever removed). `inner` is searched
    through a spatial index of its parts (a path's legs): the ears of a pass find the few parts
    near them instead of each being tested against the whole."""
    pts = np.asarray(ring, dtype=float)
    near = shapely.STRtree(inner)
    far = None if off is None else shapely.STRtree(off)
    shapely.prepare(outer)
    ok = np.zeros(len(pts), dtype=bool)
    size = np.zeros(len(pts))
    dirty = np.ones(len(pts), dtype=bool)
    while len(pts) > 3:
        n = len(pts)
        at = np.flatnonzero(dirty)
        prev, here, nxt = pts[(at - 1) % n], pts[at], pts[(at + 1) % n]
        (ax, ay), (bx, by) = (here - prev).T, (nxt - here).T
        turn = ax * by - ay * bx
        ears = shapely.polygons(np.stack([prev, here, nxt, prev], axis=1))
        fine = turn == 0
        convex, reflex = np.flatnonzero(turn > 0), np.flatnonzero(turn < 0)
        fine[convex] = ~_touch(near, ears[convex], reach)
        fine[reflex] = shapely.covers(outer, ears[reflex])
        if far is not None:
            fine[reflex] &= ~_touch(far, ears[reflex], off_reach)
        ear, hit = shapely.STRtree(shapely.points(pts)).query(ears[fine], predicate="intersects")
        own = np.flatnonzero(fine)
        others = (hit - at[own[ear]] + 1) % n > 2  # a vertex of the ring other than the ear's own
        fine[own[ear[others]]] = False
        ok[at], size[at] = fine, np.abs(turn)
        drop = _spaced_smallest(ok, size)
        if not drop.any() or n - drop.sum() < 3:
            break
        dirty = np.zeros(n, dtype=bool)
        dirty[(np.flatnonzero(drop)[:, None] + [-1, 1]) % n] = True
        keep = ~drop
        pts, ok, size, dirty = pts[keep], ok[keep], size[keep], dirty[keep]
    return pts


def _touch(tree: shapely.STRtree, polys: np.ndarray, reach: float) -> np.ndarray:
    """Per polygon: whether it comes within `reach` of a geometry in `tree` (touches one at 0).
    The candidates by envelope first, then one vectorized test of those pairs: cheaper than the
    tree's own predicate query, which prepares every small polygon it is given."""
    x0, y0, x1, y1 = shapely.bounds(polys).T
    at, part = tree.query(shapely.box(x0 - reach, y0 - reach, x1 + reach, y1 + reach))
    near = tree.geometries[part]
    close = (
        shapely.dwithin(polys[at], near, reach)
        if reach > 0
        else shapely.intersects(polys[at], near)
    )
    hit = np.zeros(len(polys), dtype=bool)
    hit[at[close]] = True
    return hit


def _spaced_smallest(ok: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Of the ring's vertices flagged `ok`, as many as can go at once, smallest `size` first:
    none within two vertices of another (each ear's triangle stays as tested). Rounds of
    taking every candidate smaller than all others within two either side, then striking those
    beside a taken one, until none is left: a greedy maximal set in a few numpy passes."""
    n = len(ok)
    rank = np.full(n, n, dtype=np.int64)
    rank[ok] = np.argsort(np.argsort(size[ok], kind="stable"), kind="stable")
    near = (np.arange(n)[:, None] + [-2, -1, 1, 2]) % n
    left = ok.copy()
    drop = np.zeros(n, dtype=bool)
    while left.any():
        live = np.where(left, rank, n)
        take = left & (live[:, None] < live[near]).all(axis=1)
        drop |= take
        left[take] = False
        left[near[take]] = False
    return drop


def _largest(geometry: BaseGeometry) -> Polygon:
    return max(shapely.get_parts(geometry), key=lambda g: g.area)


def sortie_fence(
    path: np.ndarray, room: BaseGeometry, obstacles: np.ndarray, clearance: float
) -> Fence | None:
    """The fence of one sortie that flies `path` (local metres) through `room` (the area, plus an
    outside home's corridor, less the obstacles), or None where the path is not `clearance` clear.

    The path keeps `clearance` from obstacles and fence, so its buffer by (margin + clearance) / 2
    touches no obstacle: its outline, simplified between the path's buffer by the margin and
    `room`, is the inclusion polygon. ArduPilot breaches outside it (AC_PolyFence_loader::
    breached), so the whole sortie, takeoff and return included, stays the margin inside it. The
    outline's holes that hold obstacles (a block the sortie flies round) become exclusion
    polygons, simplified between those obstacles and the margin; obstacles outside the outline
    need none. margin = min(FENCE_MARGIN_M, 2/3 of the clearance) leaves room to simplify."""
    margin = min(FENCE_MARGIN_M, 2.0 * clearance / 3.0)
    if margin <= 0 or len(path) < 2:
        return None
    line, segs = shapely.linestrings(path), legs(path)
    reach = margin * _CHORD  # the path's margin, chords included: what the fence keeps off
    outline = _largest(shapely.buffer(line, (margin + clearance) / 2, quad_segs=_ARC_SEGS))
    inclusion = Polygon(simplify_between(_ccw_ring(outline), segs, room, reach))
    holes = np.array([Polygon(r) for r in outline.interiors], dtype=object)
    at, obstacle = shapely.STRtree(obstacles).query(holes, predicate="intersects")
    exclusion = []
    for h in np.unique(at):
        # Grown within the clearance of the hole, and off the path's margin by exact distances
        # to its legs: no buffer of the path to build, and no chord of one to slip through.
        beside = shapely.buffer(holes[h], clearance)
        ring = _ccw_ring(holes[h])
        inside = obstacles[obstacle[at == h]]
        exclusion.append(Polygon(simplify_between(ring, inside, beside, 0.0, segs, reach)))
    fence = Fence((inclusion,), tuple(exclusion))
    return fence if _keeps_rules(fence, line, reach, obstacles) else None


def _keeps_rules(fence: Fence, line: BaseGeometry, reach: float, obstacles: np.ndarray) -> bool:
    """Every polygon valid, everything within `reach` of the path (`line`) inside the inclusion
    and off every exclusion, and every obstacle that reaches into the inclusion covered by an
    exclusion. Distances to the path itself, not to a polygon round it: exact, and no buffer of
    the whole path to build."""
    polygons = np.array([*fence.inclusion, *fence.exclusion], dtype=object)
    inclusion = fence.inclusion[0]
    if not shapely.is_valid(polygons).all() or not inclusion.covers(line):
        return False
    if shapely.distance(inclusion.exterior, line) < reach:
        return False
    excluded = shapely.union_all(np.array(fence.exclusion, dtype=object))
    if shapely.dwithin(excluded, line, reach):
        return False
    inside = obstacles[shapely.intersects(obstacles, inclusion)]
    return bool(shapely.covers(excluded, inside).all()) if len(inside) else True


def whole_fence(
    ws: Workspace, firmware: str, paths: list[np.ndarray], corridor: BaseGeometry | None = None
) -> Fence:
    """The one fence of every sortie: the area (an outside home's `corridor` merged into its
    polygon: ArduPilot breaches outside any one inclusion polygon, AC_PolyFence_loader::breached,
    intersection unless FENCE_OPTIONS bit 1) and its obstacles, fitted to the firmware's storage
    without coming onto the flown `paths` (local metres). Raises InputError when it cannot fit."""
    flown = shapely.multilinestrings([shapely.linestrings(p) for p in paths if len(p) > 1])
    capacity = FIRMWARES[firmware].fence_storage
    return fit_fence(
        _inside(ws, corridor),
        list(ws.obstacles),
        capacity.vertices,
        FENCE_MARGIN_M,
        flown,
        capacity.per_polygon,
        ws.source,
    )


def _inside(ws: Workspace, corridor: BaseGeometry | None) -> BaseGeometry:
    return ws.area if corridor is None else shapely.union(ws.area, corridor)


def sortie_room(ws: Workspace, corridor: BaseGeometry | None = None) -> BaseGeometry:
    """Where a sortie's inclusion polygon may reach: the area and the corridor, off the obstacles."""
    if corridor is None:
        return ws.scene_free
    return shapely.difference(_inside(ws, corridor), ws.obstacle_union_original)


def fits(fence: Fence, firmware: str) -> bool:
    """Whether the firmware's fence storage holds `fence`."""
    capacity = FIRMWARES[firmware].fence_storage
    return fence.cost(capacity) <= capacity.vertices


def fence_report(fence: tuple[FencePolygon, ...], firmware: str) -> FenceReport:
    """Polygons and vertices of a written fence, and the storage they take against the capacity."""
    capacity = FIRMWARES[firmware].fence_storage
    vertices = sum(len(p.vertices) for p in fence)
    return FenceReport(
        polygons=len(fence),
        vertices=vertices,
        storage_vertices=vertices + capacity.per_polygon * len(fence),
        capacity_vertices=capacity.vertices,
    )

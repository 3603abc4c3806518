"""The geofence: the area as inclusion polygon(s), the obstacles as exclusion polygons, made to fit
the autopilot's fence storage.

Why: a real street map has hundreds of building vertices, and an autopilot stores a few dozen;
a fence it refuses at upload protects nothing. Exclusion polygons are merged and simplified
outward only: each one still covers its obstacles, reaches at most `margin` m beyond them, and
keeps `margin` m from the path the vehicle flies, so the fence never stands on the mission.
Where even that fence does not fit (a quarter of a city), each sortie carries a fence of its own:
an inclusion polygon around the path it flies, and exclusion polygons only for the obstacles
that polygon encloses (sortie_fences).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import sparse
from scipy.sparse import csgraph
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.firmware import FIRMWARES, FenceCapacity
from mission.model import FencePolygon
from mission.pool import batches, map_batches
from mission.report import FenceReport
from planning.clearance import leg_ends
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
    segs, _ = _legs(*shapely.get_coordinates(parts[lines], return_index=True))
    return shapely.STRtree(np.concatenate([segs, parts[~lines]]))


def _legs(xy: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The straight legs of polylines (planning.clearance.leg_ends) as shapely segments, and the
    polyline of each leg."""
    ends, of = leg_ends(xy, line)
    return shapely.linestrings(ends).reshape(-1), of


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


# The early bound of fit_fence looks at this many obstacles, those nearest the first one, and
# at the segment from one to another up to this many metres beyond the first one's box.
_BOUND_OBSTACLES = 30
_PROBE_M = 25.0


def _apart_at_least(
    obstacles: list[Polygon], keep_clear: BaseGeometry | None, margin: float
) -> int:
    """A lower bound on the exclusion polygons of any fence fit_fence makes (0: none found).
    An exclusion polygon is an obstacle's own outline, an outline merged from obstacles chained
    within `margin` (and those it covers, within `margin` of them), or a convex polygon off
    the flown path by more than `margin`, which holds the segment between any two of its
    obstacles. So two obstacles in different chains whose segment crosses a flown leg (just
    past the first, where it mostly does) never share one; some obstacles pairwise so apart (greedily, among the nearest few) each need
    their own. Why: at a city's scale the fitting steps cost seconds only to end in a refusal
    this count proves at once."""
    if keep_clear is None or margin <= 0 or len(obstacles) < 2:
        return 0
    obs = np.array(obstacles, dtype=object)
    a, b = shapely.STRtree(obs).query(obs, predicate="dwithin", distance=margin)
    graph = sparse.coo_matrix((np.ones(len(a)), (a, b)), shape=(len(obs), len(obs)))
    chain = csgraph.connected_components(graph, directed=False)[1]
    rep = shapely.get_coordinates(shapely.point_on_surface(obs))
    pick = np.argsort(np.hypot(*(rep - rep[0]).T), kind="stable")[:_BOUND_OBSTACLES]
    legs, _ = leg_ends(*shapely.get_coordinates(shapely.get_parts(keep_clear), return_index=True))
    x0, y0, x1, y1 = shapely.bounds(obs[pick]).T
    reach = np.hypot(x1 - x0, y1 - y0) + _PROBE_M  # out of the obstacle, then _PROBE_M on
    lo, hi = rep[pick].min(axis=0) - reach.max(), rep[pick].max(axis=0) + reach.max()
    p0, p1 = legs[:, 0], legs[:, 1]
    near = np.all((np.maximum(p0, p1) >= lo) & (np.minimum(p0, p1) <= hi), axis=1)
    i, j = np.triu_indices(len(pick), 1)
    start, way = rep[pick[i]], rep[pick[j]] - rep[pick[i]]
    share = np.minimum(reach[i] / np.maximum(np.hypot(*way.T), 1e-12), 1.0)[:, None]
    pairs = shapely.linestrings(np.stack([start, start + way * share], axis=1))
    crossed = np.zeros(len(pairs), dtype=bool)
    crossed[shapely.STRtree(shapely.linestrings(legs[near])).query(pairs, "intersects")[0]] = True
    apart = np.zeros((len(pick), len(pick)), dtype=bool)
    apart[i, j] = crossed & (chain[pick[i]] != chain[pick[j]])
    apart |= apart.T
    chosen: list[int] = []
    for c in range(len(pick)):
        if apart[c, chosen].all():
            chosen.append(c)
    return len(chosen)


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
    least = _hopeless(inclusion, near, keep_clear, margin, capacity)
    if least:  # the steps below cannot fit
        raise _unfitting(fence, capacity, margin, source, least)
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
    raise _unfitting(fence, capacity, margin, source)


def _hopeless(
    inclusion: tuple[Polygon, ...],
    near: list[Polygon],
    keep_clear: BaseGeometry | None,
    margin: float,
    capacity: FenceCapacity,
) -> int:
    """The exclusion polygons any fitting step must make (_apart_at_least) where they, 3
    vertices each at least, already overfill the storage beside the area's own polygons; else 0."""
    apart = _apart_at_least(near, keep_clear, margin)
    least = Fence(inclusion, ()).cost(capacity) + (3 + capacity.per_polygon) * apart
    return apart if apart > 0 and least > capacity.vertices else 0


def _unfitting(
    fence: Fence, capacity: FenceCapacity, margin: float, source: str, least: int = 0
) -> InputError:
    """The one-line refusal of the best fence tried, which the storage cannot hold; refused
    early (least > 0: _apart_at_least), of the obstacles as they are and the bound that holds
    however they are merged."""
    name = f"{source}: " if source else ""
    polygons = len(fence.inclusion) + len(fence.exclusion)
    how = (
        f"obstacles as they are; at least {least} exclusion polygons however they are merged "
        f"within {margin:.2f} m"
        if least
        else f"obstacles merged and simplified within {margin:.2f} m"
    )
    return InputError(
        f"{name}the geofence needs {fence.vertices} vertices in {polygons} polygons (storage for "
        f"{fence.cost(capacity):g}, {how}) but the autopilot stores {capacity.vertices:g}; "
        "use --no-fence"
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


def simplify_rings(
    polygons: np.ndarray,
    owner: np.ndarray,
    inner: Owned | Paths,
    outer: np.ndarray,
    off: Paths | None = None,
) -> np.ndarray:
    """The polygons' outer rings with vertices dropped while each keeps more than inner.reach off
    the geometries of `inner` (touching none at 0), lies inside its `outer` and keeps more than
    off.reach off those of `off`, of each only those its `owner` (a sortie) owns where they have
    owners; each ring must start between them. Why not Douglas-Peucker: that moves the boundary
    both ways by its tolerance, onto the path or into a building; here a convex vertex goes
    only if the triangle it cuts off misses `inner`, a reflex one only if the triangle it fills
    lies in `outer` and misses `off`, and neither if another vertex of its ring lies in that
    triangle (the ring stays simple). Each pass drops the smallest such triangles, no two within
    two vertices; an ear is tested again only when one of its vertices changed (vertices are
    only ever removed, each ring a linked list). All rings of all sorties at once: a pass is a
    few dozen numpy and GEOS calls however many rings it holds, paid once a pass, not a ring."""
    pts, ring = _open_ccw_rings(polygons)
    ahead, back = _links(ring)
    count = np.bincount(ring, minlength=len(polygons))
    corners = Owned.of(shapely.points(pts), ring)
    shapely.prepare(outer)
    alive = np.ones(len(pts), dtype=bool)
    ok = np.zeros(len(pts), dtype=bool)
    size = np.zeros(len(pts))
    dirty = np.ones(len(pts), dtype=bool)
    while True:
        at = np.flatnonzero(dirty & (count[ring] > 3))
        prev, here, nxt = pts[back[at]], pts[at], pts[ahead[at]]
        (ax, ay), (bx, by) = (here - prev).T, (nxt - here).T
        turn = ax * by - ay * bx
        ears = shapely.polygons(np.stack([prev, here, nxt, prev], axis=1))
        whose = owner[ring[at]]
        fine = turn == 0
        convex, reflex = np.flatnonzero(turn > 0), np.flatnonzero(turn < 0)
        fine[convex] = ~inner.touched(ears[convex], whose[convex])
        fine[reflex] = shapely.covers(outer[ring[at[reflex]]], ears[reflex])
        if off is not None:
            fine[reflex] &= ~off.touched(ears[reflex], whose[reflex])
        own = np.flatnonzero(fine)
        ear, hit = corners.pairs(ears[own], ring[at[own]])
        tip = at[own[ear]]
        mine = (hit == back[tip]) | (hit == tip) | (hit == ahead[tip])  # the ear's own corners
        ear, hit = ear[alive[hit] & ~mine], hit[alive[hit] & ~mine]
        fine[own[ear[shapely.intersects(ears[own[ear]], corners.geometries[hit])]]] = False
        ok[at], size[at] = fine, np.abs(turn)
        drop = np.flatnonzero(_spaced_smallest(ok & (count[ring] > 3), size, ahead, back))
        if not len(drop):
            return shapely.polygons(shapely.linearrings(pts[alive], indices=ring[alive]))
        dirty = np.zeros(len(pts), dtype=bool)
        dirty[back[drop]] = dirty[ahead[drop]] = True
        ahead[back[drop]], back[ahead[drop]] = ahead[drop], back[drop]
        alive[drop] = ok[drop] = False
        count -= np.bincount(ring[drop], minlength=len(count))


def _open_ccw_rings(polygons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The polygons' exterior rings, open and counter-clockwise, as one array of vertices and the
    polygon each belongs to."""
    rings = shapely.get_exterior_ring(polygons)
    xy, ring = shapely.get_coordinates(rings, return_index=True)
    size = np.bincount(ring, minlength=len(rings))
    first = np.cumsum(size) - size
    place = np.arange(len(xy)) - first[ring]
    flip = ~shapely.is_ccw(rings)[ring]
    place[flip] = size[ring[flip]] - 1 - place[flip]  # a closed ring reversed starts where it did
    xy = xy[first[ring] + place]
    keep = place < size[ring] - 1  # the closing vertex
    return xy[keep], ring[keep]


def _links(ring: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's next and previous vertex in its ring (vertices grouped by ring, in order)."""
    size = np.bincount(ring)
    first = np.cumsum(size) - size
    ahead, back = np.arange(len(ring)) + 1, np.arange(len(ring)) - 1
    ahead[first + size - 1], back[first] = first, first + size - 1
    return ahead, back


@dataclass(frozen=True)
class Owned:
    """Geometries, each of one owner (a sortie, a ring), that a polygon of the same owner keeps
    more than `reach` off (touches none of, at 0); without owners, every polygon keeps off all.
    Indexed by envelope, each owner's in a copy of the plane of its own (`shift` apart along x):
    the many sorties that share home's corner find their own legs there, not every sortie's
    (15 times the pairs), and the large ears of late passes only their own ring's corners."""

    geometries: np.ndarray
    reach: float
    owner: np.ndarray  # all 0 (and shift 0) where every polygon keeps off every geometry
    shift: float
    index: shapely.STRtree

    @classmethod
    def of(
        cls, geometries: np.ndarray, owner: np.ndarray | None = None, reach: float = 0.0
    ) -> Owned:
        x0, y0, x1, y1 = shapely.bounds(geometries).T
        if owner is None:
            owner, shift = np.zeros(len(geometries), dtype=np.int64), 0.0
        else:  # wider than all the geometries: no owner's copy reaches into the next one's
            shift = float(x1.max(initial=0.0) - x0.min(initial=0.0)) + 2 * reach + 1.0
        index = shapely.STRtree(shapely.box(x0 + owner * shift, y0, x1 + owner * shift, y1))
        return cls(geometries, reach, owner, shift, index)

    def pairs(self, polys: np.ndarray, whose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (polygon, geometry) pairs of one owner whose envelopes come within reach."""
        whose = whose if self.shift else np.zeros_like(whose)
        x0, y0, x1, y1 = shapely.bounds(polys).T
        pad, dx = self.reach + _SHIFT_SLACK, whose * self.shift
        at, part = self.index.query(shapely.box(x0 - pad + dx, y0 - pad, x1 + pad + dx, y1 + pad))
        same = self.owner[part] == whose[at]
        return at[same], part[same]

    def touched(self, polys: np.ndarray, whose: np.ndarray) -> np.ndarray:
        """Per polygon: whether it comes within reach of a geometry of its owner `whose`."""
        at, part = self.pairs(polys, whose)
        return _hits(polys, at, self.geometries[part], self.reach)


_PIECE_LEGS = 16  # legs of a path indexed and measured as one linestring (Paths)


@dataclass(frozen=True)
class Paths:
    """Sorties' paths, each its own owner's (a sortie), that a polygon of the same owner keeps
    more than `reach` off. Why not their legs in an Owned: at a city's scale the legs outnumber
    the polygons tested against them a hundredfold, and a segment, an envelope and a GEOS call a
    leg cost seconds; pieces of _PIECE_LEGS legs take the same leg distances in one call each."""

    pieces: Owned  # linestrings of consecutive legs, of the paths' owners
    bounds: np.ndarray  # (n, 4): the pieces' envelopes

    @classmethod
    def of(cls, paths: list[np.ndarray], reach: float) -> Paths:
        xy = np.concatenate(paths)
        which, start, last = _runs(np.array([len(p) - 1 for p in paths]), _PIECE_LEGS)
        end = np.minimum(start + _PIECE_LEGS, last[which])
        coords, run = _run_vertices(xy, start, end)
        lines = shapely.linestrings(coords, indices=run)
        return cls(Owned.of(lines, which, reach), shapely.bounds(lines))

    @property
    def reach(self) -> float:
        return self.pieces.reach

    def touched(self, polys: np.ndarray, whose: np.ndarray) -> np.ndarray:
        """Per polygon: whether it comes within reach of a leg of its owner `whose` (as
        shapely.dwithin of the polygon and each leg has it). A piece's distance is the least of
        its legs', but GEOS skips legs by rounded envelope distances, so the pieces decide only
        where they are surely _EPS_M within or beyond the reach; the legs one by one the rest."""
        at, part = self.pieces.pairs(polys, whose)
        order = np.lexsort((_gaps(_centres(polys)[at], self.bounds[part]), at))
        at, near = at[order], self.pieces.geometries[part[order]]  # the likeliest hits first
        band = np.zeros(len(polys), dtype=bool)

        def within(pairs: np.ndarray) -> np.ndarray:
            gap = shapely.distance(polys[at[pairs]], near[pairs])
            band[at[pairs][np.abs(gap - self.reach) <= _EPS_M]] = True
            return gap < self.reach - _EPS_M

        hit = _first_hits(at, len(polys), within)
        for k in np.flatnonzero(band & ~hit):  # within _EPS_M of the reach: next to never
            legs = _legs(*shapely.get_coordinates(near[at == k], return_index=True))[0]
            hit[k] = shapely.dwithin(polys[k], legs, self.reach).any()
        return hit


def _gaps(points: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Pairwise: the distance of a point (n, 2) from an envelope (n, 4)."""
    x0, y0, x1, y1 = bounds.T
    dx = np.maximum(np.maximum(x0 - points[:, 0], points[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - points[:, 1], points[:, 1] - y1), 0.0)
    return np.hypot(dx, dy)


def _centres(polys: np.ndarray) -> np.ndarray:
    """(n, 2): the centres of the polygons' envelopes."""
    x0, y0, x1, y1 = shapely.bounds(polys).T
    return np.stack([x0 + x1, y0 + y1], axis=1) / 2


def _runs(legs: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Runs of `size` consecutive legs of polylines with `legs` legs each, their vertices in one
    array (one polyline after another): the polyline of each run, its first vertex, and each
    polyline's last vertex."""
    first = np.cumsum(legs + 1) - legs - 1
    runs = -(-legs // size)
    which = np.repeat(np.arange(len(legs)), runs)
    start = first[which] + size * (np.arange(runs.sum()) - np.repeat(np.cumsum(runs) - runs, runs))
    return which, start, first + legs


def _run_vertices(
    xy: np.ndarray, start: np.ndarray, end: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The vertices start..end (both included) of each run, and the run of each."""
    count = end - start + 1
    run = np.repeat(np.arange(len(start)), count)
    at = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count - start, count)
    return xy[at], run


_EPS_M = 1e-6  # m: far beyond any rounding of a distance at a city's coordinates


_SHIFT_SLACK = 1e-6  # m: an envelope shifted by thousands of km rounds by under a nanometre


def _touch(tree: shapely.STRtree, polys: np.ndarray, reach: float) -> np.ndarray:
    """Per polygon: whether it comes within `reach` of a geometry in `tree` (touches one at 0).
    The candidates by envelope first, then one vectorized test of those pairs: cheaper than the
    tree's own predicate query, which prepares every small polygon it is given."""
    x0, y0, x1, y1 = shapely.bounds(polys).T
    at, part = tree.query(shapely.box(x0 - reach, y0 - reach, x1 + reach, y1 + reach))
    return _hits(polys, at, tree.geometries[part], reach)


def _hits(polys: np.ndarray, at: np.ndarray, near: np.ndarray, reach: float) -> np.ndarray:
    """Per polygon: whether one of the pairs (polys[at], near) comes within `reach` (touches)."""
    return _first_hits(at, len(polys), lambda pairs: _close(polys[at[pairs]], near[pairs], reach))


def _first_hits(at: np.ndarray, count: int, test: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Per polygon (of `count`): whether `test` holds for one of its pairs (polygon `at`; `test`
    takes pair indices). Each polygon's pairs in stages of 1, 2, 4, ... in their order, each stage
    only for those not hit yet: a polygon that touches the path mostly touches one of its first
    few candidates, and its other pairs go untested."""
    hit = np.zeros(count, dtype=bool)
    order = np.argsort(at, kind="stable")
    start = np.ones(len(at), dtype=bool)
    start[1:] = at[order][1:] != at[order][:-1]
    begin = np.flatnonzero(start)
    rank = np.empty(len(at), dtype=np.int64)
    rank[order] = np.arange(len(at)) - np.repeat(begin, np.diff(np.append(begin, len(at))))
    low = 0
    while low <= rank.max(initial=-1):
        pairs = np.flatnonzero((rank >= low) & (rank < 2 * low + 1) & ~hit[at])
        hit[at[pairs[test(pairs)]]] = True
        low = 2 * low + 1
    return hit


def _close(a: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray:
    """Pairwise: within `reach` (touching at 0; b first, which may be prepared)."""
    return shapely.dwithin(a, b, reach) if reach > 0 else shapely.intersects(b, a)


def _spaced_smallest(
    ok: np.ndarray, size: np.ndarray, ahead: np.ndarray, back: np.ndarray
) -> np.ndarray:
    """Of the vertices flagged `ok` (rings linked by `ahead` and `back`), as many as can go at
    once, smallest `size` first: none within two vertices of another (each ear's triangle stays
    as tested). Rounds of taking every candidate smaller than all others within two either
    side, then striking those beside a taken one, until none is left: a greedy maximal set in a
    few numpy passes over the candidates alone."""
    cand = np.flatnonzero(ok)
    rank = np.full(len(ok), len(cand), dtype=np.int64)
    rank[cand] = np.argsort(np.argsort(size[cand], kind="stable"), kind="stable")
    near = np.stack([back[back[cand]], back[cand], ahead[cand], ahead[ahead[cand]]], axis=1)
    left = ok.copy()
    drop = np.zeros(len(ok), dtype=bool)
    while left[cand].any():
        live = np.where(left, rank, len(cand))
        take = left[cand] & (live[cand][:, None] < live[near]).all(axis=1)
        drop[cand[take]] = True
        left[cand[take]] = False
        left[near[take]] = False
    return drop


_RUN_LEGS = 64  # legs of the longest runs of a path whose hulls _outlines_of tries first


def _outlines_of(paths: list[np.ndarray], distance: float, room: BaseGeometry) -> np.ndarray:
    """Per path: the largest polygon of the union of the buffers by `distance` of the convex
    hulls of runs of its legs, each run halved until its buffer lies in `room` or it is a single
    leg (whose hull buffer is the leg's own). Why not the buffer of the path: a zigzag of
    hundreds of legs costs GEOS ~10 ms and outlines every lane end, which the simplification
    then takes a dozen passes to fill; the runs' hulls cost a fraction of that and already fill
    what `room` allows. It still holds the path's buffer by `distance` and, where it reaches
    beyond that, lies in `room`. Every path's runs at once: one call a size, not one a path."""
    shapely.prepare(room)
    xy = np.concatenate(paths)
    which, start, last = _runs(np.array([len(p) - 1 for p in paths]), _RUN_LEGS)
    size, pieces, owner = _RUN_LEGS, [], []
    while len(start):
        end = np.minimum(start + size, last[which])
        coords, run = _run_vertices(xy, start, end)
        hull = shapely.convex_hull(shapely.linestrings(coords, indices=run))
        grown = shapely.buffer(
            hull, distance, quad_segs=_ARC_SEGS, join_style="mitre", mitre_limit=_MITRE_LIMIT
        )
        fine = end - start == 1  # a single leg: its hull's buffer is its own
        fine[~fine] = shapely.covers(room, grown[~fine])
        pieces.append(grown[fine])
        owner.append(which[fine])
        size //= 2
        more = ~fine & (start + size < end)
        start = np.concatenate([start[~fine], start[more] + size])
        which = np.concatenate([which[~fine], which[more]])
    return _largest_each(_union_each(np.concatenate(pieces), np.concatenate(owner), len(paths)))


def _union_each(polys: np.ndarray, owner: np.ndarray, groups: int) -> np.ndarray:
    """Per group: the union of the polygons it owns (one GEOS call over a table of them)."""
    order = np.argsort(owner, kind="stable")
    owner = owner[order]
    count = np.bincount(owner, minlength=groups)
    table = np.full((groups, max(count.max(), 1)), None, dtype=object)
    table[owner, np.arange(len(owner)) - (np.cumsum(count) - count)[owner]] = polys[order]
    return shapely.union_all(table, axis=1)


def _largest_each(geometries: np.ndarray) -> np.ndarray:
    """Per geometry: its largest polygon."""
    parts, of = shapely.get_parts(geometries, return_index=True)
    order = np.lexsort((-shapely.area(parts), of))
    first = np.ones(len(order), dtype=bool)
    first[1:] = of[order][1:] != of[order][:-1]
    return parts[order][first]


def sortie_fence(
    path: np.ndarray, room: BaseGeometry, obstacles: np.ndarray, clearance: float
) -> Fence | None:
    """The fence of one sortie (sortie_fences)."""
    return sortie_fences([path], room, obstacles, clearance)[0]


# Sorties fenced in one batch: the calls' overhead shared, the legs of only so many in memory at
# once (all 949 of the 4 km bench scene together took 385 MB more peak memory than one by one).
_BATCH_SORTIES = 64


def sortie_fences(
    paths: list[np.ndarray], room: BaseGeometry, obstacles: np.ndarray, clearance: float
) -> list[Fence | None]:
    """Per sortie that flies a path (local metres) through `room` (the area, plus an outside
    home's corridor, less the obstacles): its fence, or None where the path is not `clearance`
    clear.

    The path keeps `clearance` from obstacles and fence, so its buffer by (margin + clearance) / 2
    touches no obstacle: that buffer's outline, or one that also fills room the path encloses
    (_outlines_of), simplified between the path's buffer by the margin and `room`, is the
    inclusion polygon. ArduPilot breaches outside it (AC_PolyFence_loader::breached), so the
    whole sortie, takeoff and return included, stays the margin inside it. The outline's holes
    that hold obstacles (a block the sortie flies round) become exclusion polygons, simplified
    between those obstacles and the margin; obstacles outside the outline need none.
    margin = min(FENCE_MARGIN_M, 2/3 of the clearance) leaves room to simplify. All sorties at
    once: a few dozen numpy and GEOS calls a simplification pass, whatever their number."""
    # each sortie's fence is its own: batches, here or in worker processes, give the same
    done = map_batches(
        _batch_fences,
        batches(paths, _BATCH_SORTIES),
        (room, obstacles, clearance),
        _with_prepared,
    )
    return [fence for batch in done for fence in batch]


def _with_prepared(
    room: BaseGeometry, obstacles: np.ndarray, clearance: float
) -> tuple[BaseGeometry, np.ndarray, float]:
    """_batch_fences' shared arguments, the obstacles as prepared copies (once per process)."""
    return room, _prepared_copies(obstacles), clearance


def _prepared_copies(geometries: np.ndarray) -> np.ndarray:
    """Exact copies of geometries, prepared: GEOS tests a small polygon against a prepared one
    some times faster, and the caller's own stay unprepared (a prepared geometry takes another
    way through some GEOS calls)."""
    copies = shapely.from_wkb(shapely.to_wkb(geometries))
    shapely.prepare(copies)
    return copies


def _batch_fences(
    room: BaseGeometry, obstacles: np.ndarray, clearance: float, paths: list[np.ndarray]
) -> list[Fence | None]:
    """The fences of a batch of sorties (sortie_fences), `obstacles` prepared."""
    margin = min(FENCE_MARGIN_M, 2.0 * clearance / 3.0)
    flown = [i for i, p in enumerate(paths) if len(p) >= 2]
    fences: list[Fence | None] = [None] * len(paths)
    if margin <= 0 or not flown:
        return fences
    xy = np.concatenate([paths[i] for i in flown])
    sortie = np.repeat(np.arange(len(flown)), [len(paths[i]) for i in flown])
    lines = shapely.linestrings(xy, indices=sortie)
    reach = margin * _CHORD  # the path's margin, chords included: what the fence keeps off
    track = Paths.of([paths[i] for i in flown], reach)
    outline = _outlines_of([paths[i] for i in flown], (margin + clearance) / 2, room)
    sortie = np.arange(len(flown))
    inclusion = simplify_rings(outline, sortie, track, np.full(len(flown), room, dtype=object))
    holes, of = _holes(outline)
    # Grown within the clearance of the hole, and off the path's margin by exact distances to its
    # legs: no buffer of the path to build, and no chord of one to slip through.
    held = np.unique(shapely.STRtree(obstacles).query(holes, predicate="intersects")[0])
    beside = shapely.buffer(holes[held], clearance)
    blocks = Owned.of(obstacles)
    exclusion = simplify_rings(holes[held], of[held], blocks, beside, track)
    apart = np.split(exclusion, np.searchsorted(of[held], sortie[1:]))  # of[held] is sorted
    keeps = _keep_rules(inclusion, exclusion, of[held], lines, reach, obstacles)
    for k, i in enumerate(flown):
        fences[i] = Fence((inclusion[k],), tuple(apart[k])) if keeps[k] else None
    return fences


def _holes(polygons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The polygons' holes as polygons, and the polygon each is a hole of."""
    count = shapely.get_num_interior_rings(polygons)
    of = np.repeat(np.arange(len(polygons)), count)
    nth = np.arange(len(of)) - np.repeat(np.cumsum(count) - count, count)
    return shapely.polygons(shapely.get_interior_ring(polygons[of], nth)), of


def _keep_rules(
    inclusion: np.ndarray,
    exclusion: np.ndarray,
    of: np.ndarray,
    lines: np.ndarray,
    reach: float,
    obstacles: np.ndarray,
) -> np.ndarray:
    """Per sortie (its inclusion polygon, the exclusion polygons it owns by `of`, its path in
    `lines`): every polygon valid, everything within `reach` of the path inside the inclusion
    and off every exclusion, and every obstacle that reaches into the inclusion covered by an
    exclusion. Distances to the path itself, not to a polygon round it: exact, and no buffer of
    the whole path to build. Each rule tested only where the ones before it hold (GEOS may
    refuse an invalid polygon), every sortie's in one call."""
    ok = shapely.is_valid(inclusion)
    np.logical_and.at(ok, of, shapely.is_valid(exclusion))
    ok[ok] = shapely.covers(inclusion[ok], lines[ok])
    ok[ok] = shapely.distance(shapely.get_exterior_ring(inclusion[ok]), lines[ok]) >= reach
    mine = ok[of]
    excluded = _union_each(exclusion[mine], of[mine], len(inclusion))
    ok[ok] = ~shapely.dwithin(excluded[ok], lines[ok], reach)
    at = np.flatnonzero(ok)
    near, obstacle = shapely.STRtree(obstacles).query(inclusion[at])  # envelopes that meet
    inside = shapely.intersects(obstacles[obstacle], inclusion[at[near]])
    bare = ~shapely.covers(excluded[at[near[inside]]], obstacles[obstacle[inside]])
    ok[at[near[inside][bare]]] = False
    return ok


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

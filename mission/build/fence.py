"""The geofence: the area as inclusion polygon(s), the obstacles as exclusion polygons, made to fit
the autopilot's fence storage.

Why: a real street map has hundreds of building vertices, and an autopilot stores a few dozen;
a fence it refuses at upload protects nothing. Exclusion polygons are merged and simplified
outward only: each one still covers its obstacles, reaches at most `margin` m beyond them, and
keeps `margin` m from the path the vehicle flies, so the fence never stands on the mission.
"""

from __future__ import annotations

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


def _outlines(obstacles: list[Polygon], grow: float, keep_clear: BaseGeometry | None,
              gap: float) -> list[Polygon]:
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
        return np.ones(len(polys), bool) if keep_clear is None else ~shapely.dwithin(
            polys, keep_clear, gap)

    simple = shapely.simplify(merged, 0.99 * third, preserve_topology=True)
    candidate = np.where(covering(simple), simple, merged)
    if grow > 0:  # fewer vertices still: the oriented bounding box or hull, if within `grow`
        reach = shapely.get_parts(shapely.union_all(shapely.buffer(obs, grow * (1 + 1e-9))))
        inside, part = shapely.STRtree(reach).query(
            shapely.point_on_surface(candidate), predicate="within")
        near = np.zeros(len(candidate), dtype=np.int64)
        near[inside] = part
        for shape in (shapely.convex_hull, shapely.minimum_rotated_rectangle):
            box = shape(candidate)
            fits = shapely.covers(reach[near], box) & clear(box) & (shapely.get_type_id(box) == 3)
            candidate = np.where(fits, box, candidate)
    own = np.bincount(label, shapely.get_num_coordinates(obs), len(merged))
    ok = covering(candidate) & clear(candidate) & (shapely.get_num_coordinates(candidate) < own)
    return [*candidate[ok], *obs[~ok[label]]]


def _hulls(polygons: tuple[Polygon, ...], keep_clear: BaseGeometry, gap: float) -> list[Polygon]:
    """Polygons that overlap or touch replaced by the convex hull of their union, again and again,
    wherever that hull keeps `gap` from `keep_clear`; elsewhere they stay as they are."""
    polys = np.array(polygons, dtype=object)
    while True:
        parts = shapely.get_parts(shapely.union_all(polys))  # holes kept: a hole may hold the path
        hulls = shapely.convex_hull(parts)
        clear = ~shapely.dwithin(hulls, keep_clear, gap) & (shapely.get_type_id(hulls) == 3)
        at, part = shapely.STRtree(parts).query(shapely.point_on_surface(polys), predicate="within")
        label = np.empty(len(polys), dtype=np.int64)
        label[at] = part
        step = np.concatenate([hulls[clear], polys[~clear[label]]])
        if len(step) == len(polys) and shapely.area(step).sum() <= shapely.area(polys).sum() * (1 + 1e-12):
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
    for share in _GROWTH if near else ():
        fence = min(fence, Fence(inclusion, tuple(_outlines(near, share * margin, keep_clear, margin))),
                    key=lambda f: f.cost(capacity))
        if fence.cost(capacity) <= capacity.vertices:
            return fence
    if keep_clear is not None and near:  # the flown path bounds the fence, not the obstacles
        fence = min(fence, Fence(inclusion, tuple(_hulls(fence.exclusion, keep_clear, margin))),
                    key=lambda f: f.cost(capacity))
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

    return tuple([ring(p, True) for p in fence.inclusion] + [ring(p, False) for p in fence.exclusion])


# How far a merged exclusion polygon may reach beyond its obstacles, and how far any changed one
# keeps from the flown path (near the path, obstacles stay as they are). Placeholder until
# --clearance lands: then the clearance, or a fraction of it.
FENCE_MARGIN_M = 2.0  # ArduPilot FENCE_MARGIN default (libraries/AC_Fence/AC_Fence.h)


def mission_fence(
    ws: Workspace,
    frame: LocalFrame,
    firmware: str,
    paths: list[np.ndarray],
    corridor: BaseGeometry | None = None,
) -> tuple[FencePolygon, ...]:
    """The fence of a plan whose sorties fly `paths` (local metres), fitted to the firmware's
    storage without coming onto those paths. An outside home's `corridor` is merged into the
    area's polygon: ArduPilot breaches outside any one inclusion polygon
    (AC_PolyFence_loader::breached, intersection unless FENCE_OPTIONS bit 1)."""
    flown = shapely.multilinestrings([shapely.linestrings(p) for p in paths if len(p) > 1])
    capacity = FIRMWARES[firmware].fence_storage
    inside = ws.area if corridor is None else shapely.union(ws.area, corridor)
    fence = fit_fence(inside, list(ws.obstacles), capacity.vertices, FENCE_MARGIN_M, flown,
                      capacity.per_polygon, ws.source)
    return fence_polygons(fence, frame)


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

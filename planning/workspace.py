"""The scene in local metres: what every planning stage reads.

A clearance M grows every obstacle and shrinks the area by M before anything is decomposed, so
each later stage that keeps to `free` (cells, local patterns, simplification, transits) keeps at
least M from the obstacles and from the fence. The original area and obstacles stay for what is
measured against the real world: useful nodes, the geofence, the achieved clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import Scene

# Segments per quarter circle of the grown obstacles' rounded corners.
QUAD_SEGS = 16
# Shapely puts a buffer's arc vertices on the circle, so its chords come closer than the
# distance; buffering by M / cos(half a segment's angle) puts the chords at M instead.
_CHORD = 1.0 / math.cos(math.pi / (4 * QUAD_SEGS))
# Autopilots store a waypoint's lat/lon as integers of 1e-7 degrees (MISSION_ITEM_INT), about
# 1.1 cm: the margin gets that much more, so a rounded waypoint still keeps the clearance.
QUANTUM_M = 0.011


def offset(geometry: shapely.Geometry, distance: float) -> shapely.Geometry:
    """Grow (distance > 0) or shrink a geometry so that the result keeps at least |distance|
    from the original boundary everywhere, waypoint rounding included; 0: unchanged."""
    if distance == 0:
        return geometry
    grow = abs(distance) * _CHORD + QUANTUM_M
    return shapely.buffer(geometry, math.copysign(grow, distance), quad_segs=QUAD_SEGS)


@dataclass(frozen=True)
class Workspace:
    """Configuration space C (the area) and its obstacles, in metres of one local frame.

    `area` and `obstacles` are the scene's own; `planning_area`, `grown`, `obstacle_union` and
    `free` (C_free) are those of the planner, `clearance` metres away from them.
    """

    area: Polygon | MultiPolygon
    obstacles: np.ndarray  # 1-D object array of shapely Polygons
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) x, y
    home: tuple[float, float] | None = None
    source: str = ""
    clearance: float = 0.0  # metres kept from every obstacle and from the area boundary

    def __post_init__(self) -> None:
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise InputError(f"{self.source}: clearance {self.clearance} m must be >= 0")

    @classmethod
    def from_scene(cls, scene: Scene, frame: LocalFrame, clearance: float = 0.0) -> "Workspace":
        """Project a WGS84 scene into the frame; refuse a home inside the clearance margin."""
        obstacles = np.array([frame.geometry_to_local(o) for o in scene.obstacles], dtype=object)
        nodes = np.column_stack(frame.to_local(scene.nodes[:, 0], scene.nodes[:, 1])).reshape(-1, 2)
        home = None
        if scene.home is not None:
            hx, hy = frame.to_local(np.array([scene.home[0]]), np.array([scene.home[1]]))
            home = (float(hx[0]), float(hy[0]))
        area = frame.geometry_to_local(scene.area)
        ws = cls(area, obstacles, nodes, home, scene.source, float(clearance))
        ws.check_home()
        return ws

    def check_home(self) -> None:
        """A home in C but within the clearance of an obstacle or the fence cannot start a
        mission that keeps the clearance (a home outside C is the transits' business)."""
        if self.home is None or self.clearance <= 0:
            return
        pt = shapely.points(self.home)
        if not shapely.covers(self.scene_free, pt) or shapely.covers(self.free, pt):
            return
        gap = min(
            float(shapely.distance(pt, self.area.boundary)),
            float(shapely.distance(pt, self.obstacle_union_original))
            if len(self.obstacles)
            else math.inf,
        )
        raise InputError(
            f"{self.source}: home is {gap:.1f} m from an obstacle or the area boundary, inside "
            f"the clearance of {self.clearance:g} m; move home or lower --clearance"
        )

    @cached_property
    def planning_area(self) -> Polygon | MultiPolygon:
        """The area shrunk by the clearance: what the cells decompose."""
        return offset(self.area, -self.clearance)

    @cached_property
    def grown(self) -> np.ndarray:
        """Every obstacle grown by the clearance (the obstacles themselves at clearance 0)."""
        if self.clearance == 0 or len(self.obstacles) == 0:
            return self.obstacles
        return np.asarray(offset(self.obstacles, self.clearance), dtype=object)

    @cached_property
    def obstacle_union(self) -> Polygon | MultiPolygon:
        """C_obst (grown by the clearance) inside and around C, prepared for fast predicates."""
        return _prepared(_union(self.grown))

    @cached_property
    def free(self) -> Polygon | MultiPolygon:
        """C_free = the planning area minus the grown obstacles, prepared."""
        return _prepared(shapely.difference(self.planning_area, self.obstacle_union))

    @cached_property
    def obstacle_union_original(self) -> Polygon | MultiPolygon:
        """The scene's own obstacles, unioned and prepared (for measurements)."""
        return self.obstacle_union if self.clearance == 0 else _prepared(_union(self.obstacles))

    @cached_property
    def scene_free(self) -> Polygon | MultiPolygon:
        """The area minus the scene's own obstacles: where a sensor node is useful."""
        if self.clearance == 0:
            return self.free
        return _prepared(shapely.difference(self.area, self.obstacle_union_original))


def _union(polygons: np.ndarray) -> Polygon | MultiPolygon:
    return shapely.union_all(polygons) if len(polygons) else Polygon()


def _prepared(geometry: shapely.Geometry) -> shapely.Geometry:
    shapely.prepare(geometry)
    return geometry

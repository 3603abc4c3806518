"""The scene in local metres: what every planning stage reads."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from geo.frame import LocalFrame
from geo.scene import Scene


@dataclass(frozen=True)
class Workspace:
    """Configuration space C (the area) and its obstacles, in metres of one local frame."""

    area: Polygon | MultiPolygon
    obstacles: np.ndarray  # 1-D object array of shapely Polygons
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) x, y
    home: tuple[float, float] | None = None
    source: str = ""

    @classmethod
    def from_scene(cls, scene: Scene, frame: LocalFrame) -> "Workspace":
        """Project a WGS84 scene into the frame."""
        obstacles = np.array([frame.geometry_to_local(o) for o in scene.obstacles], dtype=object)
        nodes = np.column_stack(frame.to_local(scene.nodes[:, 0], scene.nodes[:, 1])).reshape(-1, 2)
        home = None
        if scene.home is not None:
            hx, hy = frame.to_local(np.array([scene.home[0]]), np.array([scene.home[1]]))
            home = (float(hx[0]), float(hy[0]))
        return cls(frame.geometry_to_local(scene.area), obstacles, nodes, home, scene.source)

    @cached_property
    def obstacle_union(self) -> Polygon | MultiPolygon:
        """C_obst inside and around C, prepared for fast predicates."""
        union = shapely.union_all(self.obstacles) if len(self.obstacles) else Polygon()
        shapely.prepare(union)
        return union

    @cached_property
    def free(self) -> Polygon | MultiPolygon:
        """C_free = C minus the obstacles, prepared."""
        free = shapely.difference(self.area, self.obstacle_union)
        shapely.prepare(free)
        return free

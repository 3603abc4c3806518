"""Build small GeoJSON scenes in a local metric frame for tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import mapping
from shapely.geometry.base import BaseGeometry

from geo.frame import LocalFrame


def feature(geom: dict[str, Any] | BaseGeometry, **props: Any) -> dict[str, Any]:
    g = mapping(geom) if isinstance(geom, BaseGeometry) else geom
    return {"type": "Feature", "properties": props, "geometry": json.loads(json.dumps(g))}


def to_wgs84(frame: LocalFrame, geom: BaseGeometry) -> BaseGeometry:
    return frame.geometry_to_wgs84(geom)


def write_scene(
    path: Path,
    area: BaseGeometry,
    obstacles: list[BaseGeometry] = (),
    nodes: np.ndarray | None = None,
    lat0: float = 36.0,
    lon0: float = 120.12,
) -> Path:
    """Write area/obstacles/nodes given in metres as a WGS84 FeatureCollection.

    The area's centroid is placed at (lat0, lon0), so the file read back projects onto the same
    axes (frames centred elsewhere are rotated by the convergence of meridians).
    """
    frame = LocalFrame(lat0, lon0)
    c = area.centroid
    area = shapely.affinity.translate(area, -c.x, -c.y)
    obstacles = [shapely.affinity.translate(o, -c.x, -c.y) for o in obstacles]
    if nodes is not None:
        nodes = np.asarray(nodes, dtype=float) - [c.x, c.y]
    feats = [feature(frame.geometry_to_wgs84(area), role="area")]
    feats += [feature(frame.geometry_to_wgs84(o), role="obstacle") for o in obstacles]
    if nodes is not None:
        lon, lat = frame.to_wgs84(nodes[:, 0], nodes[:, 1])
        feats += [
            feature({"type": "Point", "coordinates": [float(a), float(b)]}, role="node", id=i)
            for i, (a, b) in enumerate(zip(lon, lat))
        ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path

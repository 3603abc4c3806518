"""Scene: the deployment area, obstacles, sensor nodes and home, read from GeoJSON (WGS84).

Everything a user can get wrong is checked here, before any planning, so that a bad file gives one
line naming the file, the feature and the problem. Exports (OpenStreetMap, Overture, geojson.io)
are read as they come: features with no role that are not polygons (markers, roads) are left out,
with a one-line count in Scene.repairs, and a file with no roles whose largest polygon encloses all
the others reads as area plus obstacles.  Geometries stay in lon/lat; longitudes are
unwrapped (continuous across the antimeridian, possibly beyond 180) so shapely sees the true shape.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry

from geo.errors import InputError, parse_json, read_text
from geo.frame import LocalFrame

ROLES = ("area", "obstacle", "node", "home")
_WGS84_NAMES = {
    "urn:ogc:def:crs:ogc:1.3:crs84",
    "urn:ogc:def:crs:ogc::crs84",
    "crs84",
    "ogc:crs84",
    "epsg:4326",
    "urn:ogc:def:crs:epsg::4326",
    "urn:ogc:def:crs:epsg:4326",
    "http://www.opengis.net/def/crs/ogc/1.3/crs84",
    "http://www.opengis.net/def/crs/epsg/0/4326",
}


@dataclass(frozen=True)
class Scene:
    """A deployment area C with its obstacles, nodes and home point, in WGS84 lon/lat."""

    source: str
    area: Polygon | MultiPolygon
    obstacles: tuple[Polygon, ...]
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    node_ids: tuple[Any, ...] = ()
    home: tuple[float, float] | None = None
    home_amsl: float | None = None  # m, the home Point's third coordinate (RFC 7946 altitude)
    repairs: tuple[str, ...] = ()

    def frame(self, rotation: float = 0.0) -> LocalFrame:
        """The local metric frame centred on the area, its x axis `rotation` degrees
        counter-clockwise from east (the grid's rows, --grid-angle)."""
        return LocalFrame.centred_on(self.area, rotation)


@dataclass
class _Feature:
    """One parsed feature: where it came from, its role and its lon/lat geometry."""

    where: str
    role: str | None
    kind: str
    coords: Any
    props: dict[str, Any]


def _fail(where: str, what: str) -> InputError:
    return InputError(f"{where}: {what}")


def _read_json(path: Path) -> Any:
    return parse_json(read_text(path, "JSON"), str(path), "JSON")


def _check_crs(path: Path, doc: dict[str, Any]) -> None:
    crs = doc.get("crs")
    if crs is None:
        return
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not isinstance(name, str):
        raise InputError(
            f"{path}: malformed crs member {crs!r:.60}: RFC 7946 drops it; the 2008 form is "
            '{"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}'
        )
    if name.strip().lower() not in _WGS84_NAMES:
        raise InputError(
            f"{path}: crs {name or crs!r} is not WGS84: GeoJSON must be in WGS84 lon/lat "
            "(RFC 7946); reproject it, e.g. ogr2ogr -t_srs EPSG:4326"
        )


def _features(path: Path) -> list[_Feature]:
    doc = _read_json(path)
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        kind = doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        raise InputError(f"{path}: not a GeoJSON FeatureCollection (type is {kind!r})")
    _check_crs(path, doc)
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise InputError(f"{path}: FeatureCollection has no 'features' list")
    out = []
    for i, f in enumerate(feats):
        where = f"{path}: feature {i}"
        if not isinstance(f, dict) or not isinstance(f.get("geometry", {}), (dict, type(None))):
            raise _fail(where, "has no geometry object")
        props = f.get("properties") or {}
        if not isinstance(props, dict):
            raise _fail(where, "properties is not an object")
        role = props.get("role")
        if role is not None and role not in ROLES:
            raise _fail(where, f"unknown role {role!r} (expected one of {', '.join(ROLES)})")
        if isinstance(props.get("name"), str) and props["name"]:
            where += f" ({props['name']})"
        g = f.get("geometry")
        if g is None and role is not None:
            raise _fail(where, f"has role {role!r} but no geometry")
        g = g or {"type": "null geometry"}  # RFC 7946 allows it; left out like a marker
        out.append(_Feature(where, role, str(g.get("type")), g.get("coordinates"), props))
    return out


def _position(where: str, p: Any) -> tuple[float, float]:
    if not isinstance(p, (list, tuple)) or len(p) < 2:
        raise _fail(where, f"position {p!r} is not [lon, lat]")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p[:2]):
        raise _fail(
            where, f"position {p!r:.60} is not numeric (JSON numbers, not strings or booleans)"
        )
    try:
        lon, lat = float(p[0]), float(p[1])
    except OverflowError:  # an integer of hundreds of digits
        raise _fail(where, f"position {p!r:.60}... has a number too large for a float") from None
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise _fail(where, f"position {p!r} is not finite (NaN or infinity)")
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise _fail(where, f"position {p!r} is out of range (lon -180..180, lat -90..90)")
    return lon, lat


def _rings(where: str, coords: Any) -> list[np.ndarray]:
    if not isinstance(coords, list) or not coords:
        raise _fail(where, "polygon has no rings")
    rings = []
    for k, ring in enumerate(coords):
        label = "exterior ring" if k == 0 else f"hole {k}"
        if not isinstance(ring, list) or len(ring) < 4:
            n = len(ring) if isinstance(ring, list) else 0
            raise _fail(where, f"{label} has {n} positions; a ring needs at least 4")
        pts = np.array([_position(where, p) for p in ring])
        if not np.array_equal(pts[0], pts[-1]):
            raise _fail(where, f"{label} is not closed (first and last positions differ)")
        rings.append(pts)
    return rings


def _polygons(f: _Feature) -> list[list[np.ndarray]]:
    """A Polygon or MultiPolygon feature as a list of polygons, each a list of rings."""
    if f.kind == "Polygon":
        return [_rings(f.where, f.coords)]
    if f.kind == "MultiPolygon":
        if not isinstance(f.coords, list) or not f.coords:
            raise _fail(f.where, "MultiPolygon has no polygons")
        return [_rings(f.where, c) for c in f.coords]
    raise _fail(f.where, f"a {f.role or 'polygon'} must be a Polygon or MultiPolygon, not {f.kind}")


def _point(f: _Feature) -> tuple[float, float]:
    if f.kind != "Point":
        raise _fail(f.where, f"a {f.role} must be a Point, not {f.kind}")
    return _position(f.where, f.coords)


def _altitude(f: _Feature) -> float | None:
    """A Point's optional third coordinate, the home altitude in metres AMSL. RFC 7946 (3.1.1)
    defines it over the WGS84 ellipsoid; map tools that write one write a terrain elevation,
    which is AMSL, and AMSL is what plannedHomePosition and .waypoints line 0 hold."""
    if len(f.coords) < 3:
        return None
    try:
        alt = float(f.coords[2])
    except (TypeError, ValueError):
        raise _fail(f.where, f"altitude {f.coords[2]!r} is not numeric") from None
    if not math.isfinite(alt):
        raise _fail(f.where, f"altitude {f.coords[2]!r} is not finite (NaN or infinity)")
    return alt


def _to_shapely(
    where: str, polys: list[list[np.ndarray]], unwrap: bool, fix: bool, repairs: list[str]
) -> Polygon | MultiPolygon:
    def ring(r: np.ndarray) -> np.ndarray:
        return np.column_stack([_unwrap_lon(r[:, 0], unwrap), r[:, 1]])

    parts = [Polygon(ring(rs[0]), [ring(h) for h in rs[1:]]) for rs in polys]
    geom: Polygon | MultiPolygon = parts[0] if len(parts) == 1 else MultiPolygon(parts)
    if geom.is_valid:
        return geom
    reason = shapely.is_valid_reason(geom)
    if not fix:
        raise _fail(where, f"invalid polygon: {reason} (use --fix-geometry to repair it)")
    fixed = _polygonal(shapely.make_valid(geom))
    if fixed.is_empty:
        raise _fail(where, f"invalid polygon ({reason}) has no area left after repair")
    repairs.append(
        f"{where}: repaired ({reason}); {len(parts)} -> {len(_parts(fixed))} polygon(s), "
        f"area {geom.area:.3g} -> {fixed.area:.3g} square degrees"
    )
    return fixed


def _polygonal(g: BaseGeometry) -> Polygon | MultiPolygon:
    """Keep only the polygonal parts of make_valid's output."""
    polys = [p for p in _parts(g) if isinstance(p, Polygon) and not p.is_empty]
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def _parts(g: BaseGeometry) -> list[BaseGeometry]:
    return list(g.geoms) if hasattr(g, "geoms") else [g]


def _unwrap_lon(lon: Any, unwrap: bool) -> Any:
    """Longitudes west of 0 continued past 180 when the scene crosses the antimeridian."""
    return np.where(lon < 0.0, lon + 360.0, lon) if unwrap else lon


def _as_float(value: int | float) -> float:
    """A JSON number as a float; an integer too large for one is infinite (refused later)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _unwrap_needed(features: Sequence[_Feature]) -> bool:
    lons: list[float] = []
    todo = [f.coords for f in features]  # a stack, not recursion: any nesting depth is read
    while todo:
        c = todo.pop()
        if isinstance(c, list) and c and type(c[0]) in (int, float):
            lons.append(_as_float(c[0]))
        elif isinstance(c, list):
            todo.extend(c)
    finite = [x for x in lons if math.isfinite(x)]
    return bool(finite) and max(finite) - min(finite) > 180.0


def _bounds_area(geoms: Sequence[BaseGeometry], margin: float, unwrap: bool) -> Polygon:
    """The bounding box of all inputs in the local frame, grown by margin metres, in lon/lat
    (unwrapped like the inputs: to_wgs84 wraps into [-180, 180))."""
    everything = shapely.union_all([g.envelope for g in geoms])
    frame = LocalFrame.centred_on(everything.envelope)
    x0, y0, x1, y1 = frame.geometry_to_local(everything).bounds
    local = box(x0 - margin, y0 - margin, x1 + margin, y1 + margin)
    return shapely.transform(
        frame.geometry_to_wgs84(local),
        lambda xy: np.column_stack([_unwrap_lon(xy[:, 0], unwrap), xy[:, 1]]),
    )


_POLYGONAL = ("Polygon", "MultiPolygon")


def _left_out(path: Path, features: Sequence[_Feature]) -> list[str]:
    """One line counting the features left out of a file, by geometry type."""
    if not features:
        return []
    kinds: dict[str, int] = {}
    for f in features:
        kinds[f.kind] = kinds.get(f.kind, 0) + 1
    counts = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    n = len(features)
    return [f"{path}: left out {n} feature(s) that are no area, obstacle, node or home ({counts})"]


def _enclosing(polys: Sequence[_Feature], shapes: dict[int, BaseGeometry]) -> _Feature | None:
    """The one polygon that encloses every other, larger than each (a field drawn around its
    buildings), if there is one."""
    big = max(polys, key=lambda f: shapes[id(f)].area)
    outer = shapes[id(big)]
    others = [shapes[id(f)] for f in polys if f is not big]
    if all(outer.contains(o) and outer.area > o.area for o in others):
        return big
    return None


# A home farther than this from the area is a wrong coordinate (lat / lon swapped, another site),
# not a launch point: the beacon would fly that far out and back on every sortie.
MAX_HOME_DISTANCE_M = 1000.0


def _check_home(
    where: str,
    home: tuple[float, float],
    area: Polygon | MultiPolygon,
    obstacles: Sequence[Polygon],
    obstacle_where: Sequence[str],
) -> None:
    """Refuse a home inside an obstacle or far from the area, naming both features."""
    point = shapely.Point(home)
    inside = [w for o, w in zip(obstacles, obstacle_where) if o.contains(point)]
    if inside:
        same_file = where.split(": ")[0] + ": "
        raise _fail(
            where, f"the home point lies inside {inside[0].removeprefix(same_file)}; move it"
        )
    frame = LocalFrame.centred_on(area)
    gap = float(shapely.distance(frame.geometry_to_local(area), frame.geometry_to_local(point)))
    if gap > MAX_HOME_DISTANCE_M:
        raise _fail(
            where,
            f"the home point is {gap / 1000:.1f} km from the area (at most "
            f"{MAX_HOME_DISTANCE_M / 1000:g} km); check its coordinates (lon, lat order)",
        )


def load_scene(
    path: str | Path,
    obstacle_files: Sequence[str | Path] = (),
    area_from_bounds: float | None = None,
    fix_geometry: bool = False,
) -> Scene:
    """Read and validate a scene; raise InputError with one line on anything wrong."""
    path = Path(path)
    main = _features(path)
    files = [(Path(p), _features(Path(p))) for p in obstacle_files]
    extra = [f for _, fs in files for f in fs if f.kind in _POLYGONAL]
    unwrap = _unwrap_needed(main + extra)
    repairs: list[str] = []
    shapes: dict[int, BaseGeometry] = {}

    def shape(f: _Feature) -> Polygon | MultiPolygon:
        if id(f) not in shapes:
            shapes[id(f)] = _to_shapely(f.where, _polygons(f), unwrap, fix_geometry, repairs)
        return shapes[id(f)]

    areas = [f for f in main if f.role == "area"]
    labelled = any(f.role is not None for f in main)
    unlabelled_polys = [f for f in main if f.role is None and f.kind in _POLYGONAL]
    for p, fs in files:
        repairs += _left_out(p, [f for f in fs if f.kind not in _POLYGONAL])
    # Points with no role are sensor nodes, except in an obstacle export (--area-from-bounds).
    points_used = not labelled and area_from_bounds is None
    stray = [
        f
        for f in main
        if f.role is None and f.kind not in _POLYGONAL and not (points_used and f.kind == "Point")
    ]
    repairs += _left_out(path, stray)
    obstacles_f = [f for f in main if f.role == "obstacle"] + extra
    outer = None
    if not labelled and len(unlabelled_polys) > 1:
        for f in unlabelled_polys:
            shape(f)
        outer = _enclosing(unlabelled_polys, shapes)
    if outer is not None:
        unlabelled_polys.remove(outer)
        use = "the area"
        if area_from_bounds is not None:
            use = "no obstacle (--area-from-bounds makes the area)"
        repairs.append(
            f"{outer.where}: no roles; this polygon encloses the {len(unlabelled_polys)} others, "
            f"so it is {use} and they are obstacles"
        )
    if area_from_bounds is not None:
        if area_from_bounds < 0 or not math.isfinite(area_from_bounds):
            raise InputError(f"{path}: --area-from-bounds must be a margin >= 0 m")
        if areas:
            raise _fail(areas[0].where, "has role 'area' but --area-from-bounds makes the area")
        obstacles_f = obstacles_f + unlabelled_polys
        if not obstacles_f:
            raise InputError(f"{path}: --area-from-bounds needs at least one polygon")
    elif outer is not None:
        areas = [outer]
        obstacles_f = obstacles_f + unlabelled_polys
    elif not labelled and len(unlabelled_polys) == 1:
        areas = unlabelled_polys
    elif not labelled and len(unlabelled_polys) > 1:
        raise InputError(
            f"{path}: {len(unlabelled_polys)} polygons and no 'role' properties, and none encloses "
            "the others: say which is the area (role: area), or use --area-from-bounds M to take "
            "their bounding box"
        )
    if area_from_bounds is None and not areas:
        raise InputError(f"{path}: no deployment area (a Polygon feature with role 'area')")
    if len(areas) > 1:
        raise _fail(areas[1].where, f"is a second area (the first is {areas[0].where})")

    obstacles: list[Polygon] = []
    obstacle_where: list[str] = []
    for f in obstacles_f:
        # Obstacles are solid (the paper's assumption 3): a courtyard cannot be reached anyway.
        solid = [Polygon(p.exterior) for p in _parts(shape(f))]
        obstacles.extend(solid)
        obstacle_where += [f.where] * len(solid)
    if area_from_bounds is not None:
        inputs = obstacles + ([shape(outer)] if outer is not None else [])
        area: Polygon | MultiPolygon = _bounds_area(inputs, area_from_bounds, unwrap)
    else:
        raw_area = shape(areas[0])
        shells = [Polygon(p.exterior) for p in _parts(raw_area)]
        obstacles.extend(Polygon(h) for p in _parts(raw_area) for h in p.interiors)
        area = shells[0] if len(shells) == 1 else MultiPolygon(shells)

    nodes, ids, homes, home_alts = [], [], [], []
    for i, f in enumerate(main):
        if f.role == "node" or (f.role is None and f.kind == "Point" and points_used):
            lon, lat = _point(f)
            nodes.append((float(_unwrap_lon(lon, unwrap)), lat))
            ids.append(f.props.get("id", i))
        elif f.role == "home":
            lon, lat = _point(f)
            homes.append((float(_unwrap_lon(lon, unwrap)), lat))
            home_where = f.where
            home_alts.append(_altitude(f))
    if len(homes) > 1:
        raise InputError(f"{path}: {len(homes)} home points; give at most one")
    if homes:
        _check_home(home_where, homes[0], area, obstacles, obstacle_where)
    return Scene(
        source=str(path),
        area=area,
        obstacles=tuple(obstacles),
        nodes=np.array(nodes, dtype=float).reshape(-1, 2),
        node_ids=tuple(ids),
        home=homes[0] if homes else None,
        home_amsl=home_alts[0] if home_alts else None,
        repairs=tuple(repairs),
    )

"""The whole picture of a plan as GeoJSON (RFC 7946, lon/lat), for any GIS viewer.

The layers `plan --map` draws (mission.render.picture), one Feature each with a `kind`: area,
obstacle, clearance, fence, cell (with its state), graph, global (the global trajectory),
backtrack, first and last (cells of the global trajectory), complete (the complete
trajectory), path (one per sortie, home to home), beacon (each virtual beacon), home and node
(useful and localized flags). path and beacon also keep the `role` earlier versions wrote. A
layer with nothing in it (no backtrack, no clearance) has no feature: every geometry is valid
and not empty.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import mapping

from geo.frame import LocalFrame
from mission.render.picture import Picture


def _lonlat(frame: LocalFrame, xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    return np.column_stack([lon, lat])


def _feature(kind: str, geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "properties": {"kind": kind, **props}, "geometry": geometry}


def _shape(frame: LocalFrame, geometry: shapely.Geometry) -> dict[str, Any]:
    return mapping(frame.geometry_to_wgs84(geometry))


def _points(
    kind: str, frame: LocalFrame, xy: np.ndarray, props: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    return [
        _feature(kind, {"type": "Point", "coordinates": c}, **p)
        for c, p in zip(_lonlat(frame, xy).tolist(), props)
    ]


def _lines(frame: LocalFrame, segments: np.ndarray) -> dict[str, Any]:
    """(k, 2, 2) segments as one MultiLineString."""
    coords = _lonlat(frame, segments.reshape(-1, 2)).reshape(-1, 2, 2)
    return {"type": "MultiLineString", "coordinates": coords.tolist()}


def _line(frame: LocalFrame, points: np.ndarray) -> dict[str, Any]:
    """A LineString; a Point for a single point (a global trajectory of one cell)."""
    coords = _lonlat(frame, points).tolist()
    if len(coords) == 1:
        return {"type": "Point", "coordinates": coords[0]}
    return {"type": "LineString", "coordinates": coords}


def _cells(frame: LocalFrame, pic: Picture) -> list[dict[str, Any]]:
    """Every cell as a Polygon, all corners projected in one call."""
    out = []
    for state, corners in pic.cells.items():
        closed = np.concatenate([corners, corners[:, :1]], axis=1)  # (k, 5, 2) rings
        rings = _lonlat(frame, closed.reshape(-1, 2)).reshape(-1, 5, 2).tolist()
        out += [
            _feature("cell", {"type": "Polygon", "coordinates": [r]}, state=state) for r in rings
        ]
    return out


def picture_document(
    frame: LocalFrame, pic: Picture, props: Sequence[dict[str, Any]]
) -> dict[str, Any]:
    """The FeatureCollection of a picture; `props` are each sortie's figures for its path."""
    features = [_feature("area", _shape(frame, pic.area))]
    features += [
        _feature("obstacle", _shape(frame, o), index=i) for i, o in enumerate(pic.obstacles)
    ]
    if not pic.clearance.is_empty:
        features.append(_feature("clearance", _shape(frame, pic.clearance), metres=pic.clearance_m))
    features += [
        _feature(
            "fence",
            _shape(frame, shapely.Polygon(f.vertices)),
            inclusion=f.inclusion,
            sorties=list(f.sorties),
        )
        for f in pic.fence
    ]
    features += _cells(frame, pic)
    if len(pic.edges):
        features.append(_feature("graph", _lines(frame, pic.edges)))
    moves = pic.moves
    features.append(
        _feature("global", _line(frame, pic.walk), backtracks=int(pic.backtracks.sum()))
    )
    if pic.backtracks.any():
        features.append(_feature("backtrack", _lines(frame, moves[pic.backtracks])))
    features += _points("first", frame, pic.walk[:1], [{}])
    features += _points("last", frame, pic.walk[-1:], [{}])
    features.append(_feature("complete", _line(frame, pic.complete)))
    for k, (path, extra) in enumerate(zip(pic.paths, props), start=1):
        features.append(_feature("path", _line(frame, path), role="path", sortie=k, **extra))
    features += _points(
        "beacon",
        frame,
        pic.beacons,
        [{"role": "beacon", "sortie": int(s), "index": int(i)} for s, i in pic.beacon_ids.tolist()],
    )
    features += _points("home", frame, np.array([pic.home]), [{}])
    nodes = np.vstack([pic.useless, pic.useful])
    flags = [{"useful": False, "localized": False}] * len(pic.useless) + [
        {"useful": True, "localized": bool(f)} for f in pic.localized
    ]
    features += _points("node", frame, nodes, flags)
    return {"type": "FeatureCollection", "features": features}


def dumps_picture(*args: Any) -> str:
    """The GeoJSON text of picture_document(*args); no NaN token can reach it."""
    return json.dumps(picture_document(*args), allow_nan=False) + "\n"

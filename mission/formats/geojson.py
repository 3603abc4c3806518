"""The flown paths and virtual beacons as GeoJSON (RFC 7946, lon/lat), for any GIS viewer."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from geo.frame import LocalFrame


def _lonlat(frame: LocalFrame, xy: np.ndarray) -> list[list[float]]:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    return np.column_stack([lon, lat]).tolist()


def paths_document(
    frame: LocalFrame,
    paths: Sequence[np.ndarray],
    beacons: Sequence[np.ndarray],
    props: Sequence[dict[str, Any]],
) -> dict[str, Any]:
    """One LineString per sortie (home to home) and one Point per virtual beacon."""
    features = []
    for k, (path, points, extra) in enumerate(zip(paths, beacons, props), start=1):
        features.append(
            {
                "type": "Feature",
                "properties": {"role": "path", "sortie": k, **extra},
                "geometry": {"type": "LineString", "coordinates": _lonlat(frame, path)},
            }
        )
        features.extend(
            {
                "type": "Feature",
                "properties": {"role": "beacon", "sortie": k, "index": i},
                "geometry": {"type": "Point", "coordinates": c},
            }
            for i, c in enumerate(_lonlat(frame, points))
        )
    return {"type": "FeatureCollection", "features": features}


def dumps_paths(*args: Any) -> str:
    """The GeoJSON text of paths_document(*args); no NaN token can reach it."""
    return json.dumps(paths_document(*args), allow_nan=False) + "\n"

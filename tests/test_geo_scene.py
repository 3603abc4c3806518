"""Scene loading: roles, CRS, validation with the feature's index, repair, antimeridian."""

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from geo.errors import InputError
from geo.scene import load_scene
from tests.geojson_util import feature, write_scene
from tests.paths import GEOJSONIO, MUMBAI, OVERTURE

SQUARE = [[[0.0, 0.0], [0.001, 0.0], [0.001, 0.001], [0.0, 0.001], [0.0, 0.0]]]


def fc(*features, **extra):
    return {"type": "FeatureCollection", "features": list(features), **extra}


def poly(coords, **props):
    return feature({"type": "Polygon", "coordinates": coords}, **props)


def write(tmp_path, doc, name="s.geojson"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_roles_area_obstacles_nodes_home(tmp_path):
    inner = [
        [[0.0002, 0.0002], [0.0004, 0.0002], [0.0004, 0.0004], [0.0002, 0.0004], [0.0002, 0.0002]]
    ]
    doc = fc(
        poly(SQUARE, role="area"),
        poly(inner, role="obstacle"),
        feature({"type": "Point", "coordinates": [0.0005, 0.0005, 12.0]}, role="node", id="n1"),
        feature({"type": "Point", "coordinates": [0.0001, 0.0001]}, role="home"),
    )
    s = load_scene(write(tmp_path, doc))
    assert len(s.obstacles) == 1
    assert s.node_ids == ("n1",)
    assert np.allclose(s.nodes, [[0.0005, 0.0005]])  # z ignored
    assert s.home == (0.0001, 0.0001)


def test_single_unlabelled_polygon_is_the_area(tmp_path):
    s = load_scene(write(tmp_path, fc(poly(SQUARE))))
    assert s.area.bounds == (0.0, 0.0, 0.001, 0.001)
    assert s.obstacles == ()


def test_area_holes_become_obstacles(tmp_path):
    hole = [
        [0.0002, 0.0002],
        [0.0002, 0.0004],
        [0.0004, 0.0004],
        [0.0004, 0.0002],
        [0.0002, 0.0002],
    ]
    s = load_scene(write(tmp_path, fc(poly(SQUARE + [hole], role="area"))))
    assert len(s.area.interiors) == 0
    assert len(s.obstacles) == 1
    assert s.obstacles[0].area == pytest.approx(0.0002**2)


def test_legacy_crs84_accepted_other_crs_refused(tmp_path):
    crs84 = {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}
    load_scene(write(tmp_path, fc(poly(SQUARE), crs=crs84)))
    utm = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32651"}}
    with pytest.raises(InputError, match="not WGS84"):
        load_scene(write(tmp_path, fc(poly(SQUARE), crs=utm)))


@pytest.mark.parametrize(
    "coords, reason",
    [
        ([[[0, 0], [1e-3, 1e-3], [1e-3, 0], [0, 1e-3], [0, 0]]], "Self-intersection"),
        ([[[0, 0], [1e-3, 0], [1e-3, 1e-3], [0, 1e-3]]], "not closed"),
        ([[[0, 0], [1e-3, 0], [0, 0]]], "at least 4"),
        ([[[0, 0], [1e-3, 0], [1e-3, 91], [0, 0]]], "out of range"),
        ([[[0, 0], [1e-3, 0], [1e-3, "NaN"], [0, 0]]], "not numeric|not finite"),
    ],
)
def test_invalid_polygons_name_the_feature(tmp_path, coords, reason):
    p = write(tmp_path, fc(poly(SQUARE, role="area"), poly(coords, role="obstacle", name="rock")))
    with pytest.raises(InputError, match=reason) as err:
        load_scene(p)
    assert "feature 1 (rock)" in str(err.value)
    assert "\n" not in str(err.value)


def test_nan_literal_refused(tmp_path):
    text = json.dumps(fc(poly(SQUARE, role="area"))).replace("0.001]", "NaN]", 1)
    with pytest.raises(InputError, match="not finite"):
        load_scene(write(tmp_path, text))


def test_fix_geometry_repairs_a_bowtie_and_says_so(tmp_path):
    bowtie = [
        [[0.0002, 0.0002], [0.0004, 0.0004], [0.0004, 0.0002], [0.0002, 0.0004], [0.0002, 0.0002]]
    ]
    p = write(tmp_path, fc(poly(SQUARE, role="area"), poly(bowtie, role="obstacle")))
    s = load_scene(p, fix_geometry=True)
    assert len(s.obstacles) == 2  # the bow tie becomes its two triangles
    assert all(o.is_valid for o in s.obstacles)
    assert len(s.repairs) == 1 and "feature 1" in s.repairs[0]


@pytest.mark.parametrize(
    "doc, message",
    [
        ("{not json", "not JSON"),
        ({"type": "Feature"}, "not a GeoJSON FeatureCollection"),
        (fc(poly(SQUARE, role="obstacle")), "no deployment area"),
        (fc(poly(SQUARE, role="area"), poly(SQUARE, role="area")), "second area"),
        (fc(poly(SQUARE), poly(SQUARE)), "--area-from-bounds"),
        (fc(poly(SQUARE, role="lake")), "unknown role"),
    ],
)
def test_bad_documents(tmp_path, doc, message):
    with pytest.raises(InputError, match=message):
        load_scene(write(tmp_path, doc))


def test_empty_obstacle_list_is_fine(tmp_path):
    assert load_scene(write(tmp_path, fc(poly(SQUARE, role="area")))).obstacles == ()


def test_area_from_bounds_and_obstacle_files(tmp_path):
    b1 = poly([[[0, 0], [1e-4, 0], [1e-4, 1e-4], [0, 1e-4], [0, 0]]])
    b2 = poly([[[1e-3, 1e-3], [1.1e-3, 1e-3], [1.1e-3, 1.1e-3], [1e-3, 1.1e-3], [1e-3, 1e-3]]])
    buildings = write(tmp_path, fc(b1, b2), "b.geojson")
    s = load_scene(buildings, area_from_bounds=30.0)
    assert len(s.obstacles) == 2
    frame = s.frame()
    area = frame.geometry_to_local(s.area)
    union = frame.geometry_to_local(s.obstacles[0].union(s.obstacles[1]))
    ux0, uy0, ux1, uy1 = union.bounds
    ax0, ay0, ax1, ay1 = area.bounds
    assert (ux0 - ax0, uy0 - ay0, ax1 - ux1, ay1 - uy1) == pytest.approx((30, 30, 30, 30), abs=1e-3)
    area_file = write(
        tmp_path,
        fc(poly([[[-1e-3, -1e-3], [3e-3, -1e-3], [3e-3, 3e-3], [-1e-3, 3e-3], [-1e-3, -1e-3]]])),
        "a.geojson",
    )
    s2 = load_scene(area_file, obstacle_files=[buildings])
    assert len(s2.obstacles) == 2


def test_mumbai_buildings_load_as_obstacles():
    s = load_scene(MUMBAI, area_from_bounds=30.0)
    assert len(s.obstacles) >= 147
    assert all(s.area.contains(o) for o in s.obstacles)


def test_antimeridian_area_is_small_and_contiguous(tmp_path):
    p = write_scene(
        tmp_path / "am.geojson",
        box(-300, -200, 300, 200),
        [box(-20, -20, 20, 20)],
        lat0=-16.0,
        lon0=180.0,
    )
    s = load_scene(p)
    frame = s.frame()
    area = frame.geometry_to_local(s.area)
    assert area.area == pytest.approx(600 * 400, rel=1e-6)
    assert frame.geometry_to_local(s.obstacles[0]).centroid.distance(area.centroid) < 0.01


def test_area_from_bounds_across_the_antimeridian_stays_small(tmp_path):
    """The bounding-box area must be unwrapped like its obstacles, not span the whole globe."""
    d = 5e-4
    west = poly(
        [
            [
                [179.998 - d, 10 - d],
                [179.998 + d, 10 - d],
                [179.998 + d, 10 + d],
                [179.998 - d, 10 + d],
                [179.998 - d, 10 - d],
            ]
        ]
    )
    east = poly(
        [
            [
                [-179.998 - d, 10 - d],
                [-179.998 + d, 10 - d],
                [-179.998 + d, 10 + d],
                [-179.998 - d, 10 + d],
                [-179.998 - d, 10 - d],
            ]
        ]
    )
    s = load_scene(write(tmp_path, fc(west, east), "am.geojson"), area_from_bounds=30.0)
    assert all(s.area.contains(o) for o in s.obstacles)
    frame = s.frame()
    area = frame.geometry_to_local(s.area)
    union = frame.geometry_to_local(shapely.union_all(s.obstacles))
    ux0, uy0, ux1, uy1 = union.bounds
    ax0, ay0, ax1, ay1 = area.bounds
    assert (ux0 - ax0, uy0 - ay0, ax1 - ux1, ay1 - uy1) == pytest.approx((30, 30, 30, 30), abs=1e-3)


def test_geojsonio_export_reads_as_area_plus_obstacles():
    """A field drawn around three barns, a marker and a line, simplestyle, no roles."""
    s = load_scene(GEOJSONIO)
    assert len(s.obstacles) == 3 and len(s.nodes) == 1
    assert all(s.area.contains(o) for o in s.obstacles)
    assert any("encloses the 3 others" in r and "feature 0" in r for r in s.repairs)
    assert any("left out 1 feature(s)" in r and "1 LineString" in r for r in s.repairs)
    # --area-from-bounds keeps the field out of the obstacles.
    b = load_scene(GEOJSONIO, area_from_bounds=10.0)
    assert len(b.obstacles) == 3 and len(b.nodes) == 0
    assert b.area.contains(s.area)


def test_overture_export_loads_with_points_and_lines_left_out(tmp_path):
    s = load_scene(OVERTURE, area_from_bounds=20.0)
    assert len(s.obstacles) == 13  # 11 Polygons, one MultiPolygon of two parts
    assert all(not o.interiors for o in s.obstacles)  # the courtyard house is solid
    assert len(s.nodes) == 0
    assert any("left out 2 feature(s)" in r and "1 LineString, 1 Point" in r for r in s.repairs)
    area = write(tmp_path, fc(feature(s.area, role="area")), "area.geojson")
    o = load_scene(area, obstacle_files=[OVERTURE])
    assert len(o.obstacles) == 13
    assert any(str(OVERTURE) in r and "left out 2" in r for r in o.repairs)


def test_null_geometry_is_left_out_unless_it_has_a_role(tmp_path):
    blank = {"type": "Feature", "properties": {}, "geometry": None}
    s = load_scene(write(tmp_path, fc(poly(SQUARE), blank)))
    assert any("left out 1" in r for r in s.repairs)
    with pytest.raises(InputError, match="feature 1: has role 'obstacle' but no geometry"):
        role = dict(blank, properties={"role": "obstacle"})
        load_scene(write(tmp_path, fc(poly(SQUARE, role="area"), role)))

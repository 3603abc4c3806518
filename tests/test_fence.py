"""The geofence fits the autopilot's storage: obstacles merged and simplified outward, never onto
the flown path, and a fence that cannot fit is refused in one line."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.fence import fit_fence
from mission.cli import main
from mission.firmware import FIRMWARES, FenceCapacity
from tests.geojson_util import write_scene

AREA = shapely.box(-200, -200, 200, 200)


def clusters() -> list[shapely.Polygon]:
    """8 clusters of 5 masts (2 m squares, 1 m apart), each in the middle of a 50 m cell, the
    cells apart: 160 vertices."""
    centres = [(-175.0 + 100 * k, -75.0) for k in range(4)] + [
        (-125.0 + 100 * k, 75.0) for k in range(4)
    ]
    return [
        shapely.box(cx - 7 + 3 * k, cy - 1, cx - 5 + 3 * k, cy + 1)
        for cx, cy in centres
        for k in range(5)
    ]


def vertices(polygons) -> int:
    return sum(len(p.exterior.coords) - 1 for p in polygons)


def test_a_fence_that_fits_is_written_as_it_is() -> None:
    obstacles = [shapely.box(-45, -100, -35, 55), shapely.box(60, -30, 90, 10)]
    fence = fit_fence(AREA, obstacles, 64)
    assert (
        fence.inclusion == (AREA,)
        and [p.equals(o) for p, o in zip(fence.exclusion, obstacles)] == [True] * 2
    )
    assert fence.vertices == 12


@pytest.mark.parametrize("capacity", [fw.fence_storage for fw in FIRMWARES.values()])
def test_clusters_are_merged_into_polygons_that_cover_them_and_stay_close(capacity) -> None:
    obstacles = clusters()
    assert vertices(obstacles) + 4 > capacity.vertices  # as they are, they do not fit
    margin = 2.0
    path = shapely.LineString([(-200, -69), (200, -69)])  # 5 m north of the southern masts
    fence = fit_fence(AREA, obstacles, capacity.vertices, margin, path, capacity.per_polygon)
    assert fence.cost(capacity) <= capacity.vertices
    union = shapely.union_all(obstacles)
    for o in obstacles:  # each obstacle inside one exclusion polygon
        assert sum(p.covers(o) for p in fence.exclusion) >= 1
    for p in fence.exclusion:  # outward, but within the margin of the obstacles, and off the path
        assert union.buffer(margin + 1e-6).covers(p)
        assert p.distance(path) >= margin - 1e-9
    assert len(fence.exclusion) <= 8


def test_a_merged_outline_never_swallows_the_path() -> None:
    """Four touching walls round a courtyard: filled in they are one square, unless the vehicle
    flies inside it."""
    walls = [
        shapely.box(0, 0, 40, 2),
        shapely.box(0, 38, 40, 40),
        shapely.box(0, 2, 2, 38),
        shapely.box(38, 2, 40, 38),
    ]
    outside = shapely.LineString([(-100, -50), (100, -50)])
    fence = fit_fence(AREA, walls, 12, 1.0, outside)
    assert len(fence.exclusion) == 1 and fence.exclusion[0].covers(shapely.box(0, 0, 40, 40))
    inside = shapely.LineString([(10, 20), (30, 20)])
    with pytest.raises(
        InputError,
        match=r"^yard: the geofence needs 20 vertices in 5 polygons .* stores 12; use --no-fence$",
    ):
        fit_fence(AREA, walls, 12, 1.0, inside, source="yard")
    fence = fit_fence(AREA, walls, 20, 1.0, inside)
    assert not any(p.intersects(inside) for p in fence.exclusion)


def scattered_triangles(n: int = 30) -> list[shapely.Polygon]:
    """Triangles nobody can merge or simplify: 3 vertices each, 60 m apart."""
    rng = np.random.default_rng(3)
    xy = np.array(
        [(x, y) for x in range(-150, 151, 60) for y in range(-150, 151, 60)], dtype=float
    )[:n]
    xy += rng.uniform(-5, 5, xy.shape)
    return [shapely.Polygon([(x, y), (x + 6, y), (x + 3, y + 5)]) for x, y in xy]


def test_plan_refuses_a_fence_it_cannot_fit_in_one_line(tmp_path: Path, capsys) -> None:
    """At clearance 0 the path may touch the obstacles: no fence of its own fits round a sortie
    with a margin, so the area's fence is the only one, and it does not fit."""
    scene = write_scene(tmp_path / "triangles.geojson", AREA, scattered_triangles())
    out = tmp_path / "m.plan"
    args = [
        str(scene),
        "--cell-size",
        "25",
        "--resolution",
        "25",
        "--clearance",
        "0",
        "-o",
        str(out),
    ]
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert (
        len(err.strip().splitlines()) == 1
        and "geofence needs 94 vertices in 31 polygons" in err
        and "triangles.geojson" in err
    )
    assert main([*args, "--no-fence"]) == 0
    capsys.readouterr()


def _rings(plan_file: Path) -> tuple[shapely.Polygon, list[shapely.Polygon], np.ndarray]:
    """A written sortie's inclusion polygon, exclusion polygons and flown path, in lon/lat."""
    doc = json.loads(plan_file.read_text())
    rings = [
        (p["inclusion"], shapely.Polygon([(b, a) for a, b in p["polygon"]]))
        for p in doc["geoFence"]["polygons"]
    ]
    inclusion = [r for inside, r in rings if inside]
    assert len(inclusion) == 1
    home = doc["mission"]["plannedHomePosition"][1::-1]
    flown = [
        (it["params"][5], it["params"][4]) for it in doc["mission"]["items"] if it["command"] == 16
    ]
    return inclusion[0], [r for inside, r in rings if not inside], np.array([home, *flown, home])


def test_a_fence_too_large_for_the_area_becomes_one_fence_per_sortie(
    tmp_path: Path, capsys
) -> None:
    """The same triangles at the default clearance: each sortie's fence fits, holds its whole path
    (home to home) with a margin, and every triangle inside its inclusion polygon is excluded."""
    scene = write_scene(tmp_path / "triangles.geojson", AREA, scattered_triangles())
    out = tmp_path / "m.plan"
    assert (
        main([str(scene), "--cell-size", "25", "--resolution", "25", "-o", str(out), "--json"]) == 0
    )
    report = json.loads(capsys.readouterr().out)["mission"]
    capacity = FIRMWARES["ardupilot"].fence_storage
    frame = LocalFrame(36.0, 120.12)  # the scene's own centre (write_scene)
    triangles = [frame.geometry_to_wgs84(t) for t in scattered_triangles()]
    metre = 1.0 / 111_000.0  # degrees of latitude in a metre, about
    assert len(report["sorties"]) >= 2
    for sortie in report["sorties"]:
        assert sortie["fence"]["storage_vertices"] <= capacity.vertices
        inclusion, exclusion, path = _rings(Path(sortie["files"][0]))
        line = shapely.LineString(path)
        assert inclusion.covers(line.buffer(metre))  # a metre's margin at least, home included
        assert not any(e.intersects(line) for e in exclusion)
        for t in triangles:
            if inclusion.intersects(t):
                assert any(e.covers(t) for e in exclusion)
    assert report["fence"]["storage_vertices"] == max(
        s["fence"]["storage_vertices"] for s in report["sorties"]
    )


def test_plan_reports_the_fence_against_the_capacity(tmp_path: Path, capsys) -> None:
    scene = write_scene(tmp_path / "clusters.geojson", AREA, clusters())
    for firmware in ("ardupilot", "px4"):
        out = tmp_path / f"{firmware}.plan"
        assert (
            main(
                [
                    str(scene),
                    "--cell-size",
                    "50",
                    "--resolution",
                    "25",
                    "--firmware",
                    firmware,
                    "-o",
                    str(out),
                    "--json",
                ]
            )
            == 0
        )
        fence = json.loads(capsys.readouterr().out)["mission"]["fence"]
        capacity = FIRMWARES[firmware].fence_storage
        written = json.loads(out.read_text())["geoFence"]["polygons"]
        assert fence["polygons"] == len(written) and fence["vertices"] == sum(
            len(p["polygon"]) for p in written
        )
        assert fence["vertices"] < vertices(
            clusters()
        )  # merged: as they are, 41 polygons do not fit
        assert (
            fence["storage_vertices"]
            == fence["vertices"] + capacity.per_polygon * fence["polygons"]
        )
        assert fence["storage_vertices"] <= fence["capacity_vertices"] == capacity.vertices


def test_a_sortie_fence_that_cannot_fit_is_refused_in_one_line(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    """With storage for 3 vertices no inclusion polygon fits, however short the sortie is split."""
    tiny = replace(FIRMWARES["ardupilot"], fence_storage=FenceCapacity(3.0))
    monkeypatch.setitem(FIRMWARES, "ardupilot", tiny)
    scene = write_scene(tmp_path / "triangles.geojson", AREA, scattered_triangles())
    out = tmp_path / "m.plan"
    assert main([str(scene), "--cell-size", "25", "--resolution", "25", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and not out.exists()
    assert "triangles.geojson: the geofence of sortie 1 needs" in err and "stores 3;" in err


def test_a_fence_that_lanes_keep_apart_is_refused_before_merging() -> None:
    """Triangles between the lanes of a lawnmower path: no polygon may hold two of them, so the
    count of them alone proves the fence cannot fit, and the refusal names the fence as it is."""
    from mission.build.fence import _apart_at_least

    triangles = scattered_triangles()
    lanes = shapely.MultiLineString([[(-200, y), (200, y)] for y in range(-180, 181, 30)])
    assert _apart_at_least(triangles, lanes, 2.0) >= 5
    with pytest.raises(
        InputError,
        match=r"^the geofence needs 94 vertices in 31 polygons \(storage for 101.75, obstacles as "
        r"they are; at least \d+ exclusion polygons however they are merged within 2.00 m\) ",
    ):
        fit_fence(AREA, triangles, 20, 2.0, lanes, 0.25)
    assert _apart_at_least(triangles, None, 2.0) == 0

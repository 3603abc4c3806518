"""Disconnected empty cells joined through C_free, pockets listed, a home outside the area."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from geo.frame import LocalFrame
from geo.scene import load_scene
from mission.cli import main
from planning.freepaths import FreePaths
from planning.pipeline import PlanOptions, plan
from planning.transits import HOME_INSET_M, Transits, default_home
from planning.workspace import Workspace
from tests.geojson_util import feature, write_scene
from tests.paths import MUMBAI

# Two 40 m rooms joined by a 4 m wide corridor: at 10 m cells the corridor has no empty cell.
ROOMS = shapely.union_all([box(0, 0, 40, 40), box(60, 0, 100, 40), box(40, 18, 60, 22)])
# A courtyard walled in by four buildings in a 100 m field.
WALLS = [box(30, 30, 70, 40), box(30, 60, 70, 70), box(30, 40, 40, 60), box(60, 40, 70, 60)]


def _legs(points: np.ndarray) -> np.ndarray:
    return shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))


def _plan_cli(capsys, *argv: str) -> dict:
    assert main(["plan", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_two_rooms_are_joined_through_the_corridor() -> None:
    ws = Workspace(ROOMS, np.zeros(0, dtype=object), source="rooms")
    res = plan(ws, PlanOptions(cell_size=10.0, planner="dfs"))
    assert res.report["components"]["planned"] == 2
    assert sorted(res.trajectory.spans[:, 0].tolist()) == res.graph.cells.tolist()
    pts, transit = res.trajectory.points, ~res.trajectory.broadcast
    legs = _legs(pts)
    assert shapely.covers(ws.free, legs[transit]).all()
    assert shapely.covers(ws.free, legs).all()
    corridor = box(40, 18, 60, 22)
    through = shapely.intersects(legs, corridor.buffer(-0.5))
    assert through.any() and transit[through].all()  # the corridor is flown, beacon off
    # A sortie's transit from home in one room to a point in the other uses the corridor too.
    transits = Transits(res.graph, ws, (5.0, 5.0))
    target = np.array([95.0, 35.0])
    way = transits.path_from_home(target, int(res.grid.cell_of(target[None, :])[0]))
    np.testing.assert_allclose(way[[0, -1]], [[5.0, 5.0], target])
    assert shapely.covers(ws.free, _legs(way)).all()
    lengths, hops = transits.bounds(res.grid.cell_of(target[None, :]), target[None, :])
    assert lengths[0] >= float(np.hypot(*np.diff(way, axis=0).T).sum()) - 1e-6
    assert hops[0] >= len(way) - 2


def test_free_paths_go_around_a_wall_and_refuse_a_closed_room() -> None:
    free = shapely.difference(box(0, 0, 100, 100), box(45, 0, 55, 96))
    paths = FreePaths(free)
    way = paths.path(np.array([20.0, 10.0]), np.array([80.0, 10.0]))
    assert shapely.covers(free, _legs(way)).all() and way[:, 1].max() > 96
    length = float(np.hypot(*np.diff(way, axis=0).T).sum())
    floor = 2 * float(np.hypot(25.0, 86.0))  # the straight lines to the wall's top corners
    assert floor <= length <= floor + 10 + 2
    closed = shapely.difference(box(0, 0, 100, 100), box(45, 0, 55, 100))
    assert FreePaths(closed).path(np.array([20.0, 10.0]), np.array([80.0, 10.0])) is None


def test_courtyard_is_listed_as_a_pocket(tmp_path: Path, capsys) -> None:
    ws = Workspace(box(0, 0, 100, 100), np.array(WALLS, dtype=object), source="yard")
    res = plan(ws, PlanOptions(cell_size=10.0))
    (pocket,) = res.report["components"]["pockets"]
    assert pocket["reason"] == "unreachable" and pocket["cells"] == 4
    assert pocket["area_m2"] == pytest.approx(400.0)
    assert pocket["centroid_local_m"] == pytest.approx([50.0, 50.0])
    assert not np.isin(res.trajectory.cells, [44, 45, 54, 55]).any()  # the courtyard's cells
    # The same through `plan`: the pocket's lat/lon, back in metres, is the courtyard's centre.
    path = write_scene(tmp_path / "yard.geojson", box(0, 0, 100, 100), WALLS)
    report = _plan_cli(
        capsys,
        str(path),
        "--cell-size",
        "10",
        "--clearance",
        "0",
        "-o",
        str(tmp_path / "yard.plan"),
    )
    (p,) = report["components"]["pockets"]
    lat, lon = p["lat_lon"]
    x, y = LocalFrame(36.0, 120.12).to_local(np.array([lon]), np.array([lat]))
    assert (float(x[0]), float(y[0])) == pytest.approx((0.0, 0.0), abs=0.01)  # centred scene


def test_only_an_area_with_nothing_reachable_is_refused(tmp_path: Path, capsys) -> None:
    path = write_scene(tmp_path / "yard.geojson", box(0, 0, 100, 100), WALLS)
    argv = ["plan", str(path), "--cell-size", "10", "--min-pocket", "1e9", "--coverage", "cells"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert str(path) in err and "--min-pocket" in err and "\n" not in err and "cell " not in err


def test_mumbai_plans_with_pockets_listed(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mumbai.plan"
    report = _plan_cli(
        capsys,
        str(MUMBAI),
        "--area-from-bounds",
        "30",
        "--cell-size",
        "10",
        "--clearance",
        "0",
        "--min-pocket",
        "500",
        "--coverage",
        "cells",  # --min-pocket shapes the cells mode only
        "--no-fence",
        "-o",
        str(out),  # the fence: tests/test_fence.py
    )
    comps = report["components"]
    assert comps["planned"] >= 2 and comps["pockets"]
    for p in comps["pockets"]:
        assert p["area_m2"] < 500 and p["reason"] == "smaller than --min-pocket"
        assert 19.0 < p["lat_lon"][0] < 19.3 and 72.7 < p["lat_lon"][1] < 73.0
    scene = load_scene(MUMBAI, area_from_bounds=30.0)
    ws = Workspace.from_scene(scene, scene.frame())
    res = plan(ws, PlanOptions(cell_size=10.0, min_pocket=500.0))
    legs = _legs(res.trajectory.points)
    cells = shapely.union_all(res.grid.boxes(res.graph.cells)).buffer(1e-6)
    outside_cells = ~shapely.covers(cells, legs)
    assert outside_cells.any()  # the joins
    assert shapely.covers(ws.free, legs[outside_cells]).all()
    assert not res.trajectory.broadcast[outside_cells].any()


def _scene_with_home(tmp_path: Path, home_xy: tuple[float, float] | None) -> Path:
    """The wall scene of test_mission_sorties, with a home point (metres, area centred at 0)."""
    path = write_scene(
        tmp_path / "field.geojson",
        box(-150, -100, 150, 100),
        [box(-45, -100, -35, 55), box(60, -30, 90, 10)],
    )
    if home_xy is not None:
        doc = json.loads(path.read_text())
        lon, lat = LocalFrame(36.0, 120.12).to_wgs84(np.array([home_xy[0]]), np.array([home_xy[1]]))
        doc["features"].append(
            feature({"type": "Point", "coordinates": [float(lon[0]), float(lat[0])]}, role="home")
        )
        path.write_text(json.dumps(doc))
    return path


def test_home_outside_the_area_plans_with_the_fence_covering_it(tmp_path: Path, capsys) -> None:
    path = _scene_with_home(tmp_path, (-180.0, -20.0))  # 30 m west of the field
    out = tmp_path / "field.plan"
    _plan_cli(capsys, str(path), "--cell-size", "25", "-o", str(out), "--max-items", "2000")
    doc = json.loads(out.read_text())
    lat, lon = doc["mission"]["plannedHomePosition"][:2]
    fence = doc["geoFence"]["polygons"]
    rings = [(p["inclusion"], shapely.Polygon([(b, a) for a, b in p["polygon"]])) for p in fence]
    inclusion = [r for inside, r in rings if inside]
    assert len(inclusion) == 1 and inclusion[0].contains(shapely.Point(lon, lat))
    exclusion = [r for inside, r in rings if not inside]
    assert not any(e.contains(shapely.Point(lon, lat)) for e in exclusion)
    positions = [
        (it["params"][5], it["params"][4])
        for it in doc["mission"]["items"]
        if it.get("command") == 16
    ]
    fenced = inclusion[0].buffer(1e-7)  # about a centimetre: the area tolerance of the cells
    assert all(fenced.covers(shapely.Point(p)) for p in positions)


def test_default_home_is_stable_and_inside_the_area(tmp_path: Path, capsys) -> None:
    path = _scene_with_home(tmp_path, None)
    homes = set()
    for size, planner in (("25", "greedy"), ("20", "dfs"), ("50", "aca")):
        report = _plan_cli(
            capsys,
            str(path),
            "--cell-size",
            size,
            "--planner",
            planner,
            "-o",
            str(tmp_path / f"f{size}.plan"),
            "--max-items",
            "2000",
        )
        homes.add(tuple(round(v, 9) for v in report["mission"]["home"]))
    assert len(homes) == 1
    scene = load_scene(path)
    ws = Workspace.from_scene(scene, scene.frame())
    x, y = default_home(ws)
    edge = shapely.shortest_line(ws.area.boundary, ws.area.centroid).coords[0]
    assert ws.free.covers(shapely.Point(x, y))
    assert ws.area.boundary.distance(shapely.Point(x, y)) == pytest.approx(HOME_INSET_M, abs=1e-6)
    assert float(np.hypot(x - edge[0], y - edge[1])) == pytest.approx(HOME_INSET_M, abs=1e-6)


def test_select_searches_only_for_the_components_entry_is_not_in(monkeypatch) -> None:
    """Entry's own component is reached through its cells; the room across the corridor and the
    walled-in courtyard are each searched for (and the courtyard found closed)."""
    from planning.cells import decompose
    from planning.components import select
    from planning.graph import build_graph

    walls = np.array(
        [
            box(130, 30, 170, 40),
            box(130, 60, 170, 70),
            box(130, 40, 140, 60),
            box(160, 40, 170, 60),
        ],
        dtype=object,
    )
    area = shapely.union_all([ROOMS, box(100, 0, 200, 100)])
    ws = Workspace(area, walls, source="rooms")
    graph = build_graph(decompose(ws, 10.0))
    paths = FreePaths(ws.free)
    asked: list[np.ndarray] = []
    real = paths.paths
    monkeypatch.setattr(paths, "paths", lambda a, t: asked.append(t) or real(a, t))
    entry = int(graph.vertex_of(graph.grid.cell_of(np.array([[5.0, 5.0]])))[0])
    keep, pockets = select(graph, paths, entry, 0.0)
    count, labels = graph.components()
    assert count == 3 and len(asked) == 1 and len(asked[0]) == 2  # not entry's own component
    assert len(keep) == 2 and labels[entry] in {int(labels[k[0]]) for k in keep}
    assert [p.reason for p in pockets] == ["unreachable"]
    assert box(140, 40, 160, 60).contains(shapely.Point(pockets[0].centroid))

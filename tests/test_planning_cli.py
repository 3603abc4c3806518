"""`mission-gen compare`: the tables, the JSON reports, and one line + exit 2 on every bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from shapely.geometry import box

from geo.scene import load_scene
from mission.cli import main
from planning.routes import PLANNERS
from planning.workspace import Workspace
from tests.geojson_util import feature, write_scene
from tests.paths import MUMBAI

LON, LAT = 120.12, 36.0
SQUARE = [
    [[LON, LAT], [LON + 0.005, LAT], [LON + 0.005, LAT + 0.004], [LON, LAT + 0.004], [LON, LAT]]
]
KEYS = {
    "cell_size_m",
    "adjacency",
    "planner",
    "resolution_m",
    "cells",
    "nodes",
    "global",
    "complete",
    "grid",
    "timing_s",
}


def poly(coords, **props):
    return feature({"type": "Polygon", "coordinates": coords}, **props)


def fc(*features, **extra):
    return {"type": "FeatureCollection", "features": list(features), **extra}


def write(tmp_path: Path, doc, name: str = "scene.geojson") -> str:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        rc = main(["compare", *argv])
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_reports_one_per_cell_size_and_planner(capsys, paper_scene_path):
    rc, out, err = run(capsys, str(paper_scene_path), "--cell-size", "50", "20", "--json")
    assert rc == 0, err
    reports = json.loads(out)
    assert [(r["cell_size_m"], r["planner"]) for r in reports] == [
        (s, p) for s in (50.0, 20.0) for p in PLANNERS
    ]
    for r in reports:
        assert KEYS <= set(r)
        assert set(r["global"]) >= {
            "walk",
            "moves",
            "backtracks",
            "length_m",
            "paper_length_m",
            "lower_bound_m",
            "certified_lower_bound_m",
            "gap_to_bound_pct",
        }
        assert set(r["complete"]) >= {"length_m", "paper_length_m", "paper_lower_bound_m"}
        assert set(r["timing_s"]) == {"decompose", "graph", "plan", "complete", "mixed"}
        assert r["grid"]["ncols"] * r["cell_size_m"] == pytest.approx(500, abs=r["cell_size_m"])
        assert len(r["global"]["walk"]) == r["global"]["moves"] + 1
        assert len(set(r["global"]["walk"])) == r["cells"]["empty"]
    assert reports[len(PLANNERS)]["cells"] == {"empty": 499, "mixed": 92, "full": 34}


def test_tables_show_all_planners_the_bounds_and_the_papers_figures(capsys, paper_scene_path):
    rc, out, _ = run(capsys, str(paper_scene_path), "--paper-reference")
    assert rc == 0
    assert "Table 1" in out and "Table 2" in out
    for name in ("DFS", "greedy", "ACA", "lower bound"):
        assert out.count(name) >= 6  # global and complete table, three cell sizes
    for paper in (
        "[4.4 %]",
        "[0.8 %]",
        "[6.7 %]",
        "[2.0 %]",
        "[0.0 %]",
        "[0.7 %]",
        "[0.9 %]",
        "[1.2 %]",
        "[69]",
        "[243]",
    ):
        assert paper in out
    # The tables say where this area disagrees with the paper, from the numbers they print.
    reports = json.loads(run(capsys, str(paper_scene_path), "--json")[1])
    for size in (50, 25, 20):
        m = {r["planner"]: r["global"]["backtracks"] for r in reports if r["cell_size_m"] == size}
        said = f"at {size} m greedy backtracks more than DFS ({m['greedy']} vs {m['dfs']})" in out
        assert said == (m["greedy"] > m["dfs"])


def _one_line_exit_2(capsys, *argv: str) -> str:
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err
    return err


BOWTIE = [
    [
        [LON + 0.001, LAT + 0.001],
        [LON + 0.002, LAT + 0.002],
        [LON + 0.002, LAT + 0.001],
        [LON + 0.001, LAT + 0.002],
        [LON + 0.001, LAT + 0.001],
    ]
]


@pytest.mark.parametrize(
    "doc, message",
    [
        ("{not json", "not JSON"),
        (
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Polygon", "coordinates": SQUARE},
            },
            "not a GeoJSON FeatureCollection",
        ),
        (fc(poly(SQUARE, role="obstacle")), "no deployment area"),
        (fc(poly(SQUARE, role="area"), poly(SQUARE, role="area")), "second area"),
        (fc(poly(SQUARE, role="area"), poly(BOWTIE, role="obstacle")), "Self-intersection"),
        (fc(poly([SQUARE[0][:-1]], role="area")), "not closed"),
        (fc(poly([[SQUARE[0][0], SQUARE[0][1], SQUARE[0][0]]], role="area")), "at least 4"),
        (fc(poly([[[200.0, LAT], *SQUARE[0][1:4], [200.0, LAT]]], role="area")), "out of range"),
        (
            json.dumps(fc(poly(SQUARE, role="area"))).replace(f"{LAT + 0.004}", "NaN", 1),
            "not finite",
        ),
        (
            fc(
                poly(SQUARE, role="area"), crs={"type": "name", "properties": {"name": "EPSG:3857"}}
            ),
            "not WGS84",
        ),
    ],
)
def test_bad_files_give_one_line_and_exit_2(tmp_path, capsys, doc, message):
    err = _one_line_exit_2(capsys, write(tmp_path, doc), "--cell-size", "50", "--planner", "dfs")
    assert message in err


@pytest.mark.parametrize(
    "size, message",
    [
        ("0", "--cell-size"),
        ("-5", "--cell-size"),
        ("nan", "--cell-size"),
        ("600", "larger than the area"),
    ],
)
def test_bad_cell_sizes_give_one_line_and_exit_2(capsys, paper_scene_path, size, message):
    assert message in _one_line_exit_2(capsys, str(paper_scene_path), "--cell-size", size)


def test_empty_obstacle_list_is_fine(tmp_path, capsys):
    path = write_scene(tmp_path / "open.geojson", box(0, 0, 500, 400))
    assert '"obstacle"' not in path.read_text()
    rc, out, err = run(capsys, str(path), "--cell-size", "50", "--json")
    assert rc == 0, err
    assert [r["cells"] for r in json.loads(out)] == [{"empty": 80, "mixed": 0, "full": 0}] * len(
        PLANNERS
    )


def test_fix_geometry_repairs_and_reports(tmp_path, capsys):
    path = write(tmp_path, fc(poly(SQUARE, role="area"), poly(BOWTIE, role="obstacle")))
    rc, out, err = run(
        capsys, path, "--cell-size", "20", "--planner", "greedy", "--fix-geometry", "--json"
    )
    assert rc == 0, err
    assert "repaired" in err and "feature 1" in err
    assert json.loads(out)[0]["cells"]["mixed"] > 0


def test_empty_cells_split_by_a_narrow_gap_are_joined(tmp_path, capsys):
    """C_free is connected through a 4 m gap; at 10 m the empty cells are not (assumption 3), so
    the two components are planned one after the other (tests/test_components.py checks the
    join's legs)."""
    path = write_scene(tmp_path / "wall.geojson", box(0, 0, 100, 100), [box(45, 0, 55, 96)])
    rc, out, err = run(capsys, str(path), "--cell-size", "10", "--planner", "dfs", "--json")
    assert rc == 0, err
    (report,) = json.loads(out)
    assert report["components"]["planned"] == 2 and report["components"]["pockets"] == []
    assert report["components"]["join_length_m"] >= 10  # at least across the 10 m wall
    rc, _, err = run(capsys, str(path), "--cell-size", "2", "--planner", "dfs", "--json")
    assert rc == 0, err


def test_mumbai_buildings_as_obstacles(tmp_path, capsys):
    buildings = MUMBAI
    # Their bounding box + 30 m: tests/test_components.py. A drawn area (the north-east quarter of that box) with --obstacles plans.
    scene = load_scene(buildings, area_from_bounds=30.0)
    frame = scene.frame()
    x0, y0, x1, y1 = Workspace.from_scene(scene, frame).area.bounds
    quarter = frame.geometry_to_wgs84(box((x0 + x1) / 2, (y0 + y1) / 2, x1, y1))
    area = write(tmp_path, fc(feature(quarter, role="area")), "area.geojson")
    rc, out, err = run(
        capsys,
        area,
        "--obstacles",
        str(buildings),
        "--cell-size",
        "10",
        "--planner",
        "greedy",
        "--json",
    )
    assert rc == 0, err
    report = json.loads(out)[0]
    assert report["cells"]["empty"] > 1000 and report["cells"]["mixed"] > 100


def test_planner_params_reach_the_planners_that_take_them(capsys, paper_scene_path):
    argv = (str(paper_scene_path), "--cell-size", "50", "--planner", "dfs", "aca")
    rc, out, err = run(capsys, *argv, "--planner-param", "iter_max=1", "--planner-param", "Q=3")
    assert rc == 0, err
    assert "ACA (Q=3, iter_max=1)" in out and "DFS " in out
    rc, out, err = run(capsys, *argv, "--planner-param", "iter_max=1", "--json")
    dfs, aca = json.loads(out)
    assert dfs["planner_params"] == {} and aca["planner_params"]["iter_max"] == 1
    rc, out, err = run(capsys, *argv, "--json")
    assert json.loads(out)[1]["planner_params"] == {
        "alpha": 0.5, "beta": 1.0, "rho": 0.9, "Q": 2.0, "iter_max": 20  # the paper's IV.A
    }  # fmt: skip


KNOWN = "(parameters: alpha=0.5, beta=1, rho=0.9, Q=2, iter_max=20)"


@pytest.mark.parametrize(
    "param, message",
    [
        ("iter_max=x", "iter_max=x: is not a number (parameters: dfs: none; aca: alpha=0.5,"),
        ("gamma=1", "gamma=1: is not a parameter of dfs or aca (parameters: dfs: none; aca:"),
        ("iter_max=2.5", f"aca planner: parameter iter_max=2.5 must be an integer {KNOWN}"),
        ("alpha=inf", f"aca planner: parameter alpha=inf must be finite {KNOWN}"),
        ("rho=2", "aca planner: parameter rho=2 (the pheromone persistence) must be in [0, 1]"),
        ("Q=-1", "aca planner: parameter Q=-1 (the pheromone deposit) must be >= 0"),
        ("iter_max=0", "aca planner: parameter iter_max=0 must be >= 1"),
    ],
)
def test_bad_planner_params_give_one_line_and_exit_2(capsys, paper_scene_path, param, message):
    err = _one_line_exit_2(
        capsys, str(paper_scene_path), "--cell-size", "50", "--planner", "dfs", "aca",
        "--planner-param", param,
    )  # fmt: skip
    assert message in err


def test_planner_param_needs_name_and_value(capsys, paper_scene_path):
    err = _one_line_exit_2(capsys, str(paper_scene_path), "--planner-param", "alpha")
    assert "--planner-param" in err and "NAME=VALUE" in err

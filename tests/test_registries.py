"""The registries go all the way: a planner or local pattern added in one place shows up in `plan`
and `compare` at any cell size; planner parameters reach the planner from the library options and
from --planner-param; every plan starts at home's cell."""

from __future__ import annotations

import json
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import load_scene
from mission.cli import main
from planning.cells import EMPTY
from planning.graph import ConnectivityGraph
from planning.patterns import PATTERNS, Pattern
from planning.pipeline import PlanOptions, decomposition, plan
from planning.routes import PLANNERS, Planner
from planning.workspace import Workspace
from tests.geojson_util import feature, write_scene
from tests.planning_checks import check_walk, reference_aca


def row_order(
    graph: ConnectivityGraph, start: int | None = None, *, reverse: int = 0
) -> np.ndarray:
    """Toy planner: the empty cells row by row, each row the other way round (north first with
    reverse=1), flying the shortest path in G to the next unvisited one (breadth-first search)."""
    rows, cols = graph.grid.rows_cols(graph.cells)
    order = np.lexsort((np.where(rows % 2 == 1, -cols, cols), -rows if reverse else rows))
    here = int(order[0]) if start is None else start
    walk, seen = [here], {here}
    for target in order.tolist():
        if target in seen:
            continue
        parent = {here: here}
        queue = deque([here])
        while target not in parent:
            v = queue.popleft()
            for u in graph.neighbours(v).tolist():
                if u not in parent:
                    parent[u] = v
                    queue.append(u)
        path = [target]
        while path[-1] != here:
            path.append(parent[path[-1]])
        walk += path[-2::-1]
        seen.update(path)
        here = target
    return np.array(walk, dtype=np.int64)


def diagonal(bounds, entry, exit_hint, r) -> np.ndarray:
    """Toy local pattern: corner nearest the entry point to the opposite corner."""
    x0, y0, x1, y1 = bounds
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    k = int(np.argmin(np.hypot(*(corners - entry).T)))
    return corners[[k, (k + 2) % 4]]


@pytest.fixture
def toy(monkeypatch) -> None:
    monkeypatch.setitem(PLANNERS, "toy", Planner(row_order, "toy"))
    monkeypatch.setitem(PATTERNS, "diag", Pattern(diagonal, "DIAG"))


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        rc = main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def paper_grids(path: Path, sizes=(50.0, 25.0, 20.0)):
    scene = load_scene(path)
    ws = Workspace.from_scene(scene, scene.frame())
    return {s: decomposition(ws, PlanOptions(cell_size=s)).grid for s in sizes}


def toy_start(grid, reverse: bool = False) -> int:
    """The first cell of row_order, from the grid: the west end of the south (north) row."""
    empty = np.flatnonzero(grid.states == EMPTY)
    rows, cols = np.divmod(empty, grid.ncols)
    row = rows.max() if reverse else rows.min()
    pick = empty[rows == row]
    return int(pick.max() if row % 2 else pick.min())


def test_a_registered_planner_plans_and_compares_at_the_papers_cell_sizes(
    toy, tmp_path, capsys, paper_scene_path
):
    area = tmp_path / "paper.geojson"
    area.write_text(paper_scene_path.read_text())
    rc, out, err = run(
        capsys,
        "plan",
        str(area),
        "--planner",
        "toy",
        "--cell-size",
        "50",
        "--clearance",
        "0",
        "--coverage",
        "cells",
        "--json",
    )  # fmt: skip  (the paper's grid; planners walk the cells mode's graph)
    assert rc == 0, err
    report = json.loads(out)
    grid = paper_grids(paper_scene_path, (50.0,))[50.0]
    assert report["planner"] == "toy" and report["planner_params"] == {"reverse": 0}
    check_walk(grid, report["global"]["walk"], 8)
    # plan always has a home (the scene's or the stated default), and the toy starts at its cell
    assert report["start"]["rule"] in ("home", "nearest to home")
    assert report["global"]["walk"][0] == report["start"]["cell"]
    assert report["global"]["backtracks"] > 0  # the shortest paths back are flown
    assert (tmp_path / "paper.plan").is_file() or (tmp_path / "paper_1.plan").is_file()

    rc, text, err = run(
        capsys, "compare", str(area), "--planner", "toy", "--cell-size", "50", "25", "20",
        "--paper-reference",
    )  # fmt: skip
    assert rc == 0, err
    rows = [line for line in text.splitlines() if " toy " in line]
    assert [r.split()[0] for r in rows] == ["50", "25", "20"] * 2  # global table and Table 2
    assert not any("[" in r for r in rows)  # the paper has no figures for this planner
    assert "lower bound  " in text and "[44800]" in text  # its bounds still apply
    rc, out, err = run(
        capsys, "compare", str(area), "--planner", "toy", "dfs", "--cell-size", "50", "25", "20",
        "40", "--json",
    )  # fmt: skip
    assert rc == 0, err
    reports = json.loads(out)
    grids = paper_grids(paper_scene_path, (50.0, 25.0, 20.0, 40.0))
    assert [(r["cell_size_m"], r["planner"]) for r in reports] == [
        (s, p) for s in (50.0, 25.0, 20.0, 40.0) for p in ("toy", "dfs")
    ]
    for r in reports:
        check_walk(grids[r["cell_size_m"]], r["global"]["walk"], 8)
    for command in ("plan", "compare"):
        assert "toy" in run(capsys, command, "--help")[1]


def test_a_registered_planner_takes_its_parameters(toy, capsys, paper_scene_path):
    grid = paper_grids(paper_scene_path, (25.0,))[25.0]
    rc, out, err = run(
        capsys, "compare", str(paper_scene_path), "--planner", "toy", "aca", "--cell-size", "25",
        "--planner-param", "reverse=1", "--planner-param", "iter_max=1", "--json",
    )  # fmt: skip
    assert rc == 0, err
    toy_report, aca_report = json.loads(out)
    assert toy_report["planner_params"] == {"reverse": 1}
    assert toy_report["global"]["walk"][0] == toy_start(grid, reverse=True)
    assert aca_report["planner_params"]["iter_max"] == 1
    for bad, why in (("reverse=x", "is not a number"), ("revers=1", "is not a parameter of toy")):
        rc, out, err = run(capsys, "plan", str(paper_scene_path), "--planner", "toy",
                           "--planner-param", bad)  # fmt: skip
        assert (rc, out) == (2, "") and len(err.strip().splitlines()) == 1
        assert why in err and "toy: reverse=0" in err


def test_a_registered_local_pattern_plans_and_compares(toy, tmp_path, capsys, paper_scene_path):
    area = tmp_path / "paper.geojson"
    area.write_text(paper_scene_path.read_text())
    argv = ["plan", str(area), "--local", "diag", "--cell-size", "50", "--coverage", "cells"]
    argv += [
        "--mixed",
        "skip",
    ]  # the pattern in the empty cells alone (mixed ones fall back to SCAN)
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 0, err
    report = json.loads(out)
    n = report["cells"]["empty"]
    assert report["local"] == "diag"
    assert report["complete"]["local_length_m"] == pytest.approx(n * 50 * math.sqrt(2))
    rc, text, err = run(
        capsys, "compare", str(area), "--local", "diag", "--planner", "toy", "greedy",
        "--cell-size", "50", "25", "20",
    )  # fmt: skip
    assert rc == 0, err
    assert "Table 2: complete trajectory, DIAG r = 5 m" in text
    assert "diag" in run(capsys, "plan", "--help")[1]


def test_aca_parameters_from_the_library_options_reach_the_planner(paper_scene_path):
    scene = load_scene(paper_scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    params = {"alpha": 0.0, "beta": 2.0, "rho": 0.5, "Q": 3.0, "iter_max": 3}
    options = PlanOptions(cell_size=50.0, planner="aca", planner_params=tuple(params.items()))
    res = plan(ws, options)
    assert res.report["planner_params"] == params
    expected = reference_aca(res.grid, 8, **params)
    assert res.graph.cells[res.walk].tolist() == expected
    default = plan(ws, PlanOptions(cell_size=50.0, planner="aca")).report["global"]["walk"]
    assert expected != default  # the parameters change the walk, so the check above can fail
    with pytest.raises(InputError, match=r"aca planner: no parameter 'gamma' \(parameters: alpha"):
        plan(ws, PlanOptions(cell_size=50.0, planner="aca", planner_params=(("gamma", 1.0),)))
    with pytest.raises(InputError, match="iter_max=0 must be >= 1"):
        plan(ws, PlanOptions(cell_size=50.0, planner="aca", planner_params=(("iter_max", 0),)))


def homed_scene(tmp_path: Path, home: tuple[float, float]) -> Path:
    """300 m x 200 m centred on the frame's origin, one obstacle, home at `home` (metres)."""
    area, obstacle = box(-150, -100, 150, 100), box(-20, -20, 20, 20)
    path = write_scene(tmp_path / "homed.geojson", area, [obstacle])
    doc = json.loads(path.read_text())
    lon, lat = LocalFrame(36.0, 120.12).to_wgs84(np.array([home[0]]), np.array([home[1]]))
    doc["features"].append(feature(shapely.Point(lon[0], lat[0]), role="home"))
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "home, rule, fence",
    [
        ((60.0, 45.0), "home", []),
        ((25.0, 0.0), "nearest to home", []),  # free, in a mixed cell beside the obstacle
        ((400.0, -90.0), "nearest to home", ["--no-fence"]),  # east of the area
    ],
)
@pytest.mark.parametrize("planner", ["dfs", "greedy", "aca"])
def test_plan_starts_at_homes_cell(tmp_path, capsys, home, rule, fence, planner):
    path = homed_scene(tmp_path, home)
    rc, out, err = run(capsys, "plan", str(path), "--planner", planner, "--cell-size", "20",
                       "--clearance", "0", "--coverage", "cells", "--json", *fence)  # fmt: skip
    assert rc == 0, err
    report = json.loads(out)
    scene = load_scene(path)
    ws = Workspace.from_scene(scene, scene.frame())
    grid = decomposition(ws, PlanOptions(cell_size=20.0)).grid
    empty = np.flatnonzero(grid.states == EMPTY)
    gap = shapely.distance(grid.boxes(empty), shapely.Point(ws.home))
    centre = np.hypot(*(grid.centres(empty) - ws.home).T)
    nearest = empty[np.lexsort((centre, gap))[0]]
    assert report["start"] == {"cell": int(nearest), "rule": rule}
    assert report["global"]["walk"][0] == nearest
    check_walk(grid, report["global"]["walk"], 8)

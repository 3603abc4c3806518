"""Transects coverage (planning.transects, --coverage transects): the paper scene through the CLI,
measured from the written files; the flown path; the lanes on small shapes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from geo.scene import load_scene
from mission.cli import main
from mission.coverage import measure_files
from mission.fly.sim import fly
from mission.formats import read_mission
from mission.plan import DEFAULT_CLEARANCE_M
from planning import transects
from planning.cells import decompose
from planning.graph import build_graph
from planning.transects import TURN_MARGIN_M, lane_segments, plan_transects
from planning.workspace import Workspace
from tests.paths import EXAMPLE

R = 5.0


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> tuple[list[Path], dict, Workspace]:
    """The paper scene planned at plan's defaults (transects, issue 11's default mission): the
    sortie files, the report and the workspace they were planned on (its frame is the scene's)."""
    base = tmp_path_factory.mktemp("transects") / "paper"
    out = base.with_suffix(".json")
    assert main([str(EXAMPLE), "-o", str(base), "--report", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["coverage_mode"] == "transects"
    files = [Path(s["files"][0]) for s in report["mission"]["sorties"]]
    scene = load_scene(EXAMPLE)
    return files, report, Workspace.from_scene(scene, scene.frame(), DEFAULT_CLEARANCE_M)


def test_the_written_mission_covers_the_free_space_near_the_sweep_limit(written) -> None:
    files, report, ws = written
    c = measure_files(files, ws, load_scene(EXAMPLE).frame(), R)
    assert c.covered_pct >= 98.0
    assert c.length_m <= 1.05 * c.sweep_limit_m  # home, every sortie, the way home
    assert c.broadcast_m >= 0.99 * c.sweep_limit_m  # the lanes fill C_free: no shortcut
    assert report["transects"]["length_over_sweep_limit"] <= 1.05


def test_the_written_mission_keeps_the_clearance_and_never_enters_an_obstacle(written) -> None:
    files, _, ws = written
    frame = load_scene(EXAMPLE).frame()
    c = measure_files(files, ws, frame, R)
    assert c.inside_obstacles_m == 0.0
    assert c.min_to_obstacles_m >= DEFAULT_CLEARANCE_M
    assert c.min_to_fence_m >= DEFAULT_CLEARANCE_M


def test_the_kinematic_vehicle_flies_it_whole_and_outside_the_clearance(written, capsys) -> None:
    files, _, ws = written
    frame = load_scene(EXAMPLE).frame()
    assert main(["simulate", str(files[0]), "--json"]) == 0
    flown = json.loads(capsys.readouterr().out)
    assert flown["ended"] == "landed" and flown["items_not_reached"] == []
    track = fly(read_mission(files[0]))
    x, y = frame.to_local(track.lon, track.lat)
    at = shapely.points(np.column_stack([x, y]))
    assert float(shapely.distance(at, ws.obstacle_union_original).min()) >= DEFAULT_CLEARANCE_M
    assert shapely.covers(ws.area, at).all()


def test_lanes_are_r_apart_whole_inside_the_turn_margin_and_end_on_it() -> None:
    space = shapely.difference(box(0, 0, 100, 60), box(40, 20, 60, 40))
    seg = lane_segments(space, R, 0.0)
    ys = np.unique(np.round(seg[:, :, 1], 9))
    assert np.allclose(np.diff(ys), R) and ys[0] == pytest.approx(R / 2)
    inner = shapely.buffer(space, -TURN_MARGIN_M + 1e-6)
    assert shapely.covers(inner, shapely.linestrings(seg)).all()
    blocked = (ys > 20) & (ys < 40)  # the hole splits these lanes in two
    per_lane = np.array([np.sum(np.isclose(seg[:, 0, 1], y)) for y in ys])
    assert (per_lane[blocked] == 2).all() and (per_lane[~blocked] == 1).all()
    turned = lane_segments(space, R, 90.0)
    assert np.allclose(turned[:, 0, 0], turned[:, 1, 0])  # along y


def _workspace(area: Polygon, obstacles: list[Polygon], home: tuple[float, float]) -> Workspace:
    return Workspace(area, np.array(obstacles, dtype=object), home=home, clearance=1.0)


def test_each_segment_is_flown_whole_and_every_leg_stays_in_c_free() -> None:
    ws = _workspace(box(0, 0, 120, 80), [box(30, 20, 50, 60), box(70, 10, 90, 30)], (1.5, 1.5))
    grid = decompose(ws, 10.0)
    graph = build_graph(grid)
    planned, trajectory, walk, section, _ = plan_transects(ws, graph, R)
    assert planned.n == graph.n
    pts = trajectory.points
    for a, b in lane_segments(transects._part_of(ws, np.array(ws.home)), R, section["angle_deg"]):
        hit = np.flatnonzero(np.all(np.isclose(pts, a), axis=1))
        assert any(
            np.allclose(pts[k + s], b) for k in hit for s in (-1, 1) if 0 <= k + s < len(pts)
        )
    legs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    assert shapely.covers(ws.free, legs).all()
    assert set(trajectory.spans[:, 0]) == set(graph.cells)  # every empty cell is passed
    assert set(graph.cells[walk]) == set(graph.cells)
    assert graph.vertex_of(trajectory.cells).min() >= 0  # every point serves an empty cell


def test_a_part_of_c_free_home_cannot_reach_is_left_out_and_reported() -> None:
    wall = box(58, -1, 62, 81)  # splits the area in two
    ws = _workspace(box(0, 0, 120, 80), [wall], (1.5, 1.5))
    graph = build_graph(decompose(ws, 10.0))
    planned, trajectory, _, section, pockets = plan_transects(ws, graph, R)
    assert trajectory.points[:, 0].max() < 58
    assert section["free_left_out_m2"] == pytest.approx(ws.free.area / 2, rel=0.01)
    assert (planned.centres()[:, 0] < 58).all() and 0 < planned.n < graph.n
    assert [p.reason for p in pockets] == ["unreachable"]


def test_an_unknown_coverage_is_refused_in_one_line(capsys) -> None:
    assert main([str(EXAMPLE), "--coverage", "zigzag"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--coverage" in err[0] and "transects" in err[0]


@pytest.mark.parametrize("coverage", ["transects", "cells"])
def test_options_only_cells_use_are_noted_when_transects_ignore_them(coverage, capsys) -> None:
    argv = [str(EXAMPLE), "--cell-size", "50", "--planner", "dfs", "--local", "hilbert"]
    assert main([*argv, "--min-pocket", "10", "--coverage", coverage, "--dry-run"]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "note:" in line]
    if coverage == "cells":
        assert notes == []
    else:
        assert len(notes) == 1
        assert all(flag in notes[0] for flag in ("--planner", "--local", "--min-pocket"))

"""Issue 11 item 3, mixed-cell coverage: `--mixed cover` flies a clipped local trajectory in
the free part of every mixed cell that can hold the beacon, and the complete trajectory keeps
the clearance. The shares are recomputed here from the scene, the grid and the trajectory's
spans, not read from the planner's report."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from geo.errors import InputError
from geo.scene import load_scene
from mission.cli import main
from planning.cells import EMPTY, MIXED
from planning.clearance import clearance_report
from planning.pipeline import PlanOptions, PlanResult, plan
from planning.workspace import Workspace
from tests.paths import EXAMPLE, MUMBAI

CLEARANCE = 3.0  # plan's default


@pytest.fixture(scope="module")
def paper() -> Workspace:
    scene = load_scene(EXAMPLE)
    return Workspace.from_scene(scene, scene.frame(), CLEARANCE)


@pytest.fixture(scope="module")
def mumbai() -> Workspace:
    scene = load_scene(MUMBAI, area_from_bounds=30.0)
    return Workspace.from_scene(scene, scene.frame(), CLEARANCE)


def _cover(ws: Workspace, cell: float, planner: str = "best") -> PlanResult:
    return plan(ws, PlanOptions(cell_size=cell, planner=planner, mixed="cover"))


def _legs(points: np.ndarray) -> np.ndarray:
    return shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))


def _useful_share_in(ws: Workspace, res: PlanResult, cells: np.ndarray) -> float:
    """Useful nodes (in the area, off the scene's own obstacles) lying in the given cells."""
    free = shapely.difference(ws.area, shapely.union_all(ws.obstacles))
    useful = shapely.covers(free, shapely.points(ws.nodes))
    g = res.grid
    col = np.floor((ws.nodes[:, 0] - g.origin[0]) / g.cell_size).astype(int)
    row = np.floor((ws.nodes[:, 1] - g.origin[1]) / g.cell_size).astype(int)
    inside = np.isin(row * g.ncols + col, cells) & (col >= 0) & (col < g.ncols)
    return float(np.count_nonzero(useful & inside) / np.count_nonzero(useful))


def _check_safe(ws: Workspace, res: PlanResult) -> None:
    """Every leg keeps the clearance from the scene's obstacles and fence, and none enters a
    grown obstacle (C_free within a micrometre)."""
    pts = res.trajectory.points
    c = clearance_report([pts], ws)
    assert c.min_to_obstacles_m >= ws.clearance - 1e-6
    assert c.min_to_fence_m >= ws.clearance - 1e-6
    assert shapely.covers(shapely.buffer(ws.free, 1e-6), _legs(pts)).all()


def _check_mixed_spans(res: PlanResult, ws: Workspace) -> np.ndarray:
    """The covered mixed cells: each span of one broadcasts on every leg and stays in its cell."""
    traj, grid = res.trajectory, res.grid
    spans = traj.spans[grid.states[traj.spans[:, 0]] == MIXED]
    for (cell, a, b), box in zip(spans.tolist(), grid.boxes(spans[:, 0])):
        assert b > a and traj.broadcast[a:b].all()
        lanes = _legs(traj.points[a : b + 1])[traj.broadcast[a:b]]
        assert shapely.length(shapely.intersection(lanes, box)).sum() > 0.5, cell
    return spans[:, 0]


@pytest.mark.parametrize("cell", [50.0, 25.0, 20.0, 10.0])
def test_cover_puts_97_percent_of_the_useful_nodes_in_covered_cells(paper, cell):
    res = _cover(paper, cell)
    mixed = _check_mixed_spans(res, paper)
    covered = np.unique(res.trajectory.spans[:, 0])
    share = _useful_share_in(paper, res, covered)
    assert share >= 0.97, share
    # most mixed cells: a free part narrower than 2 INSET_M (planning.mixed) holds no lane
    assert len(mixed) >= 0.8 * res.report["cells"]["mixed"]
    before = _useful_share_in(paper, res, res.grid.ids_with(EMPTY))
    assert share > before  # the paper's "in an empty cell" is lower
    reported = res.report["coverage"]
    assert reported["cells"] == {"empty": res.graph.n, "mixed": len(mixed)}
    assert reported["useful_share_in_covered_cells"] == pytest.approx(share)
    m = res.report["mixed"]
    assert m["covered"] + m["skipped_too_small"] + m["unreached"] == res.report["cells"]["mixed"]
    _check_safe(paper, res)


def test_cover_keeps_the_clearance_through_the_mumbai_streets(mumbai):
    res = _cover(mumbai, 10.0)
    mixed = _check_mixed_spans(res, mumbai)
    assert len(mixed) > 0
    _check_safe(mumbai, res)
    obstacles = shapely.union_all(mumbai.obstacles)
    assert not shapely.intersects(obstacles, _legs(res.trajectory.points)).any()


def test_skip_is_the_papers_trajectory_and_cover_only_adds_excursions(paper):
    # greedy, not best: best's search is time-budgeted, so two runs may differ
    skip = plan(paper, PlanOptions(cell_size=25.0, planner="greedy", mixed="skip"))
    cover = _cover(paper, 25.0, "greedy")
    assert skip.report["mixed"] == {"mode": "skip"}
    assert (skip.grid.states[skip.trajectory.spans[:, 0]] == EMPTY).all()
    assert np.unique(skip.trajectory.spans[:, 0]).tolist() == skip.graph.cells.tolist()
    same = cover.trajectory.spans[np.isin(cover.trajectory.spans[:, 0], skip.graph.cells)]
    assert same[:, 0].tolist() == skip.trajectory.spans[:, 0].tolist()
    for (_, a, b), (_, c, d) in zip(skip.trajectory.spans.tolist(), same.tolist()):
        assert np.array_equal(skip.trajectory.points[a : b + 1], cover.trajectory.points[c : d + 1])
    assert cover.trajectory.length > skip.trajectory.length


def test_an_unknown_mode_is_refused_by_name(paper):
    with pytest.raises(InputError, match="mixed-cell mode 'all'"):
        plan(paper, PlanOptions(cell_size=50.0, mixed="all"))


def test_plan_and_compare_take_mixed(tmp_path, capsys):
    out = str(tmp_path / "p.plan")
    argv = ["plan", str(EXAMPLE), "--cell-size", "50", "-o", out, "--json"]
    argv += ["--coverage", "cells"]  # mixed cells are the cells mode's
    assert main(argv) == 0  # plan's default: cover
    report = json.loads(capsys.readouterr().out)
    assert report["mixed"]["mode"] == "cover" and report["coverage"]["cells"]["mixed"] > 0
    c = report["mission"]["clearance"]
    assert min(c["min_to_obstacles_m"], c["min_to_fence_m"]) >= c["required_m"] - 1e-6
    assert main([*argv, "--mixed", "skip"]) == 0
    assert json.loads(capsys.readouterr().out)["mixed"] == {"mode": "skip"}  # the paper's
    argv = ["compare", str(EXAMPLE), "--cell-size", "50", "--planner", "dfs", "--json"]
    for extra, mode in (([], "skip"), (["--mixed", "cover"], "cover")):
        assert main([*argv, *extra]) == 0
        rows = json.loads(capsys.readouterr().out)
        rows = rows if isinstance(rows, list) else rows["plans"]
        assert all(r["mixed"]["mode"] == mode for r in rows)

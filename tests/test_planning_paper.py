"""The paper's scenario (Section IV): Table 1, the three planners, eqs. (1)-(5), Algorithm 4."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import shapely

from geo.scene import load_scene
from planning.cells import EMPTY
from planning.pipeline import PlanOptions, decomposition, plan
from planning.routes import PLANNERS
from planning.workspace import Workspace
from tests.paths import EXAMPLE_README
from tests.planning_checks import check_inside_empty_cells, check_planner_walk, reference_aca

SIZES = (50.0, 25.0, 20.0)
R = 5.0


def reference_table() -> dict[float, tuple[int, int, int, int]]:
    """The independent reference figures of examples/README.md (the scenario's own README)."""
    text = EXAMPLE_README.read_text()
    rows = re.findall(
        r"^\|\s*(\d+) m\s*\|\s*(\d+)\s*\|\s*(\d+)\s*\|\s*(\d+)\s*\|\s*(\d+)\s*\|", text, re.M
    )
    assert len(rows) == 3
    return {float(r[0]): tuple(int(x) for x in r[1:]) for r in rows}


@pytest.fixture(scope="module")
def workspace(paper_scene_path) -> Workspace:
    scene = load_scene(paper_scene_path)
    return Workspace.from_scene(scene, scene.frame())


@pytest.fixture(scope="module")
def results(workspace):
    """Every (cell size, planner) of the paper, planned once for all tests of this module."""
    out = {}
    for size in SIZES:
        options = PlanOptions(cell_size=size, resolution=R)
        cells = decomposition(workspace, options)
        for name in PLANNERS:
            out[size, name] = plan(
                workspace, PlanOptions(cell_size=size, planner=name, resolution=R), decomposed=cells
            )
    return out


@pytest.mark.parametrize("size", SIZES)
def test_counts_equal_reference_table(results, size):
    empty, mixed, full, localizable = reference_table()[size]
    report = results[size, "greedy"].report
    assert report["cells"] == {"empty": empty, "mixed": mixed, "full": full}
    assert report["nodes"] == {
        "total": 300,
        "useless": 33,
        "useful": 267,
        "localizable": localizable,
    }


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("name", list(PLANNERS))
def test_walk_is_valid_and_starts_where_the_algorithm_says(results, size, name):
    res = results[size, name]
    walk = res.graph.cells[res.walk].tolist()
    check_planner_walk(res.grid, name, walk, 8)
    assert res.report["global"]["walk"] == walk


def test_aca_equals_a_plain_reimplementation(results):
    res = results[50.0, "aca"]
    assert res.graph.cells[res.walk].tolist() == reference_aca(res.grid, 8, iter_max=20)


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("name", list(PLANNERS))
def test_metrics_follow_the_papers_equations(results, size, name):
    res, l = results[size, name], size
    n = int(np.count_nonzero(res.grid.states == EMPTY))
    walk = res.report["global"]["walk"]
    m = len(walk) - 1 - (n - 1)
    g, c = res.report["global"], res.report["complete"]
    centres = res.grid.centres(np.array(walk))
    assert g["moves"] == len(walk) - 1 and g["backtracks"] == m >= 0
    assert g["lower_bound_m"] == pytest.approx((n - 1) * l)  # eq. (1)
    assert g["paper_length_m"] == pytest.approx((n - 1 + m) * l)  # eq. (2)
    assert g["length_m"] == pytest.approx(
        shapely.LineString(centres).length if len(walk) > 1 else 0.0
    )
    assert c["paper_length_m"] == pytest.approx(
        (n - 1 + m) * l + n * l * (l / R + 2)
    )  # eqs. (2)+(3) = (4)
    assert c["paper_lower_bound_m"] == pytest.approx((3 * n - 1 + n * l / R) * l)  # eq. (5)
    assert c["paper_excess_pct"] == pytest.approx(100 * m * l / c["paper_lower_bound_m"])
    assert c["length_m"] == pytest.approx(shapely.LineString(res.trajectory.points).length)
    assert c["local_length_m"] + c["transit_length_m"] == pytest.approx(c["length_m"])
    lanes = math.ceil(l / R)
    assert c["local_length_m"] == pytest.approx(n * (lanes * l + (lanes - 1) * l / lanes))


@pytest.mark.parametrize(
    "size",
    [
        50.0,
        pytest.param(
            25.0,
            marks=pytest.mark.xfail(
                strict=True,
                reason=(
                    "the reconstruction disagrees with the paper here: greedy strands one cell "
                    "and flies 115 backtracks back to it, DFS needs 45 (paper: greedy 0, DFS 20)"
                ),
            ),
        ),
        20.0,
    ],
)
def test_greedy_backtracks_no_more_than_dfs(results, size):
    assert (
        results[size, "greedy"].report["global"]["backtracks"]
        <= results[size, "dfs"].report["global"]["backtracks"]
    )


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("name", list(PLANNERS))
def test_complete_trajectory_covers_each_cell_once_inside_empty_cells(results, size, name):
    res = results[size, name]
    traj, grid = res.trajectory, res.grid
    check_inside_empty_cells(res.graph, traj.points)
    walk = res.report["global"]["walk"]
    first_visits = list(dict.fromkeys(walk))
    assert traj.spans[:, 0].tolist() == first_visits  # local trajectory at the first entry only
    assert len(traj.broadcast) == len(traj.points) - 1
    legs = traj.broadcast.copy()
    boxes = grid.boxes(traj.spans[:, 0])
    for (cell, a, b), box in zip(traj.spans.tolist(), boxes):
        assert (traj.cells[a : b + 1] == cell).all()
        assert legs[a:b].all()  # the local trajectory broadcasts on every leg
        legs[a:b] = False
        lane = shapely.LineString(traj.points[a : b + 1])
        assert box.buffer(1e-9).covers(lane)
        # SCAN at resolution r: no point of the cell is farther than r/2 from the lanes
        x0, y0, x1, y1 = box.bounds
        gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 9))
        assert shapely.distance(shapely.points(gx.ravel(), gy.ravel()), lane).max() <= R / 2 + 1e-9
    assert not legs.any()  # transit and backtrack legs do not broadcast

"""Full vs mixed from each cell's own obstacles (planning.cells._free_areas) is the classification
that intersecting every cell with the whole of C_free gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from geo.scene import load_scene
from planning.cells import AREA_EPS, FULL, MIXED, _free_areas, decompose
from planning.workspace import Workspace
from tests.test_planning_properties import obstacles, polygons, random_workspace

MUMBAI = Path(__file__).resolve().parents[1] / "examples" / "mumbai_buildings.geojson"


def check_against_whole_free_space(ws: Workspace, cell_size: float) -> None:
    """Every mixed or full cell: the per-obstacle free area is the one against C_free, and the
    grid's state is what that reference area says."""
    grid = decompose(ws, cell_size)
    ids = np.flatnonzero((grid.states == MIXED) | (grid.states == FULL))
    cells = grid.boxes(ids)
    reference = shapely.area(shapely.intersection(cells, ws.free))
    np.testing.assert_allclose(_free_areas(cells, ws), reference, rtol=0, atol=1e-6)
    expected = np.where(reference <= AREA_EPS, FULL, MIXED)
    np.testing.assert_array_equal(grid.states[ids], expected)


@pytest.mark.parametrize("clearance", [0.0, 3.0])
@pytest.mark.parametrize("cell_size", [50.0, 25.0, 20.0, 10.0])
def test_paper_scene(paper_scene_path, cell_size, clearance):
    scene = load_scene(paper_scene_path)
    check_against_whole_free_space(Workspace.from_scene(scene, scene.frame(), clearance), cell_size)


@pytest.mark.parametrize("cell_size", [10.0, 5.0])
def test_mumbai_with_clearance(cell_size):
    scene = load_scene(MUMBAI, (), 30.0)
    check_against_whole_free_space(Workspace.from_scene(scene, scene.frame(), 3.0), cell_size)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    area=polygons(0.0, 400.0),
    obstacles=obstacles(),
    l=st.floats(8.0, 60.0),
    clearance=st.sampled_from([0.0, 2.0, 7.5]),
)
def test_random_overlapping_obstacles(area, obstacles, l, clearance):
    ws = random_workspace(area, obstacles, l)
    ws = Workspace(ws.area, ws.obstacles, source="random", clearance=clearance)
    assume(not ws.planning_area.is_empty)
    x0, y0, x1, y1 = ws.planning_area.bounds
    assume(l <= min(x1 - x0, y1 - y0))
    check_against_whole_free_space(ws, l)

"""Fixed cell decomposition and connectivity graph on hand-made areas."""

from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from geo.errors import InputError
from geo.scene import load_scene
from planning.cells import EMPTY, FULL, MIXED, OUTSIDE, decompose, node_counts
from planning.graph import build_graph
from planning.workspace import Workspace
from tests.geojson_util import write_scene


def workspace(tmp_path, area, obstacles=(), nodes=None):
    scene = load_scene(write_scene(tmp_path / "s.geojson", area, list(obstacles), nodes))
    return Workspace.from_scene(scene, scene.frame())


def test_paper_scenario_reference_counts(paper_scene_path):
    scene = load_scene(paper_scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    expected = {50: (67, 32, 1, 197), 25: (313, 70, 17, 232), 20: (499, 92, 34, 241)}
    for l, (e, m, f, loc) in expected.items():
        grid = decompose(ws, l)
        assert grid.counts() == {"empty": e, "mixed": m, "full": f}
        assert node_counts(ws, grid) == {
            "total": 300,
            "useless": 33,
            "useful": 267,
            "localizable": loc,
        }


def test_tolerance_on_the_area_boundary(tmp_path):
    ws = workspace(tmp_path, box(0, 0, 500.004, 100.0))
    grid = decompose(ws, 25)
    assert (grid.ncols, grid.nrows) == (20, 4)
    assert grid.counts() == {"empty": 80, "mixed": 0, "full": 0}
    strict = decompose(ws, 25, tolerance=0.0)
    assert strict.ncols == 21
    assert all(strict.states[r * 21 + 20] == MIXED for r in range(4))  # the 4 mm sliver column


def test_obstacles_get_no_tolerance_and_touching_is_empty(tmp_path):
    pole = Point(37.5, 12.5).buffer(0.15)
    block = box(50, 0, 75, 25)  # exactly cell 2 of row 0: full; its neighbours only touch it
    ws = workspace(tmp_path, box(0, 0, 100, 50), [pole, block])
    grid = decompose(ws, 25)
    assert grid.states[1] == MIXED  # the 0.3 m pole
    assert grid.states[2] == FULL
    assert grid.states[3] == EMPTY and grid.states[6] == EMPTY  # only touch the block
    assert grid.counts() == {"empty": 6, "mixed": 1, "full": 1}


def test_cells_outside_the_area_are_dropped_and_border_cells_mixed(tmp_path):
    # An L-shaped area: the north-east quadrant is not part of C.
    area = box(0, 0, 100, 50).union(box(0, 50, 50, 100)).union(box(50, 50, 60, 60))
    ws = workspace(tmp_path, area)
    grid = decompose(ws, 25)
    assert grid.states[3 * 4 + 3] == OUTSIDE
    assert grid.states[2 * 4 + 2] == MIXED  # holds the 10 m x 10 m notch only
    assert grid.counts()["empty"] == 12


def test_node_counts(tmp_path):
    nodes = np.array([[10.0, 10.0], [60.0, 10.0], [37.5, 12.5], [90.0, 40.0]])
    ws = workspace(
        tmp_path, box(0, 0, 100, 50), [box(50, 0, 75, 25), Point(37.5, 12.5).buffer(1)], nodes
    )
    grid = decompose(ws, 25)
    assert node_counts(ws, grid) == {"total": 4, "useless": 2, "useful": 2, "localizable": 2}


@pytest.mark.parametrize("l", [0, -5, 150])
def test_bad_cell_sizes(tmp_path, l):
    ws = workspace(tmp_path, box(0, 0, 100, 100))
    with pytest.raises(InputError, match="cell size"):
        decompose(ws, l)


def test_graph_adjacency_and_components(tmp_path):
    ws = workspace(tmp_path, box(0, 0, 100, 100), [box(45, 0, 55, 100)])
    grid = decompose(ws, 20)
    g8 = build_graph(grid, 8)
    count, labels = g8.components()
    assert count == 2 and sorted(np.bincount(labels)) == [10, 10]
    with pytest.raises(InputError, match="2 separate connectivity-graph components"):
        g8.require_connected("s.geojson")
    ws = workspace(tmp_path, box(0, 0, 60, 60))
    grid = decompose(ws, 20)
    g8, g4 = build_graph(grid, 8), build_graph(grid, 4)
    assert g4.indices.size // 2 == 12 and g8.indices.size // 2 == 20
    centre = g8.vertex_of([4])[0]
    assert list(g8.cells[g8.neighbours(centre)]) == [0, 1, 2, 3, 5, 6, 7, 8]
    assert sorted(set(np.round(g8.weights, 6))) == [20.0, round(20 * np.sqrt(2), 6)]
    m = g8.matrix
    assert (m != m.T).nnz == 0
    assert g8.vertex_of([3, 9, 100]).tolist() == [3, -1, -1]


def _diagonal_pairs(grid) -> list[tuple[int, int, tuple[float, float]]]:
    """Every pair of diagonal empty cells (lower id first) and the corner they share."""
    out = []
    l = grid.cell_size
    for a in np.flatnonzero(grid.states == EMPTY).tolist():
        r, c = divmod(a, grid.ncols)
        for dc in (-1, 1):
            rr, cc = r + 1, c + dc
            inside = rr < grid.nrows and 0 <= cc < grid.ncols
            if inside and grid.states[rr * grid.ncols + cc] == EMPTY:
                corner = (grid.origin[0] + max(c, cc) * l, grid.origin[1] + rr * l)
                out.append((a, rr * grid.ncols + cc, corner))
    return out


def _edges(graph) -> set[tuple[int, int]]:
    src = np.repeat(np.arange(graph.n), graph.degree)
    return {(int(graph.cells[s]), int(graph.cells[d])) for s, d in zip(src, graph.indices)}


def test_diagonal_edges_only_through_corners_clear_of_obstacles_and_fence(tmp_path):
    """Corners at 25 m: a pinch (two obstacles touching at the corner), an obstacle touching a
    corner from one side only (the two other cells there are empty), mixed cells whose obstacles
    keep away from the corner (the rule "both other cells blocked" would drop those moves), and a
    notch of the area whose tip is the corner."""
    area = box(0, 0, 200, 100).difference(box(175, 75, 200, 100))  # notch tip (175, 75)
    obstacles = [
        box(48, 48, 50, 50),
        box(50, 50, 52, 52),  # pinch at (50, 50)
        box(148, 48, 150, 50),  # touches (150, 50) from its south-west cell only
        box(76, 26, 78, 28),
        box(122, 72, 124, 74),  # mixed cells around (100, 50) and (125, 50)
    ]
    ws = workspace(tmp_path, area, obstacles)
    grid = decompose(ws, 25)
    edges = _edges(build_graph(grid))
    bare = _edges(build_graph(replace(grid, corners=None)))
    union = shapely.union_all(list(ws.obstacles))
    x0, y0 = grid.origin
    closed, kept_between_mixed = [], []
    for a, b, corner in _diagonal_pairs(grid):
        pt = Point(corner)
        gap = min(pt.distance(union), pt.distance(ws.area.boundary))
        assert ((a, b) in edges) == (gap > 0.01), (a, b, corner, gap)
        assert (a, b) in bare and ((b, a) in edges) == ((a, b) in edges)
        at = (round(corner[0] - x0), round(corner[1] - y0))
        if (a, b) not in edges:
            closed.append(at)
        r, c = divmod(a, grid.ncols)
        r2, c2 = divmod(b, grid.ncols)
        if grid.states[r * grid.ncols + c2] == MIXED and grid.states[r2 * grid.ncols + c] == MIXED:
            kept_between_mixed.append(at)
    assert sorted(closed) == [(50, 50), (150, 50), (175, 75)]
    assert {(100, 50), (125, 50)} <= set(kept_between_mixed)
    assert all(at not in closed for at in [(100, 50), (125, 50)])

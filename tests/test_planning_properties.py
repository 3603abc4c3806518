"""Property tests: random grids, areas and obstacles give valid walks and consistent counts."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import load_scene
from planning.cells import EMPTY, FULL, MIXED, OUTSIDE, Grid, decompose
from planning.graph import build_graph
from planning.patterns import PATTERNS
from planning.pipeline import PlanOptions, plan, start_vertex
from planning.routes import PLANNERS, aca
from planning.trajectory import complete_trajectory
from planning.workspace import Workspace
from tests.geojson_util import write_scene
from tests.planning_checks import (
    check_inside_empty_cells,
    check_planner_walk,
    check_walk,
    neighbours,
    reference_aca,
)

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def grids(draw, connected: bool = True) -> tuple[Grid, int]:
    """A random grid of empty and mixed cells; connected=True keeps only the largest component."""
    nrows, ncols = draw(st.integers(1, 9)), draw(st.integers(1, 9))
    l = draw(st.sampled_from([1.0, 7.5, 20.0]))
    adjacency = draw(st.sampled_from([4, 8]))
    mask = np.array(draw(st.lists(st.booleans(), min_size=nrows * ncols, max_size=nrows * ncols)))
    assume(mask.any())
    states = np.where(mask, EMPTY, MIXED).astype(np.int8)
    grid = Grid((draw(st.floats(-1e4, 1e4)), draw(st.floats(-1e4, 1e4))), l, ncols, nrows, states)
    if connected:
        return largest_component(grid, adjacency), adjacency
    assume(build_graph(grid, adjacency).components()[0] > 1)
    return grid, adjacency


def largest_component(grid: Grid, adjacency: int) -> Grid:
    """The grid with only the largest connected part of its empty cells left empty."""
    labels = build_graph(grid, adjacency).components()[1]
    keep = np.flatnonzero(grid.states == EMPTY)[labels == np.bincount(labels).argmax()]
    states = np.full_like(grid.states, MIXED)
    states[keep] = EMPTY
    return Grid(grid.origin, grid.cell_size, grid.ncols, grid.nrows, states)


@FAST
@given(grids())
def test_walks_on_random_grids_follow_the_algorithms(case):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    for name, planner in PLANNERS.items():
        check_planner_walk(grid, name, graph.cells[planner(graph)].tolist(), adjacency)
    assert graph.cells[aca.plan(graph, iter_max=3)].tolist() == reference_aca(
        grid, adjacency, iter_max=3
    )


@FAST
@given(grids(), st.data())
def test_planners_start_at_the_vertex_they_are_given(case, data):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    start = data.draw(st.integers(0, graph.n - 1), label="start")
    cell = int(graph.cells[start])
    for name, planner in PLANNERS.items():
        check_planner_walk(grid, name, graph.cells[planner(graph, start)].tolist(), adjacency, cell)
    assert graph.cells[aca.plan(graph, start, iter_max=3)].tolist() == reference_aca(
        grid, adjacency, iter_max=3, start=cell
    )


@FAST
@given(grids(), st.floats(-0.5, 1.5), st.floats(-0.5, 1.5))
def test_the_start_is_homes_empty_cell_or_the_nearest_one(case, u, v):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    l = grid.cell_size
    home = (grid.origin[0] + u * grid.ncols * l, grid.origin[1] + v * grid.nrows * l)
    vertex, rule = start_vertex(graph, home)
    own = int(grid.cell_of(np.array(home))[0])
    if own >= 0 and grid.states[own] == EMPTY:
        assert (graph.cells[vertex], rule) == (own, "home")
    else:
        gap = shapely.distance(grid.boxes(graph.cells), shapely.Point(home))
        assert rule == "nearest to home"
        assert gap[vertex] == pytest.approx(gap.min(), abs=1e-9 * l)
    assert start_vertex(graph, None) == (None, "planner")


@FAST
@given(grids(), st.sampled_from([0.7, 2.0, 5.0, 30.0]))
def test_complete_trajectory_stays_in_the_empty_cells(case, r):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    for p in PLANNERS.values():
        walk = p(graph)
        traj = complete_trajectory(graph, walk, PATTERNS["scan"], r)
        check_inside_empty_cells(graph, traj.points)
        assert traj.spans[:, 0].tolist() == list(dict.fromkeys(graph.cells[walk].tolist()))
        for (_, a, b), cell_box in zip(traj.spans.tolist(), grid.boxes(traj.spans[:, 0])):
            assert cell_box.buffer(1e-9).covers(shapely.multipoints(traj.points[a : b + 1]))


@settings(max_examples=15, deadline=None)
@given(grids(connected=False))
def test_planners_refuse_a_disconnected_graph(case):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    with pytest.raises(InputError, match="separate connectivity-graph components"):
        graph.require_connected("x.geojson")
    for p in PLANNERS.values():
        with pytest.raises(ValueError, match="not connected"):
            p(graph)


def polygons(low: float, high: float):
    """Random convex polygons: hulls of 3-7 points in [low, high]^2 metres."""
    pts = st.lists(st.tuples(st.floats(low, high), st.floats(low, high)), min_size=3, max_size=7)
    return pts.map(lambda p: shapely.convex_hull(shapely.multipoints(p))).filter(
        lambda g: isinstance(g, Polygon) and g.area > 1.0
    )


def obstacles():
    """Small convex obstacles anywhere over and around the area, some crossing its boundary."""
    shift = st.tuples(st.floats(-50.0, 400.0), st.floats(-50.0, 400.0))
    return st.lists(
        st.tuples(polygons(0.0, 60.0), shift).map(
            lambda a: shapely.affinity.translate(a[0], *a[1])
        ),
        max_size=5,
    )


def random_workspace(area: Polygon, obstacles: list[Polygon], l: float) -> Workspace:
    """The workspace of a drawn area and obstacles; rejects cells wider than the area."""
    x0, y0, x1, y1 = area.bounds
    assume(l <= min(x1 - x0, y1 - y0))
    return Workspace(area, np.array(obstacles, dtype=object), source="random")


@FAST
@given(area=polygons(0.0, 400.0), obstacles=obstacles(), l=st.floats(8.0, 60.0))
def test_random_areas_counts_add_up_and_walks_are_valid(area, obstacles, l):
    ws = random_workspace(area, obstacles, l)
    grid = decompose(ws, l)
    counts = grid.counts()
    boxes = grid.boxes(np.arange(grid.size))
    in_area = shapely.area(shapely.intersection(boxes, area))
    free = shapely.area(shapely.intersection(boxes, ws.free))
    outside_free = l * l - free
    total = counts["empty"] + counts["mixed"] + counts["full"]
    assert np.count_nonzero(in_area > 1e-6 * l * l) <= total <= np.count_nonzero(in_area > 0)
    assert (grid.states[in_area == 0] == OUTSIDE).all()
    st_ = grid.states
    assert (outside_free[st_ == EMPTY] <= 4 * l * 0.011 + 1e-6).all()  # only the boundary tolerance
    assert (free[st_ == FULL] <= 1e-6 * l * l).all()
    assert (free[st_ == MIXED] > 0).all() and (outside_free[st_ == MIXED] > 0).all()
    graph = build_graph(grid)
    if graph.n == 0:
        return
    if graph.components()[0] > 1:
        check_joined(ws, graph, l)
        return
    res = plan(ws, PlanOptions(cell_size=l, planner="greedy"))
    check_walk(grid, res.graph.cells[res.walk].tolist(), 8)
    check_inside_empty_cells(res.graph, res.trajectory.points)


def check_joined(ws: Workspace, graph, l: float) -> None:
    """Several components: each reachable one is covered with a valid walk, the joins between
    them stay in C_free and do not broadcast, the rest are listed as pockets."""
    try:
        res = plan(ws, PlanOptions(cell_size=l, planner="greedy"))
    except InputError as exc:  # only when no component is reachable from home
        assert "can be reached from home" in str(exc)
        return
    pockets = res.report["components"]["pockets"]
    assert res.graph.n == graph.n - sum(p["cells"] for p in pockets)
    assert sorted(set(res.trajectory.spans[:, 0].tolist())) == res.graph.cells.tolist()
    labels = res.graph.components()[1][res.walk]
    joins = np.flatnonzero(np.diff(labels))
    assert len(joins) == res.report["components"]["planned"] - 1
    for a, b in np.stack([res.walk[:-1], res.walk[1:]], axis=1)[np.diff(labels) == 0].tolist():
        assert int(res.graph.cells[b]) in neighbours(graph.grid, int(res.graph.cells[a]), 8)
    pts = res.trajectory.points
    legs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    cells = shapely.union_all(graph.grid.boxes(res.graph.cells))
    in_cells = shapely.covers(cells.buffer(1e-6 * l), legs)
    # a join starts and ends on a local trajectory, which may lie up to the area tolerance out
    slack = PlanOptions().tolerance + 1e-6
    assert shapely.covers(ws.free.buffer(slack), legs[~in_cells]).all()
    assert not res.trajectory.broadcast[~in_cells].any()


CENTRES = st.one_of(
    st.tuples(st.floats(-85.0, 85.0), st.floats(-180.0, 179.999)),
    st.tuples(st.sampled_from([-78.0, -62.5, 61.0, 70.0, 84.0]), st.floats(-180.0, 179.999)),
    st.tuples(st.floats(-85.0, 85.0), st.sampled_from([-180.0, -179.9999, 179.9999])),
)


@settings(max_examples=60, deadline=None)
@given(CENTRES, st.floats(0.0, 20_000.0), st.floats(0.0, 2 * np.pi))
def test_frame_round_trips_within_a_millimetre(centre, radius, bearing):
    frame = LocalFrame(*centre)
    x, y = np.array([radius * np.cos(bearing)]), np.array([radius * np.sin(bearing)])
    lon, lat = frame.to_wgs84(x, y)
    assert -180.0 <= lon[0] < 180.0
    x2, y2 = frame.to_local(lon, lat)
    assert np.hypot(x2 - x, y2 - y)[0] < 1e-3


@settings(max_examples=12, deadline=None)
@given(
    centre=st.sampled_from(
        [
            (-33.9, 151.2),
            (-54.8, -68.3),
            (64.1, -21.9),
            (78.2, 15.6),
            (-16.5, 179.9995),
            (52.0, -179.9995),
            (71.0, 180.0),
        ]
    ),
    cols=st.integers(2, 8),
    rows=st.integers(2, 8),
    l=st.sampled_from([25.0, 100.0]),
)
def test_scene_anywhere_on_earth_decomposes_like_a_metric_rectangle(
    tmp_path_factory, centre, cols, rows, l
):
    """A cols*l x rows*l rectangle written in WGS84 (southern hemisphere, > 60 degrees, across the
    antimeridian) and read back gives exactly cols*rows empty cells and a valid walk."""
    path = write_scene(
        tmp_path_factory.mktemp("s") / "a.geojson",
        box(0, 0, cols * l, rows * l),
        lat0=centre[0],
        lon0=centre[1],
    )
    scene = load_scene(path)
    ws = Workspace.from_scene(scene, scene.frame())
    res = plan(ws, PlanOptions(cell_size=l, planner="dfs", resolution=l / 4))
    assert res.report["cells"] == {"empty": cols * rows, "mixed": 0, "full": 0}
    check_walk(res.grid, res.graph.cells[res.walk].tolist(), 8)


@FAST
@given(area=polygons(0.0, 400.0), obstacles=obstacles(), l=st.floats(8.0, 60.0))
def test_best_on_random_scenes_is_valid_and_never_longer_than_greedy(area, obstacles, l):
    ws = random_workspace(area, obstacles, l)
    graph = build_graph(decompose(ws, l))
    assume(graph.n > 0 and graph.components()[0] == 1)
    greedy, best = (plan(ws, PlanOptions(cell_size=l, planner=p)) for p in ("greedy", "best"))
    check_walk(best.grid, best.report["global"]["walk"], 8)
    assert best.report["global"]["length_m"] <= greedy.report["global"]["length_m"] + 1e-9
    for r in (greedy, best):
        g = r.report["global"]
        assert g["certified_lower_bound_m"] <= g["length_m"] + 1e-9

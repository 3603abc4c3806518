"""The best planner, shortest backtracks and the certified lower bound."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geo.scene import load_scene
from planning.cells import EMPTY, MIXED, Grid
from planning.graph import build_graph
from planning.metrics import certified_lower_bound
from planning.pipeline import PlanOptions, decomposition, plan
from planning.routes import PLANNERS, best
from planning.routes.shortest import join, shortest_backtracks
from planning.routes.walk import walk_length
from planning.workspace import Workspace
from tests.planning_checks import check_walk
from tests.test_planning_properties import grids, largest_component

FAST = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
WITHIN = {50.0: 0.04, 25.0: 0.01, 20.0: 0.01}  # the goals for best over (n - 1) l


@pytest.fixture(scope="module")
def paper(paper_scene_path):
    """Every planner's walk on the paper scene at 50 / 25 / 20 m, 8-adjacency."""
    scene = load_scene(paper_scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    out = {}
    for size in WITHIN:
        graph = decomposition(ws, PlanOptions(cell_size=size)).graph
        out[size] = graph, {name: p(graph) for name, p in PLANNERS.items()}
    return out


@pytest.mark.parametrize("size", list(WITHIN))
def test_best_on_the_paper_scene(paper, size):
    graph, walks = paper[size]
    check_walk(graph.grid, graph.cells[walks["best"]].tolist(), 8)
    length = {name: walk_length(graph, w) for name, w in walks.items()}
    assert all(length["best"] <= length[k] + 1e-9 for k in ("dfs", "greedy", "aca"))
    assert length["best"] <= (1 + WITHIN[size]) * (graph.n - 1) * size
    assert len(walks["best"]) == graph.n  # a Hamiltonian path: no backtrack in the paper's units
    bound = certified_lower_bound(graph, int(walks["best"][0]))
    assert bound >= (graph.n - 1) * size - 1e-9
    assert all(bound <= length[k] + 1e-9 for k in length)


def brute_force_shortest(graph, start: int) -> tuple[float, int]:
    """The shortest covering walk from `start` in metres and the fewest moves of any covering
    walk, by Dijkstra over (visited set, position) states: exact, for a handful of vertices."""
    n, nbrs = graph.n, graph.neighbour_lists
    centres = graph.centres()
    full = (1 << n) - 1

    def cheapest(cost) -> float:
        done, heap = set(), [(0.0, 1 << start, start)]
        while heap:
            c, mask, v = heapq.heappop(heap)
            if mask == full:
                return c
            if (mask, v) in done:
                continue
            done.add((mask, v))
            for u in nbrs[v]:
                heapq.heappush(heap, (c + cost(v, u), mask | (1 << u), u))
        raise AssertionError("not connected")

    metres = cheapest(lambda v, u: float(np.hypot(*(centres[v] - centres[u]))))
    return metres, int(cheapest(lambda v, u: 1.0))


@st.composite
def small_grids(draw):
    """grids() cut to their first 12 empty cells (then the largest connected part of those)."""
    grid, adjacency = draw(grids())
    states = np.full_like(grid.states, MIXED)
    states[np.flatnonzero(grid.states == EMPTY)[:12]] = EMPTY
    small = Grid(grid.origin, grid.cell_size, grid.ncols, grid.nrows, states)
    return largest_component(small, adjacency), adjacency


@FAST
@given(small_grids(), st.data())
def test_bound_is_below_the_optimum_and_best_finds_it_on_small_graphs(case, data):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    start = data.draw(st.integers(0, graph.n - 1), label="start")
    optimum, fewest_moves = brute_force_shortest(graph, start)
    assert certified_lower_bound(graph, start) <= optimum + 1e-9
    assert certified_lower_bound(graph) <= certified_lower_bound(graph, start) + 1e-9
    walk = best.plan(graph, start)
    assert walk[0] == start
    check_walk(grid, graph.cells[walk].tolist(), adjacency)
    # fast-tsp is exact up to 20 cities: the optimum itself, hence zero backtracks wherever a
    # Hamiltonian path from the start exists and metres and moves agree (4-adjacency)
    assert walk_length(graph, walk) == pytest.approx(optimum)
    if adjacency == 4 and fewest_moves == graph.n - 1:
        assert len(walk) == graph.n


def test_colour_bound_on_a_plus_shape():
    """A plus of 5 cells, 4-adjacency: 4 arms of one colour, the centre of the other. Visiting
    the 4 arms takes 2 * 4 - 2 = 6 moves from an arm and 2 * 4 - 1 = 7 from the centre."""
    states = np.full(9, MIXED, dtype=np.int8)
    states[[1, 3, 4, 5, 7]] = EMPTY
    graph = build_graph(Grid((0.0, 0.0), 10.0, 3, 3, states), 4)
    centre = int(graph.vertex_of(np.array([4]))[0])
    assert certified_lower_bound(graph) == pytest.approx(60.0)
    assert certified_lower_bound(graph, centre) == pytest.approx(70.0)
    assert walk_length(graph, best.plan(graph, centre)) == pytest.approx(70.0)
    assert walk_length(graph, best.plan(graph)) == pytest.approx(60.0)


@FAST
@given(grids())
def test_best_is_valid_covering_and_never_longer_than_greedy(case):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    walk = best.plan(graph)
    check_walk(grid, graph.cells[walk].tolist(), adjacency)
    lengths = [walk_length(graph, p(graph)) for p in PLANNERS.values()]
    assert walk_length(graph, walk) <= min(lengths) + 1e-9
    assert certified_lower_bound(graph) <= min(lengths) + 1e-9


@FAST
@given(grids(), st.sampled_from([1, 2, 3, 48]), st.data())
def test_sweep_order_is_a_permutation_and_its_walk_is_valid(case, band, data):
    """The order used above CLOSURE_MAX vertices, tried here on small graphs and narrow bands."""
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    start = data.draw(st.integers(0, graph.n - 1), label="start")
    order = best.sweep_order(graph, start, band)
    assert order[0] == start and sorted(order.tolist()) == list(range(graph.n))
    check_walk(grid, graph.cells[join(graph, order)].tolist(), adjacency)


@FAST
@given(grids())
def test_shortest_backtracks_keep_the_walk_valid_and_never_longer(case):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    for name in ("dfs", "greedy"):
        walk = PLANNERS[name](graph)
        short = shortest_backtracks(graph, walk)
        check_walk(grid, graph.cells[short].tolist(), adjacency)
        assert short[0] == walk[0]
        assert walk_length(graph, short) <= walk_length(graph, walk) + 1e-9


def test_shortest_backtracks_through_the_pipeline(paper_scene_path):
    scene = load_scene(paper_scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    parent, shortest = (
        plan(ws, PlanOptions(cell_size=25.0, planner="greedy", backtrack=b)).report["global"]
        for b in ("parent", "shortest")
    )
    assert shortest["length_m"] < parent["length_m"]  # greedy's 115 backtracks at 25 m
    assert shortest["walk"][0] == parent["walk"][0]
    for g in (parent, shortest):
        assert g["certified_lower_bound_m"] <= g["length_m"]
        assert g["gap_to_bound_pct"] == pytest.approx(
            100 * (g["length_m"] / g["certified_lower_bound_m"] - 1)
        )


def test_best_refuses_a_disconnected_graph_and_an_empty_one():
    states = np.array([EMPTY, MIXED, EMPTY], dtype=np.int8)
    with pytest.raises(ValueError, match="only 1 of 2 vertices"):
        best.plan(build_graph(Grid((0.0, 0.0), 1.0, 3, 1, states), 8))
    with pytest.raises(ValueError, match="no vertices"):
        best.plan(build_graph(Grid((0.0, 0.0), 1.0, 1, 1, np.array([MIXED], np.int8)), 8))


def test_best_fixed_start_on_a_rectangle_is_hamiltonian():
    """4 x 5 cells: a Hamiltonian path of straight moves starts at every cell (the colours are
    10 and 10, no side is below 4), so the shortest walk is one: 19 moves of l, none back."""
    graph = build_graph(Grid((0.0, 0.0), 10.0, 5, 4, np.full(20, EMPTY, np.int8)), 8)
    for start in range(0, graph.n, 3):
        walk = best.plan(graph, start)
        assert walk[0] == start and len(walk) == graph.n
        assert walk_length(graph, walk) == pytest.approx(190.0)

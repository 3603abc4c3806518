"""best.untangle: the sweep's pieces reordered by 2-opt stay a permutation from the same start,
and the grid distance over the order's moves (what the 2-opt minimises) never grows."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planning.cells import EMPTY, MIXED, Grid
from planning.graph import build_graph
from planning.routes import best
from planning.routes.shortest import grid_distance, join
from planning.routes.walk import walk_length
from tests.planning_checks import check_walk
from tests.test_planning_properties import grids


def moves_distance(graph, order: np.ndarray) -> float:
    """Sum of the grid distances between consecutive vertices of the order."""
    cells = graph.cells[order]
    return float(grid_distance(graph, cells[:-1], cells[1:]).sum())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grids(), st.sampled_from([1, 2, 3]), st.data())
def test_untangled_order_is_a_permutation_with_no_longer_moves(case, band, data):
    grid, adjacency = case
    graph = build_graph(grid, adjacency)
    start = data.draw(st.integers(0, graph.n - 1), label="start")
    order = best.sweep_order(graph, start, band)
    untangled = best.untangle(graph, order)
    assert untangled[0] == start and sorted(untangled.tolist()) == list(range(graph.n))
    assert moves_distance(graph, untangled) <= moves_distance(graph, order) + 1e-9
    check_walk(grid, graph.cells[join(graph, untangled)].tolist(), adjacency)


def test_untangle_shortens_the_sweep_of_a_grid_with_scattered_obstacles():
    """60 x 60 cells, 12 % of them mixed: the sweep leaves many pieces behind, and the untangled
    order's flown walk is shorter (measured: about 19 %)."""
    rng = np.random.default_rng(0)
    states = np.where(rng.random(60 * 60) < 0.12, MIXED, EMPTY).astype(np.int8)
    graph = build_graph(Grid((0.0, 0.0), 1.0, 60, 60, states), 8)
    assert graph.components()[0] == 1
    order = best.sweep_order(graph)
    untangled = best.untangle(graph, order)
    assert moves_distance(graph, untangled) < moves_distance(graph, order)
    assert walk_length(graph, join(graph, untangled)) < walk_length(graph, join(graph, order))

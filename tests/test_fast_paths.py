"""The vectorized planners and the looked-up local trajectories against plain step-by-step
readings of the same rules: the same walks, the same points."""

from __future__ import annotations

import numpy as np
import pytest

from planning.cells import EMPTY, FULL, Grid
from planning.components import subgraph
from planning.graph import build_graph
from planning.patterns import PATTERNS
from planning.routes import dfs, greedy
from planning.trajectory import complete_trajectory


def graph_of(seed: int, nrows: int = 14, ncols: int = 17, adjacency: int = 8):
    """A connected-or-not random grid of empty and full cells."""
    rng = np.random.default_rng(seed)
    states = np.where(rng.random(nrows * ncols) < 0.75, EMPTY, FULL).astype(np.int8)
    states[0] = EMPTY
    return build_graph(Grid((3.1, -7.9), 10.0, ncols, nrows, states), adjacency)


def stepwise(graph, start: int, choose) -> np.ndarray:
    """Algorithms 1 and 2 as the paper writes them: move to choose(curr) while there is one,
    else back to the parent; stop when every vertex of start's component is visited."""
    visited, parent = {start}, {start: -1}
    walk, curr = [start], start
    reach = int(np.count_nonzero(graph.components()[1] == graph.components()[1][start]))
    while len(visited) < reach:
        options = [u for u in graph.neighbour_lists[curr] if u not in visited]
        if options:
            k = choose(options, visited)
            parent[k], curr = curr, k
            visited.add(k)
        else:
            curr = parent[curr]
        walk.append(curr)
    return np.array(walk)


def lowest(options, visited):
    return options[0]


def make_fewest(graph):
    def fewest(options, visited):
        left = [sum(w not in visited for w in graph.neighbour_lists[u]) for u in options]
        return options[int(np.argmin(left))]  # argmin: the first, lowest cell id, on ties

    return fewest


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("adjacency", [4, 8])
def test_dfs_and_greedy_walk_as_the_paper_steps(seed, adjacency):
    graph = graph_of(seed, adjacency=adjacency)
    labels = graph.components()[1]
    for start in (0, graph.n // 2, graph.n - 1):
        whole = np.all(labels == labels[start])
        for plan, choose in ((dfs.plan, lowest), (greedy.plan, make_fewest(graph))):
            if not whole:
                with pytest.raises(ValueError, match="not connected"):
                    plan(graph, start)
                continue
            first = 0 if plan is dfs.plan else int(np.argmin(graph.degree))  # their defaults
            assert np.array_equal(plan(graph, start), stepwise(graph, start, choose))
            assert np.array_equal(plan(graph), stepwise(graph, first, choose))


@pytest.mark.parametrize("name", sorted(PATTERNS))
@pytest.mark.parametrize("seed", range(3))
def test_looked_up_patterns_equal_one_key_per_cell(name, seed, monkeypatch):
    """Framed.in_cells' guess by class gives what the walk with one cache key per cell gives."""
    graph = graph_of(seed)
    keep = graph.components()[1] == graph.components()[1][0]
    sub = subgraph(graph, np.flatnonzero(keep))
    walk = dfs.plan(sub, 0)
    pattern = PATTERNS[name]
    fast = complete_trajectory(sub, walk, pattern, 3.0, (1.0, -2.0))
    framed = type(pattern.pattern)
    monkeypatch.setattr(framed, "_guess", framed._exact)
    exact = complete_trajectory(sub, walk, pattern, 3.0, (1.0, -2.0))
    for field in ("points", "broadcast", "cells", "spans"):
        assert np.array_equal(getattr(fast, field), getattr(exact, field))

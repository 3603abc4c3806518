"""Transits at scale: hop counts by pointer doubling are the shortest-path tree's, bridges
included; string pulling over long chains keeps every leg in C_free and never adds a point."""

from __future__ import annotations

import numpy as np
import shapely

from planning.pipeline import PlanOptions, plan
from planning.transits import CELL_SLACK_M, TAUT_WINDOW, Transits
from planning.workspace import Workspace
from tests.test_components import ROOMS


def reference_hops(t: Transits, dist: np.ndarray) -> np.ndarray:
    """The waypoint count of each way home, one vertex at a time in order of distance."""
    hops = np.full(t.graph.n, -1, dtype=np.int64)
    hops[t.home_v] = 1
    for v in np.argsort(dist, kind="stable"):
        p = t.pred[v]
        if p >= 0 and np.isfinite(dist[v]):
            bridge = t.bridges.get((p, v), t.bridges.get((v, p), np.zeros((2, 2))))
            hops[v] = hops[p] + 1 + len(bridge) - 2
    return hops


def test_hops_match_the_tree_walk_across_a_bridge() -> None:
    ws = Workspace(ROOMS, np.zeros(0, dtype=object), source="rooms")
    res = plan(ws, PlanOptions(cell_size=10.0, planner="dfs"))
    t = Transits(res.graph, ws, (5.0, 5.0))
    assert t.bridges  # the corridor has no empty cell at 10 m: the rooms are bridged
    np.testing.assert_array_equal(t.hops, reference_hops(t, t.dist - t.dist[t.home_v]))


def test_long_chains_are_pulled_taut_inside_c_free() -> None:
    """A zigzag of 4 * TAUT_WINDOW points in an L-shaped corridor: the pulled way keeps to C_free,
    keeps both ends, is a subsequence of the chain and is much shorter than it."""
    area = shapely.union_all([shapely.box(0, 0, 400, 20), shapely.box(380, 0, 400, 400)])
    ws = Workspace(area, np.zeros(0, dtype=object), source="L")
    res = plan(ws, PlanOptions(cell_size=20.0, planner="dfs"))
    t = Transits(res.graph, ws, (10.0, 10.0))
    k = 4 * TAUT_WINDOW
    s = np.linspace(0.0, 1.0, k)
    x = np.where(s < 0.5, 10 + 2 * s * 380, 390 + 4 * (np.arange(k) % 2) - 2)
    y = np.where(s < 0.5, 10 + 4 * (np.arange(k) % 2) - 2, 10 + (2 * s - 1) * 380)
    chain = np.column_stack([x, y])
    way = t._taut(chain, 0)
    np.testing.assert_array_equal(way[[0, -1]], chain[[0, -1]])
    assert shapely.covers(ws.free, shapely.linestrings(np.stack([way[:-1], way[1:]], 1))).all()
    rows = [np.flatnonzero((chain == p).all(axis=1)) for p in way]
    assert all(len(r) for r in rows) and np.all(np.diff([r[0] for r in rows]) > 0)
    assert len(way) < k // 10


def _blocks() -> tuple[Workspace, Transits]:
    """A field with a block and a round obstacle, 3 m clearance, 7 m cells."""
    obstacles = np.array([shapely.box(30, 30, 47, 61), shapely.Point(80, 20).buffer(9)])
    ws = Workspace(shapely.box(0, 0, 120, 100), obstacles, source="blocks", clearance=3.0)
    res = plan(ws, PlanOptions(cell_size=7.0, planner="dfs"))
    return ws, Transits(res.graph, ws, (5.0, 5.0))


def test_cells_taken_as_clear_lie_inside_c_free_grown() -> None:
    """The cells whose points need no sight test (_in_free_cell) are a subset of the exact ones:
    each, grown by CELL_SLACK_M, lies in C_free's interior; most cells away from obstacles are."""
    ws, t = _blocks()
    clear = t._in_free_cell(np.arange(t.graph.n), t.centres)
    box = t.graph.grid.bounds(t.graph.cells) + CELL_SLACK_M * np.array([-1, -1, 1, 1])
    assert shapely.contains_properly(ws.free, shapely.box(*box.T)[clear]).all()
    assert clear.mean() > 0.5


def test_sight_tests_answer_as_covers_does() -> None:
    """Segments into an obstacle are refused without covers; every answer is covers' own, the
    segments along or onto C_free's boundary included."""
    ws, t = _blocks()
    rng = np.random.default_rng(7)
    corners = shapely.get_coordinates(shapely.boundary(ws.free))
    pts = np.vstack([t.centres[rng.choice(t.graph.n, 300)], corners[rng.choice(len(corners), 100)]])
    segs = np.concatenate([pts[rng.permutation(len(pts))], pts], axis=1)
    got = t._sees([tuple(s) for s in segs.tolist()])
    want = shapely.covers(ws.free, shapely.linestrings(segs.reshape(-1, 2, 2)))
    assert t._walls is not None and got == want.tolist()
    assert 0 < want.mean() < 1

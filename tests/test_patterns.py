"""Every local pattern (the paper's III.D: SCAN, DOUBLE-SCAN, HILBERT from its ref. [15], CIRCLES
and S-CURVES from ref. [17]): inside its cell, entered and left on the sides facing the previous
and next cell, every point of the cell within the pattern's stated distance of the path, as long
as its module docstring says; SCAN lanes on one lattice so that a row of cells flies transects;
every pattern through `plan` and `compare`."""

from __future__ import annotations

import json
import math
from itertools import product

import numpy as np
import pytest
import shapely

from geo.scene import load_scene
from mission.build.beacon import BeaconSettings
from mission.build.items import build_route
from planning.cells import EMPTY, Grid
from planning.graph import build_graph
from planning.patterns import PATTERNS
from planning.patterns.lanes import offsets
from planning.pipeline import PlanOptions, decomposition, plan
from planning.trajectory import complete_trajectory
from planning.workspace import Workspace
from tests.planning_checks import check_inside_empty_cells
from tests.test_registries import run  # the CLI in-process: exit status, stdout, stderr

NAMES = ("scan", "double-scan", "hilbert", "circles", "s-curves")
# The distance from every point of the cell to the path, in units of r, as each module states it.
COVER = {
    "scan": 0.5,
    "double-scan": 0.5,
    "hilbert": math.sqrt(0.5),
    "circles": 0.6,
    "s-curves": 0.75,
}
# How far the first (last) point may be from the side facing the previous (next) cell, in r.
ENDS = {"scan": 0.5, "double-scan": 0.5, "hilbert": 0.5, "circles": 1.5, "s-curves": 0.5}
SHAPES = [(50, 50, 5), (25, 25, 5), (20, 20, 5), (10, 10, 5), (22, 22, 5), (7, 7, 5), (3, 3, 5),
          (30, 12, 5), (25, 25, 2), (13, 13, 3.3)]  # fmt: skip
DIRECTIONS = [d for d in product((-1, 0, 1), repeat=2) if d != (0, 0)]


def length_bounds(name: str, l: float, r: float) -> tuple[float, float]:
    """A square cell's pattern length bounds, from the module docstrings."""
    d = l / math.sqrt(2)
    return {
        "scan": (l * l / r, l * l / r + 3 * l),
        "double-scan": (2 * l * l / r, 2 * (l * l / r + 3 * l) + l * math.sqrt(2)),
        "s-curves": (l * l / r, math.pi / 2 * l * (l / r + 2) + l),
        "hilbert": (l * l / r - l, 2 * l * l / r),
        "circles": (0.0, math.pi * (d + r / 2) ** 2 / r + 2 * d + r + 4 * math.pi * r),
    }[name]


def path(points: np.ndarray) -> shapely.Geometry:
    return shapely.LineString(points) if len(points) > 1 else shapely.Point(points[0])


def side_gap(p: np.ndarray, bounds: tuple, towards: tuple[int, int]) -> float:
    """Distance from p to the nearest cell side facing direction `towards` (both for a corner)."""
    x0, y0, x1, y1 = bounds
    gaps = {(-1, 0): p[0] - x0, (1, 0): x1 - p[0], (0, -1): p[1] - y0, (0, 1): y1 - p[1]}
    return min(
        g for (dx, dy), g in gaps.items() if (dx and dx == towards[0]) or (dy and dy == towards[1])
    )


def cell(w: float, h: float) -> tuple[tuple[float, ...], tuple[float, float]]:
    """A cell away from the local origin, at column 3 and row 2 of a grid (bounds, grid origin)."""
    origin = (1000.3, -500.7)
    return (origin[0] + 3 * w, origin[1] + 2 * h, origin[0] + 4 * w, origin[1] + 3 * h), origin


def test_every_pattern_is_registered_with_a_help_line():
    for name in NAMES:
        assert name in PATTERNS and PATTERNS[name].doc
    assert PATTERNS["s-curves"].label == "S-CURVES"


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("w,h,r", SHAPES)
def test_inside_and_covering_the_cell(name, w, h, r):
    bounds, origin = cell(w, h)
    x0, y0, x1, y1 = bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, 33), np.linspace(y0, y1, 33))
    samples = shapely.points(gx.ravel(), gy.ravel())
    for entry, exit_hint in [((x0 - w / 2, y0 + h / 2), (x1 + w / 2, y0 + h / 2)),
                             ((x0 + w / 3, y0 + h / 4), None),
                             ((x0, y1), (x0 + w / 2, y0 - h / 2))]:  # fmt: skip
        pts = PATTERNS[name](bounds, entry, exit_hint, r, origin=origin)
        assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 1
        assert (pts >= (x0, y0)).all() and (pts <= (x1, y1)).all()  # closed cell, no tolerance
        reach = shapely.distance(samples, path(pts)).max()
        assert reach <= COVER[name] * r + 1e-9, f"{name}: a point of the cell {reach:.3f} m away"


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("l,r", [(50, 5), (25, 5), (20, 5), (10, 5), (22, 5), (25, 2), (13, 3.3)])
def test_length_within_the_stated_factors_of_l2_over_r(name, l, r):
    bounds, origin = cell(l, l)
    x0, y0, x1, y1 = bounds
    pts = PATTERNS[name](
        bounds, (x0 - l / 2, y0 + l / 2), (x1 + l / 2, y0 + l / 2), r, origin=origin
    )
    length = path(pts).length
    low, high = length_bounds(name, l, r)
    c = COVER[name] * r  # any path that reaches all of the cell within c is this long at least
    assert max(low, (l * l - math.pi * c * c) / (2 * c)) - 1e-9 <= length <= high + 1e-9
    if name == "scan" and l % r == 0:  # l/r lanes r/2 inside the edges: l^2/r + l - r exactly
        assert length == pytest.approx(l * l / r + l - r)


def odd_lanes(bounds: tuple, origin: tuple[float, float], r: float, side: tuple[int, int]) -> bool:
    """Whether the lanes that run away from `side` (along x for the west or east side) are odd
    in number: their boustrophedon cannot start and end on that side."""
    x0, y0, x1, y1 = bounds
    across = (y0, y1, origin[1]) if side[0] else (x0, x1, origin[0])
    return len(offsets(across[0], across[1], r, across[2])) % 2 == 1


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("l,r", [(50, 5), (25, 5), (20, 5), (10, 5), (22, 5), (13, 3.3)])
def test_entered_and_left_on_the_facing_sides(name, l, r):
    """Entry from each of the 8 neighbours (from its centre, from the shared edge's midpoint or
    corner), exit towards each of the 8 (its centre). The one exception is the boustrophedon's
    parity (scan.py): an odd number of lanes that starts on one side ends on the opposite one, so
    with the previous and the next cell on the same side one end is on each side."""
    bounds, origin = cell(l, l)
    centre = np.array([(bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2])
    checked = 0
    for din, dout, far in product(DIRECTIONS, DIRECTIONS, (1.0, 0.5)):
        entry = tuple(centre + np.array(din) * l * far)
        pts = PATTERNS[name](bounds, entry, tuple(centre + np.array(dout) * l), r, origin=origin)
        parity = name in ("scan", "s-curves") and din == dout and 0 in din
        if parity and odd_lanes(bounds, origin, r, din):
            opposite = (-dout[0], -dout[1])
            gaps = [side_gap(p, bounds, d) for p in pts[[0, -1]] for d in (din, opposite)]
            assert min(gaps[0] + gaps[3], gaps[1] + gaps[2]) <= 1e-9  # one end each side
            continue
        assert side_gap(pts[0], bounds, din) <= ENDS[name] * r + 1e-9, (din, dout, far, pts[0])
        assert side_gap(pts[-1], bounds, dout) <= ENDS[name] * r + 1e-9, (din, dout, far, pts[-1])
        checked += 1
    assert checked >= 2 * 64 - 8


def row_trajectory(name: str, l: float, r: float, ncols: int = 4):
    """A row of empty cells flown west to east."""
    grid = Grid((13.7, -4.2), l, ncols, 1, np.full(ncols, EMPTY, dtype=np.int8))
    graph = build_graph(grid, 8)
    return grid, complete_trajectory(graph, np.arange(ncols), PATTERNS[name], r)


@pytest.mark.parametrize("l,r", [(25.0, 5.0), (22.0, 5.0), (30.0, 2.0)])
def test_scan_in_a_row_lays_lanes_at_the_same_y_and_joins_them_into_transects(l, r):
    grid, traj = row_trajectory("scan", l, r)
    lattice = grid.origin[1] + r / 2 + r * np.arange(math.ceil(l / r))
    rows = []
    for _, a, b in traj.spans.tolist():
        pts = traj.points[a : b + 1]
        lanes = pts[::2, 1]
        assert (pts[1::2, 1] == lanes).all()  # lanes along x: each a pair of points at one y
        rows.append(sorted(lanes.tolist()))
        inside = lattice[(lattice > grid.origin[1]) & (lattice < grid.origin[1] + l)]
        assert np.abs(inside[:, None] - lanes[None, :]).min(axis=1).max() <= 1e-9  # on it
    assert all(row == rows[0] for row in rows)
    route = build_route(traj, BeaconSettings(mode="none"), 0.5, None)
    legs = route.leg_lengths
    # at each of the 3 borders the lane the beacon leaves on goes on in the next cell
    assert np.count_nonzero(legs >= 2 * l - 1e-9) == 3, legs.round(2)


def test_lanes_of_a_part_of_a_cell_lie_on_the_grid_lattice():
    """The lattice is anchored at the grid origin, so a part of a cell (a mixed cell's free part)
    gets the same lanes as the whole cell beside it, plus at most one lane closing a gap."""
    r, origin = 5.0, (0.0, 0.0)
    whole = PATTERNS["scan"]((0.0, 0.0, 25.0, 25.0), (-5.0, 2.5), (37.5, 12.5), r, origin=origin)
    part = PATTERNS["scan"](
        (25.0, 3.3, 50.0, 25.0), tuple(whole[-1]), (62.5, 12.5), r, origin=origin
    )
    y_whole, y_part = set(whole[:, 1].tolist()), set(part[:, 1].tolist())
    assert {y for y in y_whole if y > 3.3} <= y_part and len(y_part - y_whole) == 1
    samples = shapely.points(*np.meshgrid(np.linspace(25, 50, 26), np.linspace(3.3, 25, 23)))
    assert shapely.distance(samples.ravel(), path(part)).max() <= r / 2 + 1e-9
    assert tuple(part[0]) == tuple(whole[-1])  # the whole cell's last lane goes on


@pytest.fixture(scope="module")
def workspace(paper_scene_path) -> Workspace:
    scene = load_scene(paper_scene_path)
    return Workspace.from_scene(scene, scene.frame())


@pytest.mark.parametrize("name", NAMES)
def test_every_pattern_stays_in_the_empty_cells_of_the_paper_scene(workspace, name):
    r = 5.0
    options = PlanOptions(cell_size=50.0, local=name, resolution=r)
    res = plan(workspace, options, decomposed=decomposition(workspace, options))
    traj = res.trajectory
    check_inside_empty_cells(res.graph, traj.points)
    for (_, a, b), box in zip(traj.spans.tolist(), res.grid.boxes(traj.spans[:, 0])):
        assert box.buffer(1e-9).covers(shapely.multipoints(traj.points[a : b + 1]))
        x0, y0, x1, y1 = box.bounds
        gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 9))
        reach = shapely.distance(
            shapely.points(gx.ravel(), gy.ravel()), path(traj.points[a : b + 1])
        )
        assert reach.max() <= COVER[name] * r + 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_every_pattern_plans_and_compares(name, tmp_path, capsys, paper_scene_path):
    area = tmp_path / "paper.geojson"
    area.write_text(paper_scene_path.read_text())
    rc, out, err = run(capsys, "plan", str(area), "--local", name, "--coverage", "cells", "--json")
    assert rc == 0, err
    report = json.loads(out)
    assert report["local"] == name and report["complete"]["local_length_m"] > 0
    assert list(tmp_path.glob("paper*.plan"))
    rc, text, err = run(capsys, "compare", str(area), "--local", name, "--planner", "greedy", "dfs")
    assert rc == 0, err
    assert f"Table 2: complete trajectory, {PATTERNS[name].label} r = 5 m" in text

"""Clearance from obstacles and fence, pinch corners, and the path the vehicle flies (issue 8).

The written missions are read back from the files and measured in metres of a projection built
here (pyproj directly, not geo.frame), against the scene's own obstacles and area.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from pyproj import CRS, Transformer
from shapely.geometry import box, shape

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import BeaconSettings
from mission.build.items import FlightSettings, Stops, mission_items
from mission.build.sorties import Limits, SortieContext, build_sorties, corner_holds
from mission.cli import main
from mission.fly.sim import fly
from mission.formats.plan import parse_plan
from mission.model import Mission
from planning.cells import EMPTY
from planning.clearance import clearance_report
from planning.pipeline import PlanOptions, plan
from planning.workspace import Workspace
from tests.geojson_util import feature, write_scene

NAV_POSITIONS = {16, 17, 21, 22}  # waypoint, loiter, land, takeoff
RTL, TRIGG_DIST = 20, 206
FLOWN_SLACK_M = 0.5  # the flown path may come this much closer than the clearance (issue 8)


class OwnFrame:
    """A GeoJSON scene in metres of an azimuthal equidistant projection built here."""

    def __init__(self, path: Path) -> None:
        feats = json.loads(path.read_text())["features"]
        role = [f["properties"].get("role") for f in feats]
        area = shape(next(f["geometry"] for f, r in zip(feats, role) if r == "area"))
        c = area.centroid
        crs = CRS.from_proj4(f"+proj=aeqd +lat_0={c.y} +lon_0={c.x} +ellps=WGS84 +units=m")
        self._fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self.area = self.geometry(area)
        obstacles = [shape(f["geometry"]) for f, r in zip(feats, role) if r == "obstacle"]
        self.obstacles = shapely.union_all([self.geometry(o) for o in obstacles])

    def xy(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        x, y = self._fwd.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return np.column_stack([x, y])

    def geometry(self, g):
        return shapely.transform(g, lambda p: self.xy(p[:, 1], p[:, 0]))

    def written_legs(self, plan_doc: dict) -> np.ndarray:
        """The straight legs between the positions the vehicle flies through (RTL: home), at the
        1e-7 degree resolution an autopilot stores them in."""
        home = plan_doc["mission"]["plannedHomePosition"][:2]
        pos = [home]  # takeoff climbs over home
        for it in plan_doc["mission"]["items"]:
            if it["command"] in NAV_POSITIONS:
                pos.append(it["params"][4:6])
            elif it["command"] == RTL:
                pos.append(home)
        stored = np.round(np.array(pos, dtype=float) * 1e7) / 1e7
        xy = self.xy(stored[:, 0], stored[:, 1])
        return shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))

    def gaps(self, geoms: np.ndarray) -> tuple[float, float]:
        """Smallest distance to an obstacle and to the fence (negative: outside the area)."""
        fence = shapely.distance(geoms, self.area.boundary)
        fence[~shapely.covers(self.area, geoms)] *= -1
        return float(shapely.distance(geoms, self.obstacles).min()), float(fence.min())

    def signed_to_obstacles(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the obstacles, negative by its depth inside one."""
        d = shapely.distance(points, self.obstacles)
        inside = shapely.contains_properly(self.obstacles, points)
        d[inside] = -shapely.distance(points[inside], self.obstacles.boundary)
        return d


def _sortie_files(report: dict) -> list[Path]:
    files = [f for s in report["mission"]["sorties"] for f in s["files"]]
    return [Path(f) for f in files if f.endswith(".plan")]


def _plan(scene: Path, out: Path, *args: str) -> dict:
    rep = out.with_suffix(".json")
    assert main([str(scene), "-o", str(out), "--report", str(rep), *args]) == 0
    return json.loads(rep.read_text())


def _flown_points(plan_path: Path, frame: OwnFrame) -> np.ndarray:
    """The kinematic vehicle's samples (calm air) flying the file, in the frame's metres."""
    flight = fly(parse_plan(plan_path.read_text(), str(plan_path)))
    assert flight.ended == "landed"
    return shapely.points(frame.xy(flight.lat, flight.lon))


@pytest.mark.parametrize("size", [25.0, 20.0])
def test_paper_sorties_keep_5_m_from_obstacles_and_fence(tmp_path, paper_scene_path, size):
    out = tmp_path / "p.plan"
    # a small store splits plan's default mission: every sortie and its joins keep 5 m
    argv = ["--cell-size", str(size), "--clearance", "5", "--max-items", "200"]
    report = _plan(paper_scene_path, out, *argv)
    frame = OwnFrame(paper_scene_path)
    files = _sortie_files(report)
    assert len(files) >= 2
    lows = []
    for path in files:
        legs = frame.written_legs(json.loads(path.read_text()))
        to_obstacles, to_fence = frame.gaps(legs)
        assert to_obstacles >= 5.0 and to_fence >= 5.0, path
        lows.append((to_obstacles, to_fence))
        flown = frame.signed_to_obstacles(_flown_points(path, frame))
        assert flown.min() >= 5.0 - FLOWN_SLACK_M, path
    c = report["mission"]["clearance"]
    assert c["required_m"] == 5.0
    assert c["min_to_obstacles_m"] == pytest.approx(min(a for a, _ in lows), abs=0.02)
    assert c["min_to_fence_m"] == pytest.approx(min(b for _, b in lows), abs=0.02)


def test_plan_keeps_its_default_clearance_and_says_so(tmp_path, paper_scene_path, capsys):
    report = _plan(paper_scene_path, tmp_path / "d.plan", "--cell-size", "50")
    c = report["mission"]["clearance"]
    assert c["required_m"] == 3.0 and c["min_to_obstacles_m"] >= 3.0 and c["min_to_fence_m"] >= 3.0
    frame = OwnFrame(paper_scene_path)
    for path in _sortie_files(report):
        assert min(frame.gaps(frame.written_legs(json.loads(path.read_text())))) >= 3.0
    assert "clearance: 3 m required" in capsys.readouterr().out


def _pinch_scene(tmp_path: Path) -> Path:
    """4 x 4 cells of 25 m; two 2 m squares meet at (50, 50), the corner that the empty cells
    (row 1, col 2) and (row 2, col 1) share: a diagonal move between them has no gap at all."""
    return write_scene(
        tmp_path / "pinch.geojson", box(0, 0, 100, 100), [box(48, 48, 50, 50), box(50, 50, 52, 52)]
    )


@pytest.mark.parametrize("coverage", ["transects", "cells"])
@pytest.mark.parametrize("clearance", [0.0, 3.0])
def test_pinch_corner_scene_keeps_a_gap(tmp_path, clearance, coverage):
    scene = _pinch_scene(tmp_path)
    out = tmp_path / "pinch.plan"
    argv = ["--cell-size", "25", "--clearance", str(clearance), "--coverage", coverage]
    report = _plan(scene, out, *argv)
    frame = OwnFrame(scene)
    for path in _sortie_files(report):
        to_obstacles, to_fence = frame.gaps(frame.written_legs(json.loads(path.read_text())))
        assert to_obstacles > 0.1 and to_obstacles >= clearance and to_fence >= clearance
        flown = frame.signed_to_obstacles(_flown_points(path, frame))
        assert flown.min() > 0.0 and flown.min() >= clearance - FLOWN_SLACK_M
    if coverage == "transects":  # no global trajectory: the gap above is the whole property
        return
    walk = report["global"]["walk"]
    pinch = {1 * 4 + 2, 2 * 4 + 1}
    if clearance == 0.0:  # both pinch cells are empty and planned, but never one after the other
        assert pinch <= set(walk)
        assert not any({a, b} == pinch for a, b in zip(walk, walk[1:]))


def test_a_sharp_turn_beside_an_obstacle_becomes_a_stop():
    """A 135 degree turn with a small obstacle inside it, 0.2 m from both legs: flown through,
    the rounded turn cuts into the obstacle; the hold the mission puts there stops the vehicle."""
    frame = LocalFrame(36.0, 120.12)
    obstacle = box(-1.4, 0.3, -1.0, 0.7)
    ws = Workspace(box(-50, -50, 50, 50), np.array([obstacle], dtype=object), source="turn")
    d = 30.0 / math.sqrt(2.0)
    points = np.array([[-30.0, 0.0], [0.0, 0.0], [-d, d]])
    holds = corner_holds(points, ws.free)
    assert holds.tolist() == [0.0, 1.0, 0.0]

    def depth(hold: float) -> float:
        stops = Stops(np.array([(0.0, 0.0), (-d, d)]), np.array([hold, 0.0]))
        items = mission_items(stops, (-30.0, 0.0), frame, FlightSettings(end="land"), "land")
        lon, lat = frame.to_wgs84(np.array([-30.0]), np.array([0.0]))
        flight = fly(Mission(items, (float(lat[0]), float(lon[0]), 0.0), source="turn"))
        x, y = frame.to_local(flight.lon, flight.lat)
        pts = shapely.points(x, y)
        inside = shapely.contains_properly(obstacle, pts)
        gap = shapely.distance(pts, obstacle)
        gap[inside] = -shapely.distance(pts[inside], obstacle.boundary)
        return float(gap.min())

    assert depth(0.0) < -0.1  # without the stop: into the obstacle
    assert depth(1.0) > 0.1


def test_home_inside_the_clearance_is_refused(tmp_path, capsys):
    from geo.scene import load_scene

    path = write_scene(tmp_path / "h.geojson", box(0, 0, 200, 100), [box(90, 40, 110, 60)])
    scene = load_scene(path)
    frame = scene.frame()
    x0, y0, _x1, y1 = Workspace.from_scene(scene, frame).obstacles[0].bounds
    lon, lat = frame.to_wgs84(np.array([x0 - 2.0]), np.array([(y0 + y1) / 2]))  # 2 m west of it
    doc = json.loads(path.read_text())
    doc["features"].append(feature({"type": "Point", "coordinates": [lon[0], lat[0]]}, role="home"))
    path.write_text(json.dumps(doc))
    assert main([str(path), "--cell-size", "20", "--clearance", "3"]) == 2
    err = capsys.readouterr().err
    assert "h.geojson: home is 2.0 m from an obstacle or the area boundary" in err
    assert "inside the clearance of 3 m" in err
    assert main([str(path), "--cell-size", "20", "--clearance", "1.5"]) == 0


def test_free_space_keeps_the_clearance_and_the_report_measures_leaving_the_area():
    area = shapely.Polygon([(0, 0), (120, 0), (120, 80), (60, 40), (0, 80)])  # a reflex corner
    obstacles = np.array([box(20, 10, 30, 20), shapely.Point(90, 20).buffer(4)], dtype=object)
    ws = Workspace(area, obstacles, source="f", clearance=4.0)
    edge = shapely.segmentize(shapely.boundary(ws.free), 0.05)
    pts = shapely.points(shapely.get_coordinates(edge))
    assert shapely.distance(pts, shapely.union_all(list(obstacles))).min() >= 4.0
    assert shapely.distance(pts, area.boundary).min() >= 4.0
    assert shapely.covers(area, pts).all()
    out = clearance_report([np.array([[10.0, 10.0], [10.0, -2.5], [50.0, 30.0]])], ws)
    assert out.required_m == 4.0
    assert out.min_to_fence_m == pytest.approx(-2.5, abs=0.01)
    assert out.min_to_obstacles_m == pytest.approx(
        shapely.LineString([(10, -2.5), (50, 30)]).distance(obstacles[0])
    )


# --- property: random scenes with obstacles on cell edges and corners ----------------------

CELL = 10.0
RESOLUTION = 5.0


@st.composite
def aligned_scenes(draw) -> tuple[shapely.Polygon, list[shapely.Polygon], float]:
    """An area of 4-7 x 4-7 cells and 1-4 boxes on the half-cell lattice, so that obstacles
    touch cell edges and corners, some of them each other's corners."""
    ncols, nrows = draw(st.integers(4, 7)), draw(st.integers(4, 7))
    half = CELL / 2
    boxes = []
    for _ in range(draw(st.integers(1, 4))):
        c, r = draw(st.integers(0, 2 * ncols - 1)), draw(st.integers(0, 2 * nrows - 1))
        w, h = draw(st.integers(1, 3)), draw(st.integers(1, 3))
        x1, y1 = min(c + w, 2 * ncols) * half, min(r + h, 2 * nrows) * half
        boxes.append(box(c * half, r * half, x1, y1))
    clearance = draw(st.sampled_from([0.0, 1.0, 2.5]))
    return box(0, 0, ncols * CELL, nrows * CELL), boxes, clearance


def _broadcast_legs(
    mission: Mission, frame: LocalFrame, home: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """All legs of a written sortie, and those flown with the distance trigger on."""
    pos, on, spans = [tuple(home)], None, []
    for it in mission.items:
        if it.command in NAV_POSITIONS:
            x, y = frame.to_local(np.array([it.lon]), np.array([it.lat]))
            pos.append((float(x[0]), float(y[0])))
        elif it.command == RTL:
            pos.append(tuple(home))
        elif it.command == TRIGG_DIST:
            if it.params[0] > 0:
                on = len(pos) - 1
            else:
                spans.append((on, len(pos) - 1))
    xy = np.array(pos)
    legs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    lit = np.concatenate([legs[a:b] for a, b in spans]) if spans else legs[:0]
    return legs, lit


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(aligned_scenes())
# an empty cell closed in by two obstacles that touch at a corner: an unreachable pocket
@example((box(0, 0, 50, 40), [box(20, 0, 35, 10), box(0, 0, 5, 5), box(35, 10, 50, 15)], 0.0))
def test_random_aligned_scenes_keep_the_clearance_and_cover_every_empty_cell(case):
    area, boxes, clearance = case
    frame = LocalFrame(36.0, 120.12)
    ws = Workspace(area, np.array(boxes, dtype=object), source="random", clearance=clearance)
    try:
        result = plan(ws, PlanOptions(cell_size=CELL, resolution=RESOLUTION))
    except InputError as exc:  # no empty cell, or cells in several components (issue 8 item 4)
        assume("components" not in str(exc) and "no empty cell" not in str(exc))
        raise
    home = result.grid.centres(result.trajectory.cells[:1])[0]
    beacon = BeaconSettings(every=RESOLUTION)
    sorties = build_sorties(
        SortieContext(
            result.trajectory,
            ws,
            result.graph,
            frame,
            tuple(home),
            FlightSettings(),
            beacon,
            Limits(max_items=650),
            firmware="ardupilot",
        )
    )
    obstacles = shapely.union_all(boxes)
    lit = []
    for s in sorties:
        legs, on = _broadcast_legs(s.mission, frame, home)
        # 1 um: the round trip through lat/lon (legs at clearance 0 run along the boundary)
        assert shapely.covers(area.buffer(1e-6), legs).all()
        assert shapely.distance(legs, area.boundary).min() >= clearance - 1e-6
        assert shapely.distance(legs, obstacles).min() >= clearance - 1e-6
        lit.append(on)
        flight = fly(s.mission)
        x, y = frame.to_local(flight.lon, flight.lat)
        pts = shapely.points(x, y)
        gap = shapely.distance(pts, obstacles)
        inside = shapely.contains_properly(obstacles, pts)
        gap[inside] = -shapely.distance(pts[inside], obstacles.boundary)
        assert gap.min() >= clearance - FLOWN_SLACK_M
    # Every empty cell is planned or left out in a pocket the report names (one C_free cannot
    # reach: obstacles touching at a corner close it at clearance 0), and every planned one is
    # swept: no point of it farther than r/2 (plus the simplification's 0.5 m) from the legs
    # flown with the trigger on.
    swept = shapely.union_all(np.concatenate(lit))
    grid = result.grid
    left_out = sum(p["cells"] for p in result.report["components"]["pockets"])
    assert len(grid.ids_with(EMPTY)) == result.graph.n + left_out
    for x0, y0, x1, y1 in grid.bounds(result.graph.cells):
        gx, gy = np.meshgrid(np.linspace(x0, x1, 7), np.linspace(y0, y1, 7))
        reach = shapely.distance(shapely.points(gx.ravel(), gy.ravel()), swept).max()
        assert reach <= RESOLUTION / 2 + 0.5 + 1e-6


@pytest.mark.parametrize("offset", [2.0, 30.0, 70.0])  # near, within _NEAR_M but not half, beyond
def test_the_clearances_are_the_least_of_every_leg_measured(offset):
    """The spatial index leaves out only legs that cannot be the nearest: the figures are those
    of every leg measured against every obstacle and against the boundary, bit for bit."""
    area = box(-100, -100, 300, 200)
    obstacles = np.array([box(0, 0, 20, 10), shapely.Point(150, 80).buffer(6)], dtype=object)
    ws = Workspace(area, obstacles, source="t")
    xs = np.linspace(-40, 120, 17)
    lanes = np.column_stack([xs, 10 + offset + 3 * (np.arange(17) % 2)])
    side = np.column_stack([np.full(9, 300 - offset), np.linspace(-50, 150, 9)])
    paths = [lanes, side, np.array([[100.0, 150.0 - offset]]), np.array([[100.0, 40.0]] * 2)]
    segs = np.concatenate([shapely.linestrings(np.stack([p[:-1], p[1:]], 1)) for p in paths[:2]])
    segs = np.concatenate([segs, shapely.points(paths[2]), shapely.linestrings(paths[3:])])
    out = clearance_report(paths, ws)
    assert out.min_to_obstacles_m == shapely.distance(segs[:, None], obstacles[None]).min()
    assert out.min_to_fence_m == shapely.distance(segs, area.boundary).min()


def test_cut_turns_of_many_corners_match_a_covers_test_of_each() -> None:
    """Past as many corners as C_free has vertices, corners far from its boundary skip the
    covers test: the flags stay exactly those of testing every corner's region (near and on the
    boundary, on zero-length legs, inside and outside the area)."""
    from planning.clearance import corner_regions, cut_turns

    free = shapely.difference(
        box(0, 0, 200, 200), shapely.union_all([box(40, 40, 80, 90), box(120, 30, 125, 170)])
    )
    shapely.prepare(free)
    rng = np.random.default_rng(5)
    edge = shapely.get_coordinates(shapely.segmentize(shapely.boundary(free), 1.0))
    pts = np.concatenate(
        [
            edge[rng.integers(0, len(edge), 3000)] + rng.normal(0, 2, (3000, 2)),
            rng.uniform(-20, 220, (3000, 2)),
        ]
    )
    pts[::9] = pts[1::9]
    for radius in (0.5, 2.0, 8.0):
        k = np.arange(1, len(pts) - 1)
        expected = np.zeros(len(pts), dtype=bool)
        expected[k] = ~shapely.covers(free, corner_regions(pts[k - 1], pts[k], pts[k + 1], radius))
        assert np.array_equal(cut_turns(pts, free, radius), expected)


@pytest.mark.parametrize("seed", range(8))
def test_the_report_from_the_legs_near_obstacles_and_fence_is_that_of_every_leg(seed) -> None:
    """clearance_report measures the legs near an obstacle or the boundary alone where that
    decides: the same figures, bit for bit, as every leg measured. Lanes with jittered
    vertices between obstacles 4-6 m off; by seed no obstacle, one far from every leg alone, a
    leg far outside the area, a leg across the boundary."""
    from planning.clearance import leg_clearances, legs_of

    rng = np.random.default_rng(seed)
    area = shapely.Polygon([(0, 0), (400, 0), (400, 300), (200, 380), (0, 300)])
    lanes = np.arange(20.0, 290.0, 20.0)
    paths = []
    for y in lanes:
        x = np.sort(rng.uniform(12.0 + seed, 388.0, 50))
        paths.append(np.column_stack([x, y + rng.uniform(-0.5, 0.5, 50)]))
    gaps = rng.choice(lanes[:-1], 0 if seed % 4 == 1 else 2 * seed)
    near = [box(x, y + 6, x + 15, y + 14) for x, y in zip(rng.uniform(20, 360, len(gaps)), gaps)]
    far = [box(150, 330, 160, 340)] if seed % 4 == 1 else []
    obstacles = np.array(near + far, dtype=object)
    paths += [np.array([[5.0, 5.0], [5.0, 5.0], [9.0, 6.0]]), np.array([[100.0, 100.0]])]
    if seed % 4 == 2:
        paths.append(np.array([[600.0, 100.0], [610.0, 100.0]]))  # far outside the area
    if seed % 4 == 3:
        paths.append(np.array([[390.0, 10.0], [420.0, 10.0]]))  # across the boundary
    ws = Workspace(area, obstacles, np.zeros((0, 2)), None, "", 3.0)
    report = clearance_report(paths, ws)
    obstacles_m, fence_m = leg_clearances(legs_of(paths), ws)
    assert report.min_to_fence_m == fence_m
    assert report.min_to_obstacles_m == (obstacles_m if np.isfinite(obstacles_m) else None)

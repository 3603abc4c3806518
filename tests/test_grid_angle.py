"""A grid that fits the field (issue 11, item 5): --grid-angle DEG|auto.

The field is the paper's scenario turned by 20 degrees about its centre (written here to
tmp_path): an axis-aligned grid cuts its borders and buildings obliquely. The written missions
are read back from the files and measured in a projection built by the tests (OwnFrame), not in
the rotated frame the planner used.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import Geod
from shapely import affinity
from shapely.geometry import Polygon, box

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import load_scene
from mission.cli import main
from mission.plan import MissionOptions
from planning.gridangle import choose_angle
from planning.workspace import Workspace
from tests.geojson_util import feature, write_scene
from tests.paths import EXAMPLE, TURNED
from tests.test_clearance import FLOWN_SLACK_M, OwnFrame

TURN_DEG = 20.0
FAST = ["--planner", "greedy"]  # these tests are about the cells, not the walk's length


@pytest.fixture(scope="module")
def turned(tmp_path_factory) -> Path:
    """The paper scene, area, obstacles and nodes, turned TURN_DEG about its centre."""
    scene = load_scene(EXAMPLE)
    frame = scene.frame()

    def turn(g):
        return frame.geometry_to_wgs84(
            affinity.rotate(frame.geometry_to_local(g), TURN_DEG, origin=(0.0, 0.0))
        )

    feats = [feature(turn(scene.area), role="area")]
    feats += [feature(turn(o), role="obstacle") for o in scene.obstacles]
    feats += [feature(turn(shapely.Point(p)), role="node", id=i) for i, p in enumerate(scene.nodes)]
    path = tmp_path_factory.mktemp("turned") / "turned.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


def test_the_shipped_turned_example_is_this_scene(turned):
    """examples/paper_fig2_turned20.geojson (the README's command) is what the fixture makes."""
    shipped, made = load_scene(TURNED), load_scene(turned)
    assert shapely.equals_exact(shipped.area, made.area, tolerance=1e-9)
    assert len(shipped.obstacles) == len(made.obstacles)
    assert all(shapely.equals_exact(a, b, 1e-9) for a, b in zip(shipped.obstacles, made.obstacles))
    assert np.allclose(shipped.nodes, made.nodes, rtol=0, atol=1e-9)


def _plan(scene: Path, out: Path, *args: str) -> dict:
    report = out.with_suffix(".json")
    assert main([str(scene), "-o", str(out), "--report", str(report), *args]) == 0
    return json.loads(report.read_text())


def _angle_gap(a: float, b: float) -> float:
    """Degrees between two grid angles (a grid turned by 90 is the same grid)."""
    d = (a - b) % 90.0
    return min(d, 90.0 - d)


# --- the frame -------------------------------------------------------------------------------


def test_a_rotated_frame_turns_its_axes_and_round_trips():
    geod = Geod(ellps="WGS84")
    f = LocalFrame(36.0, 120.12, 90.0)  # x along north, y along west
    for az, (ex, ey) in [(0, (1, 0)), (90, (0, -1))]:
        lon, lat, _ = geod.fwd(120.12, 36.0, az, 5000.0)
        x, y = f.to_local(np.array([lon]), np.array([lat]))
        assert x[0] == pytest.approx(5000 * ex, abs=0.01) and y[0] == pytest.approx(
            5000 * ey, abs=0.01
        )
    g = LocalFrame(-33.9, 151.2, 33.0)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-5000, 5000, (2, 500))
    x2, y2 = g.to_local(*g.to_wgs84(x, y))
    assert np.max(np.hypot(x2 - x, y2 - y)) < 1e-6
    plain = LocalFrame(-33.9, 151.2)
    e, n = plain.to_local(*g.to_wgs84(x, y))
    assert np.allclose(np.column_stack(g.vector_to_east_north(x, y)), np.column_stack([e, n]))
    assert np.allclose(np.column_stack(g.vector_from_east_north(e, n)), np.column_stack([x, y]))
    with pytest.raises(ValueError):
        LocalFrame(36.0, 120.12, math.nan)


# --- the search ------------------------------------------------------------------------------


def _turned_workspace(angle: float) -> Workspace:
    """A 400 x 300 m field with three rectangular buildings, turned `angle` about the origin."""
    area = box(-200, -150, 200, 150)
    obstacles = [box(-120, -80, -60, -20), box(10, 30, 90, 70), box(100, -120, 140, -40)]
    turn = lambda g: affinity.rotate(g, angle, origin=(0.0, 0.0))  # noqa: E731
    return Workspace(turn(area), np.array([turn(o) for o in obstacles], dtype=object), clearance=2)


@pytest.mark.parametrize("angle", [0.0, 12.5, 33.0, 71.0])
def test_the_search_finds_the_angle_the_field_was_drawn_at(angle):
    choice = choose_angle(_turned_workspace(angle), [20.0], 0.01)
    assert _angle_gap(choice.angle_deg, angle) < 0.3
    aligned = choose_angle(_turned_workspace(0.0), [20.0], 0.01)
    assert choice.mixed == aligned.mixed and choice.empty == aligned.empty
    if angle:
        assert choice.mixed < choice.mixed_at_zero
    assert choice.candidates <= 40  # a few dozen decompositions, whatever the field


def test_auto_plans_a_diagonal_strip_no_axis_aligned_cell_fits(tmp_path, capsys):
    strip = affinity.rotate(box(-300, -15, 300, 15), 45, origin=(0.0, 0.0))
    path = write_scene(tmp_path / "strip.geojson", strip)
    args = [str(path), "--cell-size", "25", "--clearance", "0", *FAST]
    assert main([*args, "-o", str(tmp_path / "a.plan")]) == 2
    assert "no empty cell" in capsys.readouterr().err
    report = _plan(path, tmp_path / "b.plan", *args[1:], "--grid-angle", "auto")
    assert _angle_gap(report["grid"]["angle_deg"], 45.0) < 0.5
    assert report["grid"]["angle_search"]["mixed_at_0"] is None  # nothing to plan axis-aligned
    assert report["cells"]["empty"] >= 20


# --- plan and compare on the turned paper scene -----------------------------------------------


def test_auto_plans_the_turned_field_with_30_percent_fewer_mixed_cells(turned, tmp_path):
    aligned = _plan(turned, tmp_path / "aligned.plan", *FAST)
    auto = _plan(turned, tmp_path / "auto.plan", *FAST, "--grid-angle", "auto")
    grid = auto["grid"]
    assert aligned["grid"]["angle_deg"] == 0.0 and "angle_search" not in aligned["grid"]
    assert _angle_gap(grid["angle_deg"], TURN_DEG) < 0.5
    mixed_0, mixed = aligned["cells"]["mixed"], auto["cells"]["mixed"]
    assert mixed <= 0.7 * mixed_0, (mixed, mixed_0)
    search = grid["angle_search"]
    assert (search["mixed_at_0"], search["mixed"]) == (mixed_0, mixed)  # the search is the run
    assert auto["cells"]["empty"] > aligned["cells"]["empty"]


def test_the_turned_field_at_its_angle_is_the_paper_scene_again(turned, tmp_path):
    paper = _plan(EXAMPLE, tmp_path / "paper.plan", *FAST, "--cell-size", "50")
    again = _plan(turned, tmp_path / "t.plan", *FAST, "--cell-size", "50", "--grid-angle", "20")
    assert again["cells"] == paper["cells"]
    assert again["nodes"] == paper["nodes"]
    assert again["localization"]["localizable"] == paper["localization"]["localizable"]


def test_a_turned_plan_stays_in_the_area_keeps_the_clearance_and_flies_clean(
    turned, tmp_path, capsys
):
    out = tmp_path / "t.plan"
    args = ["--cell-size", "50", "--resolution", "25", "--max-items", "2000", "--grid-angle", "20"]
    report = _plan(turned, out, *args)
    assert len(report["mission"]["sorties"]) == 1
    doc = json.loads(out.read_text())
    own = OwnFrame(turned)
    area_lonlat = load_scene(turned).area
    items = doc["mission"]["items"]
    positions = [it["params"][4:6] for it in items if it["command"] == 16]  # waypoints
    home = doc["mission"]["plannedHomePosition"][:2]
    lat_lon = np.array([home, *positions], dtype=float)
    assert shapely.covers(area_lonlat, shapely.points(lat_lon[:, ::-1])).all()
    to_obstacles, to_fence = own.gaps(own.written_legs(doc))
    assert to_obstacles >= 3.0 and to_fence >= 3.0
    fence = [p for p in doc["geoFence"]["polygons"] if p["inclusion"]]
    drawn = own.geometry(Polygon(np.array(fence[0]["polygon"])[:, ::-1]))
    assert shapely.hausdorff_distance(drawn, own.area) < 0.5  # the fence is the area itself

    tlog = tmp_path / "t.tlog"
    assert main(["simulate", str(out), "--tlog", str(tlog)]) == 0
    capsys.readouterr()
    argv = ["replay", str(tlog), "--area", str(turned), "--plan", str(out), "--json"]
    assert main(argv) == 0
    audit = json.loads(capsys.readouterr().out)
    assert audit["clean"] and audit["violations"] == []
    assert audit["plan"]["items_not_reached"] == []
    assert audit["area"]["min_obstacle_distance_m"] >= 3.0 - FLOWN_SLACK_M


def test_compare_takes_the_angle_for_all_its_cell_sizes(turned, capsys):
    argv = ["compare", str(turned), "--cell-size", "50", "25", "--planner", "dfs", "--json"]
    assert main([*argv, "--grid-angle", "auto"]) == 0
    reports = json.loads(capsys.readouterr().out)
    grids = [r["grid"] for r in reports]
    assert len({g["angle_deg"] for g in grids}) == 1
    search = grids[0]["angle_search"]
    assert search["mixed"] == sum(r["cells"]["mixed"] for r in reports)  # summed over the sizes
    assert main(argv) == 0
    aligned = json.loads(capsys.readouterr().out)
    assert search["mixed_at_0"] == sum(r["cells"]["mixed"] for r in aligned)
    assert search["mixed"] <= 0.7 * search["mixed_at_0"]


# --- bad values ------------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["north", "nan", "inf", "-inf", ""])
def test_a_bad_grid_angle_is_one_line_exit_2_and_no_file(turned, tmp_path, capsys, value):
    out = tmp_path / "bad.plan"
    assert main([str(turned), "-o", str(out), "--grid-angle", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--grid-angle" in err[0]
    assert not out.exists()
    with pytest.raises(InputError, match="grid_angle"):
        MissionOptions(grid_angle=value).check()


def test_the_library_takes_degrees_or_auto(turned):
    from mission.plan import plan_mission
    from planning.pipeline import PlanOptions

    options = MissionOptions(planning=PlanOptions(cell_size=50.0, planner="greedy"))
    for angle in (TURN_DEG, "auto", "AUTO"):
        plan = plan_mission(turned, replace(options, grid_angle=angle))
        assert _angle_gap(plan.frame.rotation, TURN_DEG) < 0.5
        assert plan.report.planning.data["grid"]["angle_deg"] == plan.frame.rotation

"""--beacon points --placement localize: virtual beacon points chosen first, then the tour.

On the paper's scene the written files are measured by `mission-gen localize --mission`, the
written path by its distance to the scene's obstacles, and the tour against the shortest
--target-share 0.99 mission.
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import box

import mission.commands as cmd
from geo.scene import load_scene
from mission.cli import main
from mission.formats import read_mission
from mission.localize import mission_beacons
from mission.plan import BeaconSettings, MissionOptions, plan_mission
from planning.localize import LocalizeSettings, localize
from planning.placement import choose_points, lattice
from planning.workspace import Workspace
from tests.geojson_util import write_scene


def _plan(out: Path, scene: Path, *flags: str) -> dict:
    """`mission-gen plan --json` into `out`, its report."""
    text = io.StringIO()
    with redirect_stdout(text):
        assert main([str(scene), "-o", str(out), "--json", *flags]) == 0
    return json.loads(text.getvalue())


@pytest.fixture(scope="module")
def placed(tmp_path_factory, paper_scene_path: Path) -> dict:
    out = tmp_path_factory.mktemp("placed") / "p.plan"
    return _plan(out, paper_scene_path, "--beacon", "points", "--placement", "localize")


def _files(report: dict) -> list[str]:
    return [f for s in report["mission"]["sorties"] for f in s["files"]]


def test_placement_localizes_99_percent_on_a_shorter_tour(
    tmp_path: Path, paper_scene_path: Path, placed: dict, capsys
) -> None:
    assert main(["localize", str(paper_scene_path), "--mission", *_files(placed), "--json"]) == 0
    measured = json.loads(capsys.readouterr().out)
    assert measured["localizable_share"] >= 0.99
    assert measured["beacons"] == placed["placement"]["points"]
    target = _plan(tmp_path / "t.plan", paper_scene_path, "--target-share", "0.99")
    tour, shortest = placed["mission"]["length_m"], target["mission"]["length_m"]
    assert tour < shortest, (tour, shortest)
    print(f"placement: {tour:.0f} m, {measured['localizable_share']:.4f}; target: {shortest:.0f} m")


def test_the_tour_keeps_the_clearance_and_broadcasts_only_at_the_points(
    paper_scene_path: Path, placed: dict
) -> None:
    scene = load_scene(paper_scene_path)
    frame = scene.frame()
    ws = Workspace.from_scene(scene, frame)
    obstacles = shapely.union_all(ws.obstacles)
    fired = 0
    for f in _files(placed):
        mission = read_mission(f)
        items = mission.items
        nav = [it for it in items if it.command == cmd.NAV_WAYPOINT]
        x, y = frame.to_local(np.array([it.lon for it in nav]), np.array([it.lat for it in nav]))
        path = shapely.linestrings(np.column_stack([x, y]))
        assert shapely.distance(path, obstacles) >= 3.0 - 1e-6
        assert shapely.distance(path, ws.area.boundary) >= 3.0 - 1e-6
        assert not any(it.command == cmd.DO_SET_CAM_TRIGG_DIST for it in items)
        shots = [k for k, it in enumerate(items) if it.command == cmd.DO_DIGICAM_CONTROL]
        # Each broadcast follows the waypoint of its point, where the vehicle holds.
        assert all(items[k - 1].command == cmd.NAV_WAYPOINT and items[k - 1].params[0] >= 1.0
                   for k in shots)  # fmt: skip
        fired += len(shots)
        assert len(mission_beacons(mission, frame)) == len(shots)
    assert fired == placed["placement"]["points"] == placed["mission"]["beacon"]["count"]


def test_placement_without_nodes_covers_the_free_area(tmp_path: Path) -> None:
    scene = write_scene(tmp_path / "s.geojson", box(0, 0, 160, 120), [box(60, 40, 90, 70)])
    options = MissionOptions(beacon=BeaconSettings(mode="points"), placement="localize")
    plan = plan_mission(scene, options)
    assert plan.report.placement is not None and plan.report.placement.subject == "covered area"
    assert plan.report.localization is not None
    assert plan.report.localization.subject == "covered area"
    assert plan.report.localization.localizable_share >= 0.99
    assert plan.report.mission.clearance.min_to_obstacles_m >= 3.0


def test_collinear_points_get_one_off_their_line() -> None:
    # Candidates on the x axis first, one above: the 3-cover takes three on the line, which
    # cannot localize the target, so the one above is added.
    line = np.column_stack([np.arange(-20.0, 21.0, 10.0), np.zeros(5)])
    candidates = np.vstack([line, [[0.0, 20.0]]])
    target = np.array([[0.0, 5.0]])
    settings = LocalizeSettings()
    chosen, served = choose_points(target, candidates, settings, 30.0, 40.0)
    assert served.tolist() == [True]
    assert chosen[-1] and chosen[:-1].sum() >= 2
    beacons = np.column_stack([candidates[chosen], np.full(int(chosen.sum()), 30.0)])
    ws = Workspace(box(-50, -50, 50, 50), np.array([], dtype=object), target)
    assert localize(ws, beacons, settings).localizable == 1


def test_lattice_is_triangular_and_inside() -> None:
    free = box(0, 0, 100, 100).difference(box(40, 40, 60, 60))
    pts = lattice(free, 10.0)
    assert shapely.contains_xy(free, pts[:, 0], pts[:, 1]).all()
    rows = np.unique(np.round(pts[:, 1], 6))
    assert np.diff(rows) == pytest.approx(10.0 * np.sqrt(3) / 2)
    nearest = np.sort(np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1)), axis=1)[:, 1]
    assert nearest == pytest.approx(10.0)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--placement", "localize"], "--placement localize: broadcasts at chosen points, so "
         "it needs --beacon points (not distance)"),
        (["--placement", "localize", "--beacon", "points", "--target-share", "0.9"],
         "--target-share: --placement localize serves every node"),
        (["--placement", "localize", "--beacon", "points", "--altitude", "60"],
         "--altitude 60: at or above --range 50"),
    ],
)  # fmt: skip
def test_bad_placement_is_one_line_and_exit_2(
    tmp_path: Path, paper_scene_path: Path, capsys, flags: list[str], message: str
) -> None:
    assert main([str(paper_scene_path), "-o", str(tmp_path / "bad.plan"), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not list(tmp_path.iterdir())


def test_points_stay_in_the_part_of_c_free_home_can_reach(tmp_path: Path) -> None:
    # A wall cuts the area in two: the far half cannot be toured, so no point is put there.
    scene = write_scene(tmp_path / "s.geojson", box(0, 0, 200, 100), [box(95, -10, 105, 110)])
    options = MissionOptions(beacon=BeaconSettings(mode="points"), placement="localize")
    plan = plan_mission(scene, options)
    placement = plan.report.placement
    assert placement is not None and len(placement.points)
    home_x = plan.sorties[0].path[0, 0]
    side = np.sign(placement.points[:, 0] - 100.0)
    assert (side == np.sign(home_x - 100.0)).all()
    share = plan.report.localization.localizable_share
    assert 0.3 < share < 0.7  # the near half of the area samples, not the far one

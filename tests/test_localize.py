"""Does it localize: hand-computed geometry, the estimators, the report on the paper's scenario,
and `mission-gen localize` from a mission and from the log of its simulated flight."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from shapely.geometry import box

from geo.scene import load_scene
from mission.cli import main
from mission.localize import mission_beacons
from mission.plan import BeaconSettings, MissionOptions, PlanOptions, plan_mission
from planning.localize import LocalizeSettings, estimate, hear, localize
from planning.patterns import PATTERNS
from planning.workspace import Workspace
from tests.geojson_util import write_scene

ALT = 30.0
NODE = np.array([[10.0, 20.0]])
# Three beacons around the node, at 30 m altitude; their 3-D ranges by hand:
# (0, 0): sqrt(10^2 + 20^2 + 30^2) = sqrt(1400); (40, 10): sqrt(900 + 100 + 900) = sqrt(1900);
# (15, 50): sqrt(25 + 900 + 900) = sqrt(1825).
AROUND = np.array([[0.0, 0.0, ALT], [40.0, 10.0, ALT], [15.0, 50.0, ALT]])
RANGES = np.sqrt([1400.0, 1900.0, 1825.0])


def _estimates(beacons: np.ndarray, settings: LocalizeSettings | None = None,
               nodes: np.ndarray = NODE):  # fmt: skip
    settings = settings or LocalizeSettings()
    return hear(nodes, beacons, settings), estimate(nodes, beacons, settings)


def test_three_beacons_at_known_ranges_give_the_position_back():
    heard, est = _estimates(AROUND)
    assert heard.beacon.tolist() == [0, 1, 2]
    assert heard.measured_m == pytest.approx(RANGES, abs=1e-9)
    assert est.localizable.tolist() == [True]
    assert np.hypot(*(est.multilateration[0] - NODE[0])) < 1e-6
    # The range-free baseline: the centroid of the three, (55/3, 20).
    assert est.centroid[0] == pytest.approx([55.0 / 3.0, 20.0])


def test_collinear_beacons_are_refused():
    line = np.array([[0.0, 0.0, ALT], [10.0, 5.0, ALT], [20.0, 10.0, ALT], [30.0, 15.0, ALT]])
    _, est = _estimates(line)
    assert est.heard.tolist() == [4]
    assert est.spread_m[0] < 1e-9
    assert est.localizable.tolist() == [False]
    assert np.isnan(est.multilateration).all()
    # The threshold is on the smallest singular value of the centred positions: one beacon moved
    # 1 m across the line gives at most sqrt(0.75) m (its centred offsets -1/4, 3/4, -1/4, -1/4).
    bent = line.copy()
    bent[1, :2] += np.array([-1.0, 2.0]) / math.sqrt(5.0)
    spread = _estimates(bent)[1].spread_m[0]
    assert 0.5 < spread <= math.sqrt(0.75) + 1e-9
    assert _estimates(bent, LocalizeSettings(min_spread_m=0.5))[1].localizable[0]
    assert not _estimates(bent, LocalizeSettings(min_spread_m=2.0))[1].localizable[0]


def test_a_node_beyond_the_range_is_not_localizable():
    # Every beacon 40 m away horizontally at 30 m altitude: 50 m in 3-D, just within R = 50.
    angles = np.radians([0.0, 120.0, 240.0])
    ring = np.column_stack([10 + 40 * np.cos(angles), 20 + 40 * np.sin(angles), [ALT] * 3])
    assert _estimates(ring, LocalizeSettings(range_m=50.0 + 1e-6))[1].localizable[0]
    _, est = _estimates(ring, LocalizeSettings(range_m=49.9))
    assert est.heard.tolist() == [0] and not est.localizable[0]
    assert np.isnan(est.centroid).all()


def test_range_noise_and_shadowing_are_seeded_and_change_the_result():
    rng = np.random.default_rng(1)
    beacons = np.column_stack([rng.uniform(-60, 60, (40, 2)), np.full(40, ALT)])
    noisy = LocalizeSettings(range_noise_m=1.0, seed=3)
    a, b = _estimates(beacons, noisy)[1], _estimates(beacons, noisy)[1]
    assert np.array_equal(a.multilateration, b.multilateration)
    error = np.hypot(*(a.multilateration[0] - NODE[0]))
    assert 1e-3 < error < 2.0
    shadowed = LocalizeSettings(shadowing_db=6.0, seed=3)
    assert _estimates(beacons, shadowed)[1].heard[0] != _estimates(beacons)[1].heard[0]


def test_tall_obstacles_block_only_with_blocking():
    ws = Workspace(
        box(-100, -100, 100, 100), np.array([box(20, -5, 30, 45)], dtype=object), nodes=NODE
    )  # fmt: skip  (between the node and the beacon at (40, 10))
    assert localize(ws, AROUND).localizable == 1
    blocked = localize(ws, AROUND, LocalizeSettings(blocking=True), per_node=True)
    assert blocked.localizable == 0 and blocked.per_node.heard.tolist() == [2]


def test_covered_area_without_nodes():
    ws = Workspace(box(0, 0, 100, 100), np.zeros(0, dtype=object))
    xs = np.arange(0.0, 101.0, 10.0)
    lanes = np.array([(x, y, ALT) for x in xs for y in xs])
    report = localize(ws, lanes)
    assert report.subject == "covered area" and report.sample_spacing_m == 5.0
    assert report.useful == 400 and report.localizable_share == 1.0
    far = localize(ws, lanes + [300.0, 0.0, 0.0])  # every beacon 200 m or more away
    assert far.localizable == 0 and far.error.mean_m is None


def test_the_paper_scenario_at_50_m(paper_scene_path):
    """The default plan at 50 m cells: nearly every useful node hears 3 non-collinear beacons
    (cells the paper leaves mixed are mostly within R of a lane), the estimates are exact
    without noise, and the centroid is metres off."""
    plan = plan_mission(paper_scene_path, MissionOptions(planning=PlanOptions(cell_size=50.0)))
    r = plan.report.localization
    assert r.subject == "nodes" and (r.nodes, r.useful) == (300, 267)
    assert r.beacons == plan.report.mission.beacon.count
    assert r.localizable_share > plan.report.planning.localizable_nodes / r.useful
    assert 0.9 < r.localizable_share <= 1.0 and r.localized == r.localizable
    assert r.error.max_m < 1e-6 and r.centroid_error.mean_m > 1.0
    assert json.loads(json.dumps(plan.report.to_json()))["localization"]["useful"] == 267
    # The beacons predicted from the written missions are the plan's own, but where a run ends
    # exactly `every` metres after its last broadcast (then a rounding decides: 5 - 1e-9 m).
    for sortie in plan.sorties:
        predicted = mission_beacons(sortie.mission, plan.frame)
        assert (predicted[:, 2] == ALT).all()
        gap = cKDTree(sortie.beacons).query(predicted[:, :2])[0]
        assert gap.max() < 1e-6 and 0 <= len(sortie.beacons) - len(predicted) <= 1


def test_per_point_beacons_are_predicted_at_their_waypoints(paper_scene_path):
    options = MissionOptions(planning=PlanOptions(cell_size=50.0),
                             beacon=BeaconSettings(mode="points", every=10.0))  # fmt: skip
    plan = plan_mission(paper_scene_path, options)
    for sortie in plan.sorties:
        predicted = mission_beacons(sortie.mission, plan.frame)
        assert predicted.shape == (len(sortie.beacons), 3)
        assert np.abs(predicted[:, :2] - sortie.beacons).max() < 1e-6


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_localize_from_the_log_of_a_simulated_flight_matches_the_mission(tmp_path, capsys):
    rng = np.random.default_rng(7)
    nodes = rng.uniform(0, 200, (120, 2))
    area = write_scene(tmp_path / "field.geojson", box(0, 0, 200, 150),
                       [box(80, 60, 110, 90)], nodes[nodes[:, 1] < 150])  # fmt: skip
    rc, _, err = _run(capsys, "plan", str(area), "--cell-size", "25", "--resolution", "10",
                      "--max-items", "2000", "-o", str(tmp_path / "m.plan"))  # fmt: skip
    assert rc == 0, err
    rc, out, err = _run(capsys, "simulate", str(tmp_path / "m.plan"), "--tlog",
                        str(tmp_path / "m.tlog"))  # fmt: skip
    assert rc == 0, err
    reports = {}
    for source in ("--mission", "--tlog"):
        path = tmp_path / ("m.plan" if source == "--mission" else "m.tlog")
        rc, out, err = _run(capsys, "localize", str(area), source, str(path), "--json")
        assert rc == 0, err
        reports[source] = json.loads(out)
    m, t = reports["--mission"], reports["--tlog"]
    assert m["beacons"] > 100 and abs(t["beacons"] - m["beacons"]) <= 0.02 * m["beacons"]
    assert 0.5 < m["localizable_share"]
    assert t["localizable_share"] == pytest.approx(m["localizable_share"], abs=0.01)
    rc, text, _ = _run(capsys, "localize", str(area), "--mission", str(tmp_path / "m.plan"))
    assert f"localizable (>= 3 beacons, spread >= 1 m): {m['localizable']}" in text


def test_localize_per_node_with_lat_lon(tmp_path, capsys, paper_scene_path):
    plan = plan_mission(paper_scene_path, MissionOptions(planning=PlanOptions(cell_size=50.0)))
    plan.write(tmp_path / "p", ["plan"])
    files = sorted(str(p) for p in tmp_path.glob("p*.plan"))
    rc, out, err = _run(capsys, "localize", str(paper_scene_path), "--mission", *files,
                        "--json", "--per-node", "--range-noise", "0.5")  # fmt: skip
    assert rc == 0, err
    r = json.loads(out)
    assert r["localizable"] == plan.report.localization.localizable  # same beacons, same nodes
    rows = r["per_node"]
    assert len(rows) == r["useful"] == 267
    scene = load_scene(paper_scene_path)
    lat_lon = np.array([row["lat_lon"] for row in rows])
    west, south, east, north = scene.area.bounds
    assert (lat_lon[:, 0] >= south).all() and (lat_lon[:, 0] <= north).all()
    assert (lat_lon[:, 1] >= west).all() and (lat_lon[:, 1] <= east).all()
    errors = np.array([row["error_m"] for row in rows if row["localizable"]])
    assert errors.mean() == pytest.approx(r["error"]["mean_m"], abs=1e-3)
    assert 0 < r["error"]["mean_m"] < 0.5


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--mission", "missing.plan"], "missing.plan: cannot read"),
        (["--tlog", "AREA"], "not a MAVLink telemetry log"),
        (["--mission", "AREA"], "not a QGroundControl .plan"),
        (["--mission", "x.plan", "--range", "-1"], "--range"),
        ([], "one of the arguments --mission --tlog is required"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, capsys, paper_scene_path, argv, message):
    argv = [str(paper_scene_path) if a == "AREA" else str(tmp_path / a) if a.endswith(".plan")
            else a for a in argv]  # fmt: skip
    try:
        rc = main(["localize", str(paper_scene_path), *argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_compare_shows_the_papers_figures_only_for_its_scenario(capsys, paper_scene_path):
    rc, out, err = _run(capsys, "compare", str(paper_scene_path), "--cell-size", "50",
                        "--planner", "greedy")  # fmt: skip
    assert rc == 0, err
    assert "[" not in out and "the paper's Table 1" not in out
    rows = out.split("Local patterns at l = 50 m, r = 5 m (greedy)")[1].splitlines()[2:]
    rows = rows[: len(PATTERNS)]
    assert [r.split()[0] for r in rows] == [p.label for p in PATTERNS.values()]  # every one
    scan = rows[0].split()
    report = plan_mission(
        paper_scene_path,
        MissionOptions(planning=PlanOptions(cell_size=50.0, planner="greedy"), clearance=0.0),
    ).report
    assert int(scan[3]) == report.mission.beacon.count
    assert scan[4] == f"{100 * report.localization.localizable_share:.1f}"
    rc, out, _ = _run(capsys, "compare", str(paper_scene_path), "--cell-size", "50",
                      "--planner", "greedy", "--paper-reference")  # fmt: skip
    assert "[69]" in out and "[45700]" in out

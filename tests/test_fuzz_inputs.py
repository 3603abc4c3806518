"""Bad input of every kind, from tests/data/bad, generated files, every option and hypothesis
mutations: one line on stderr, exit 2, no traceback, no output file, the old outputs kept; a
flight log that is readable in part gives a clean audit of that part (exit 0)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geo.errors import InputError
from geo.scene import load_scene
from mission.cli import _parser, main
from mission.formats.plan import parse_plan
from mission.formats.waypoints import parse_waypoints
from planning.estimate import estimate
from planning.pipeline import PlanOptions, plan
from planning.workspace import Workspace
from tests.geojson_util import write_scene
from tests.paths import ARDUPILOT_TLOG, BAD_INPUTS, EXAMPLE

BASE_SCENE = BAD_INPUTS / "base.geojson"  # a 200 m field with a barn: plans in well under a second
BASE_PLAN = BAD_INPUTS / "base.plan"  # takeoff, one waypoint, RTL
CLEAN_LOG = BAD_INPUTS / "clean_flight.tlog"  # 50 positions of one vehicle
OLD = "old output\n"


def bad(ext: str) -> list[Path]:
    return sorted(
        p for p in BAD_INPUTS.glob(f"*.{ext}") if not p.name.startswith(("base", "clean"))
    )


def refused(capsys, *argv: str) -> str:
    """Run the CLI; it must exit 2 with exactly one line on stderr. That line."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (argv, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture()
def outputs(tmp_path: Path) -> Path:
    """An output directory holding an earlier run's mission set: it must survive every refusal."""
    out = tmp_path / "out"
    out.mkdir()
    for name in ("area.plan", "area_1.plan", "area_2.plan", "area.waypoints"):
        (out / name).write_text(OLD)
    return out


def kept(out: Path) -> None:
    assert sorted(p.name for p in out.iterdir()) == [
        "area.plan",
        "area.waypoints",
        "area_1.plan",
        "area_2.plan",
    ]
    assert all(p.read_text() == OLD for p in out.iterdir())


def plan_refused(capsys, outputs: Path, scene: Path | str, *options: str) -> str:
    line = refused(
        capsys,
        "plan",
        str(scene),
        "-o",
        str(outputs / "area.plan"),
        "--format",
        "plan",
        "waypoints",
        *options,
    )
    kept(outputs)
    return line


# --- files -------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", bad("geojson"), ids=lambda p: p.name)
def test_bad_scene_is_refused_in_one_line(path: Path, capsys, outputs: Path) -> None:
    line = plan_refused(capsys, outputs, path)
    assert str(path) in line


def test_scene_messages_name_the_problem(capsys, outputs: Path) -> None:
    said = {p.stem: plan_refused(capsys, outputs, p) for p in bad("geojson")}
    assert "malformed crs member" in said["crs_string"]
    assert "not numeric" in said["coordinate_true"] and "not numeric" in said["coordinate_string"]
    assert "(launch)" in said["home_in_obstacle"] and "(barn)" in said["home_in_obstacle"]
    assert "(launch)" in said["home_5km_away"] and "km from the area" in said["home_5km_away"]
    assert "nested too deeply" in said["deep_nesting"]


@pytest.mark.parametrize("path", bad("plan") + bad("waypoints"), ids=lambda p: p.name)
def test_bad_mission_file_is_refused_by_every_reader(path: Path, capsys, tmp_path: Path) -> None:
    tlog = tmp_path / "flight.tlog"
    assert str(path) in refused(capsys, "simulate", str(path), "--tlog", str(tlog))
    assert not tlog.exists()
    assert str(path) in refused(capsys, "replay", str(CLEAN_LOG), "--plan", str(path))


@pytest.mark.parametrize("fmt", ["plan", "waypoints"])
def test_a_mission_over_65535_items_is_refused_when_read(fmt: str, capsys, tmp_path: Path) -> None:
    """MISSION_COUNT.count is a uint16_t: no vehicle can hold it, no tlog of it can be written."""
    n = 65_536
    path = tmp_path / f"big.{fmt}"
    if fmt == "plan":
        doc = json.loads(BASE_PLAN.read_text())
        doc["mission"]["items"] = doc["mission"]["items"][1:2] * n
        path.write_text(json.dumps(doc))
    else:
        line = "1\t0\t3\t16\t0\t0\t0\t0\t36.0001\t120.12\t20\t1"
        path.write_text(
            "\n".join(["QGC WPL 110", "0\t1\t0\t16\t0\t0\t0\t0\t36\t120.12\t0\t1", *[line] * n])
            + "\n"
        )
    assert "65535" in refused(capsys, "simulate", str(path))


# --- flight logs -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["empty.tlog", "garbage.tlog"])
def test_unreadable_log_is_refused(name: str, capsys) -> None:
    assert "no valid MAVLink frame" in refused(capsys, "replay", str(BAD_INPUTS / name))


def replay_json(capsys, *argv: str) -> dict:
    code = main(["replay", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and "Traceback" not in err, err
    return json.loads(out)


@pytest.mark.parametrize(
    "name, counter",
    [("timestamp_max.tlog", "ignored_bad_time"), ("latitude_200.tlog", "ignored_bad_position")],
)
def test_a_corrupt_record_is_left_out_of_a_clean_audit(name: str, counter: str, capsys) -> None:
    clean = replay_json(capsys, str(CLEAN_LOG))
    r = replay_json(capsys, str(BAD_INPUTS / name))
    assert r["clean"] and r["samples"][counter] == 1
    assert r["duration_s"] == clean["duration_s"] and r["distance_m"] == clean["distance_m"]


@pytest.mark.parametrize("cut", [1, 2, 3, 5, 7, 8, 11, 13, 17, 19])
def test_a_log_cut_at_its_front_is_read_from_its_next_whole_record(
    cut: int, capsys, tmp_path: Path
) -> None:
    """300 kB from the middle of the real flight, starting `cut` bytes into a record."""
    data = ARDUPILOT_TLOG.read_bytes()[1_000_000:1_300_000]
    whole = tmp_path / "whole.tlog"
    whole.write_bytes(data)
    r0 = replay_json(capsys, str(whole))
    start = 1_000_000
    cut_log = tmp_path / "cut.tlog"
    cut_log.write_bytes(
        ARDUPILOT_TLOG.read_bytes()[start + r0["skipped_bytes"] + cut : start + 300_000]
    )
    r = replay_json(capsys, str(cut_log))
    assert r["skipped_bytes"] > 0 and r["clean"]
    assert r0["messages"] - 2 <= r["messages"] < r0["messages"]  # the torn record, at most
    assert r["samples"]["used"] >= r0["samples"]["used"] - 1


def test_distance_is_measured_in_the_logs_own_frame(capsys, tmp_path: Path) -> None:
    """An area far away changes the audit's frame, not the distance flown."""
    far = write_scene(tmp_path / "far.geojson", shapely.box(0, 0, 100, 100), lat0=36.5, lon0=121.0)
    own = replay_json(capsys, str(CLEAN_LOG))
    code = main(["replay", str(CLEAN_LOG), "--area", str(far), "--json"])
    out, _ = capsys.readouterr()
    assert code == 1  # every position far from that area
    assert json.loads(out)["distance_m"] == own["distance_m"]


# --- options -----------------------------------------------------------------------------------


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser, _ = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _number_options() -> list[tuple[str, str, str]]:
    """(command, option, kind) for every option of plan, simulate, replay and sim-vehicle that
    reads a number."""
    found = []
    for command in ("plan", "simulate", "replay", "sim-vehicle"):
        for action in _subparsers()[command]._actions:
            if action.option_strings and action.type is not None and action.type is not str:
                found.append((command, action.option_strings[0], action.type.__name__))
    return found


NUMBER_OPTIONS = _number_options()
FIRST_ARGUMENT = {
    "plan": [str(BASE_SCENE)],
    "simulate": [str(BASE_PLAN)],
    "replay": [str(CLEAN_LOG)],
    "sim-vehicle": [],
}


def _not_numbers(kind: str) -> list[str]:
    if kind in ("name_value",):
        return ["iter_max=nan", "iter_max=inf"]
    if kind in ("int", "non_negative_int") or "id" in kind:
        return ["nan", "1.5", "1e999"]
    return ["nan", "inf", "-inf", "1e999", "nan,0", "0,inf"][
        : 6 if "," in kind or kind in ("wind_vector", "numbers") else 4
    ]


@pytest.mark.parametrize(
    "command, option, kind", NUMBER_OPTIONS, ids=[f"{c} {o}" for c, o, _ in NUMBER_OPTIONS]
)
def test_nan_and_infinity_are_refused_by_every_number_option(
    command: str, option: str, kind: str, capsys, outputs: Path
) -> None:
    for text in _not_numbers(kind):
        extra = ["-o", str(outputs / "area.plan")] if command == "plan" else []
        if command == "plan" and option == "--planner-param":
            extra += ["--planner", "aca"]
        line = refused(capsys, command, *FIRST_ARGUMENT[command], *extra, f"{option}={text}")
        assert option in line or text in line  # the flag, or (a planner parameter) the value
        kept(outputs)


@pytest.mark.parametrize(
    "options, said",
    [
        (["--tolerance", "1e6"], "tolerance 1e+06 m is more than 0.1 of the 25 m cell size"),
        (["--altitude", "100000"], "--allow-high"),
        (["--altitude", "121"], "above the 120 m ceiling"),
        (["--speed", "1000"], "above the 20 m/s"),
        (["--script-id", "-1"], "--script-id"),
        (["--cell-size", "1e-3"], "cells at 0.001 m"),
        (["--cell-size", "1e-300"], "inf cells at 1e-300 m"),
        (["--resolution", "0.01"], "beacon broadcasts, one every 0.01 m"),
        (["--max-cells", "10"], "(limit 10, --max-cells)"),
        (["--endurance", "0.01", "--max-sorties", "3"], "(limit 3, --max-sorties)"),
        (["--resolution", "0.05", "--beacon-every", "0.01", "--max-points", "1e5"], "broadcasts"),
        (["--max-points", "0.5"], "--max-points"),
    ],
)
def test_out_of_range_plan_options_are_refused(
    options: list[str], said: str, capsys, outputs: Path
) -> None:
    assert said in plan_refused(capsys, outputs, BASE_SCENE, *options)


def test_a_50_km_square_at_5_m_is_refused_with_its_estimate(
    capsys, outputs: Path, tmp_path: Path
) -> None:
    square = write_scene(tmp_path / "square.geojson", shapely.box(0, 0, 50_000, 50_000))
    line = plan_refused(capsys, outputs, square, "--cell-size", "5")
    assert "1e8 cells at 5 m" in line and "GB" in line and "--max-cells" in line


def test_the_papers_scene_at_resolution_1_cm_is_refused(capsys, outputs: Path) -> None:
    """One broadcast per r along 1.7e4 km of local trajectories (the issue: over 600 s)."""
    line = plan_refused(capsys, outputs, EXAMPLE, "--resolution", "0.01")
    assert "beacon broadcasts" in line and "--max-points" in line
    line = plan_refused(capsys, outputs, EXAMPLE, "--resolution", "0.005", "--beacon", "none")
    assert "trajectory points" in line and "--max-points" in line


@pytest.mark.parametrize("cell, r", [(25.0, 5.0), (50.0, 5.0), (20.0, 2.0)])
def test_the_estimate_counts_the_grid_and_bounds_the_trajectory(cell: float, r: float) -> None:
    """The figures the limits are checked on: the grid's cells exactly, the complete trajectory's
    points from above, within a factor of 2."""
    scene = load_scene(EXAMPLE)
    ws = Workspace.from_scene(scene, scene.frame())
    x0, y0, x1, y1 = ws.area.bounds
    options = PlanOptions(cell_size=cell, resolution=r)
    est = estimate(x1 - x0, y1 - y0, ws.free.area, cell, r, options.tolerance)
    result = plan(ws, options)
    assert est.cells == result.grid.size
    assert len(result.trajectory.points) <= est.points <= 2 * len(result.trajectory.points)


def test_altitude_above_the_ceiling_plans_with_allow_high(capsys, tmp_path: Path) -> None:
    out = tmp_path / "high.plan"
    argv = ["plan", str(BASE_SCENE), "-o", str(out), "--altitude", "150", "--allow-high", "--json"]
    assert main(argv) == 0
    sorties = json.loads(capsys.readouterr().out)["mission"]["sorties"]  # one or several files
    for f in (Path(s["files"][0]) for s in sorties):
        items = json.loads(f.read_text())["mission"]["items"]
        assert max(it["params"][6] for it in items if it["frame"] == 3) == 150


@pytest.mark.parametrize(
    "command, options",
    [
        ("sim-vehicle", ["--wind", "nan,0"]),
        ("sim-vehicle", ["--gps-noise", "nan"]),
        ("sim-vehicle", ["--speed", "1e9"]),
        ("sim-vehicle", ["--home", "1,2,1e308"]),
        ("sim-vehicle", ["--connect", "udpout:no-such-host.invalid:14550"]),
        ("simulate", [str(BASE_PLAN), "--speed", "1e9"]),
        ("simulate", [str(BASE_PLAN), "--wind", "1e9,0"]),
    ],
)
def test_vehicle_options_are_refused_before_any_flight(
    command: str, options: list[str], capsys
) -> None:
    refused(capsys, command, *options)


# --- mutations ---------------------------------------------------------------------------------

_LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.text(max_size=8),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([10**400, -1e308, 200.0]),
)
_VALUES = st.recursive(
    _LEAVES,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=6,
)


def _paths(doc: object, at: tuple = ()) -> list[tuple]:
    """Every place in a JSON document a value can be replaced."""
    found = [at]
    if isinstance(doc, dict):
        for k, v in doc.items():
            found += _paths(v, (*at, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            found += _paths(v, (*at, i))
    return found


def _replaced(doc: object, at: tuple, value: object) -> object:
    if not at:
        return value
    doc = json.loads(json.dumps(doc))
    parent = doc
    for key in at[:-1]:
        parent = parent[key]
    parent[at[-1]] = value
    return doc


def _dumps(doc: object) -> str:
    try:
        return json.dumps(doc)  # NaN and Infinity as JSON's common extension, as some tools write
    except (ValueError, OverflowError):
        return "{"


SCENE_DOC = json.loads(BASE_SCENE.read_text())
PLAN_DOC = json.loads(BASE_PLAN.read_text())
FUZZ = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _one_line_or_read(read, text: str) -> None:
    try:
        read(text)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc)


@FUZZ
@given(st.sampled_from(_paths(SCENE_DOC)), _VALUES)
def test_mutated_scene_reads_or_is_refused_in_one_line(tmp_path: Path, at: tuple, value) -> None:
    path = tmp_path / "mutated.geojson"

    def read(text: str) -> None:
        path.write_text(text)
        scene = load_scene(path)
        assert all(math.isfinite(v) for v in scene.area.bounds)
        assert np.isfinite(scene.nodes).all()

    _one_line_or_read(read, _dumps(_replaced(SCENE_DOC, at, value)))


@FUZZ
@given(st.sampled_from(_paths(PLAN_DOC)), _VALUES)
def test_mutated_plan_reads_or_is_refused_in_one_line(at: tuple, value) -> None:
    def read(text: str) -> None:
        mission = parse_plan(text, "mutated.plan")
        assert 0 < mission.cruise_speed <= 100 and len(mission.items) <= 65535

    _one_line_or_read(read, _dumps(_replaced(PLAN_DOC, at, value)))


WAYPOINTS = (BAD_INPUTS / "altitude_1e308.waypoints").read_text().replace("1e308", "20")


@FUZZ
@given(st.integers(0, len(WAYPOINTS) - 1), st.text(max_size=12))
def test_mutated_waypoints_read_or_are_refused_in_one_line(at: int, text: str) -> None:
    _one_line_or_read(
        lambda t: parse_waypoints(t, "mutated.waypoints"),
        WAYPOINTS[:at] + text + WAYPOINTS[at + 1 :],
    )

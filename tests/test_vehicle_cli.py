"""`mission-gen simulate` and the .tlog it records, read back with pymavlink independently."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from mission.cli import main
from mission.formats.plan import dumps_plan
from mission.logs.tlog import SIM_EPOCH, TlogWriter
from tests.paths import EXAMPLE, MISSION_PLANNER_FILE
from tests.vehicle_util import DIGICAM, JUMP, LAND, TAKEOFF, TRIGG_DIST, WAYPOINT, do, mission, nav


def write_plan(m, path: Path) -> None:
    path.write_text(dumps_plan(m))


def read_back(path: Path) -> list:
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    msgs = []
    while (m := conn.recv_msg()) is not None:
        msgs.append(m)
    conn.close()
    return msgs


def run_json(capsys, *argv: str) -> tuple[int, dict, str]:
    code = main(["simulate", *argv, "--json"])
    out = capsys.readouterr()
    return code, json.loads(out.out) if out.out else {}, out.err


def test_simulate_flies_every_waypoint_of_the_mission_planner_file(capsys) -> None:
    code, report, err = run_json(capsys, str(MISSION_PLANNER_FILE))
    assert code == 0
    assert (
        report["items"] == 6 and report["items_reached"] == 6 and report["items_not_reached"] == []
    )
    assert report["distance_m"] > 800 and report["flight_time_s"] > 100
    assert "below ground" in err  # its waypoints are 100 m AMSL under a 584 m home


@pytest.mark.parametrize(
    "firmware, camera", [("ardupilot", "CAMERA_FEEDBACK"), ("px4", "CAMERA_TRIGGER")]
)
def test_tlog_holds_the_vehicle_telemetry(
    tmp_path: Path, capsys, firmware: str, camera: str
) -> None:
    plan = tmp_path / "m.plan"
    items = [
        nav(TAKEOFF),
        do(TRIGG_DIST, 10, 0, 1),
        nav(WAYPOINT, 120, 0),
        nav(WAYPOINT, 120, 40),
        do(TRIGG_DIST, 0),
        do(DIGICAM, 0, 0, 0, 0, 1),
        nav(LAND, here=True),
    ]
    write_plan(mission(*items, firmware=firmware), plan)
    tlog = tmp_path / "m.tlog"
    code, report, _ = run_json(capsys, str(plan), "--tlog", str(tlog))
    assert code == 0 and report["tlog"]["path"] == str(tlog)
    msgs = read_back(tlog)
    assert len(msgs) == report["tlog"]["records"]
    assert {m.get_type() for m in msgs} >= {
        "HEARTBEAT",
        "GLOBAL_POSITION_INT",
        "MISSION_CURRENT",
        "MISSION_ITEM_REACHED",
        camera,
    }
    assert all((m.get_srcSystem(), m.get_srcComponent()) == (1, 1) for m in msgs)
    assert all(m.get_msgbuf()[0] == 0xFD for m in msgs)  # MAVLink 2 frames
    times = [m._timestamp for m in msgs]
    assert times == sorted(times) and times[0] == pytest.approx(SIM_EPOCH)
    duration = report["flight_time_s"]
    positions = [m for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"]
    assert len(positions) == pytest.approx(duration * 10 + 1, abs=1)
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert len(beats) == pytest.approx(duration, abs=2)
    assert beats[0].autopilot == (3 if firmware == "ardupilot" else 12) and beats[0].type == 2
    first = 1 if firmware == "ardupilot" else 0
    reached = [m.seq for m in msgs if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == list(range(first, first + len(items)))
    shots = [m for m in msgs if m.get_type() == camera]
    assert len(shots) == report["beacon_broadcasts"] == len(report["broadcasts"])
    if camera == "CAMERA_FEEDBACK":
        for shot, b in zip(shots, report["broadcasts"]):
            assert (shot.lat * 1e-7, shot.lng * 1e-7) == pytest.approx(
                (b["lat"], b["lon"]), abs=2e-7
            )
    done = [m for m in msgs if m.get_type() == "MISSION_CURRENT"][-1]
    assert done.mission_state == 5  # MISSION_STATE_COMPLETE


def test_endless_jump_exits_1_at_the_time_limit(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "loop.plan"
    write_plan(
        mission(
            nav(TAKEOFF),
            nav(WAYPOINT, 40, 0),
            nav(WAYPOINT, 0, 0),
            do(JUMP, 2, -1),
            nav(LAND, here=True),
        ),
        plan,
    )
    code, report, _ = run_json(capsys, str(plan), "--max-time", "120")
    assert code == 1 and report["ended"] == "time limit" and report["items_not_reached"] == [5]


def test_bad_inputs_fail_in_one_line_without_output(tmp_path: Path, capsys) -> None:
    code = main(["simulate", str(tmp_path / "missing.plan")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "missing.plan" in err
    garbage = tmp_path / "garbage.plan"
    garbage.write_bytes(os.urandom(300))
    code = main(["simulate", str(garbage)])
    assert code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1
    code = main(["simulate", str(MISSION_PLANNER_FILE), "--tlog", str(tmp_path / "no" / "x.tlog")])
    err = capsys.readouterr().err
    assert code == 2 and "does not exist" in err and not (tmp_path / "no").exists()
    assert main(["simulate", str(MISSION_PLANNER_FILE), "--wind", "north"]) == 2
    assert "--wind" in capsys.readouterr().err


def test_tlog_writer_keeps_raw_frames_and_never_leaves_half_a_log(tmp_path: Path) -> None:
    path = tmp_path / "w.tlog"
    with TlogWriter(path, system=7, component=9) as w:
        w.write(w.mav.heartbeat_encode(6, 8, 0, 0, 0), 1000.0)
        raw = w.mav.statustext_encode(6, b"hello").pack(w.mav)
        w.write(raw, 1000.5)
    msgs = read_back(path)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "STATUSTEXT"]
    assert [m._timestamp for m in msgs] == [1000.0, 1000.5]
    assert (
        msgs[1].get_msgbuf() == raw
        and msgs[0].get_srcSystem() == 7
        and msgs[0].get_srcComponent() == 9
    )
    broken = tmp_path / "broken.tlog"
    with pytest.raises(RuntimeError):
        with TlogWriter(broken) as w:
            w.write(w.mav.heartbeat_encode(2, 3, 0, 0, 0), 1.0)
            raise RuntimeError("link died")
    assert not broken.exists() and [p.name for p in tmp_path.iterdir()] == ["w.tlog"]


@pytest.fixture(scope="module")
def loiter_plan(tmp_path_factory) -> Path:
    """The paper scenario at 50 m cells, ending with NAV_LOITER_UNLIM (`--end loiter`)."""
    path = tmp_path_factory.mktemp("loiter") / "l.plan"
    options = ["--cell-size", "50", "--resolution", "50", "--end", "loiter", "-o", str(path)]
    assert main([str(EXAMPLE), *options]) == 0
    return path


def test_a_loiter_ended_mission_finishes_holding_its_last_item(loiter_plan: Path, capsys) -> None:
    assert (
        json.loads(loiter_plan.read_text())["mission"]["items"][-1]["command"] == 17
    )  # NAV_LOITER_UNLIM
    code, report, _ = run_json(capsys, str(loiter_plan))
    assert code == 0 and report["ended"] == "loiter"
    assert report["items_reached"] == report["items"] and report["items_not_reached"] == []
    assert 0 < report["flight_time_s"] < 3600 and report["beacon_broadcasts"] > 0


def test_null_params_as_qgroundcontrol_writes_them_are_flown(
    loiter_plan: Path, tmp_path: Path, capsys
) -> None:
    doc = json.loads(loiter_plan.read_text())
    speed = [it for it in doc["mission"]["items"] if it["command"] == 178]  # DO_CHANGE_SPEED
    assert speed
    _, cruise, _ = run_json(capsys, str(loiter_plan))
    edited = tmp_path / "edited.plan"
    times = []
    for kind in (1, None):  # ground speed; null (NaN): the default, ground speed
        for it in speed:
            it["params"][:2] = [kind, 8.0]
        edited.write_text(json.dumps(doc))
        code, report, err = run_json(capsys, str(edited))
        assert code == 0 and "Traceback" not in err and report["items_not_reached"] == []
        times.append(report["flight_time_s"])
    assert times[0] == times[1] < 0.8 * cruise["flight_time_s"]
    k = next(
        k for k, it in enumerate(doc["mission"]["items"]) if it["command"] == 16
    )  # NAV_WAYPOINT
    doc["mission"]["items"][k]["params"][4] = None  # its latitude: no position to fly to
    edited.write_text(json.dumps(doc))
    code, report, err = run_json(capsys, str(edited))
    assert code == 2 and report == {} and len(err.strip().splitlines()) == 1 and f"item {k}" in err

"""`mission-gen replay`: servo broadcasts counted as PWM edges, script broadcasts flagged as
unauditable, and a final NAV_LOITER_UNLIM counted as reached when the flight ends holding it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mission.cli import main
from mission.formats.plan import dumps_plan
from mission.logs.tlog import TlogWriter
from mission.model import Mission
from tests.vehicle_util import FRAME, SCRIPT, SERVO, TAKEOFF, WAYPOINT, do, mission, nav

LOITER_UNLIM = 17


def replay(capsys, *argv: str) -> dict:
    main(["replay", *argv, "--json"])
    return json.loads(capsys.readouterr().out)


def simulate(m: Mission, d: Path, name: str, capsys) -> tuple[Path, Path, dict]:
    plan, tlog = d / f"{name}.plan", d / f"{name}.tlog"
    plan.write_text(dumps_plan(m))
    assert main(["simulate", str(plan), "--tlog", str(tlog), "--json"]) == 0
    return plan, tlog, json.loads(capsys.readouterr().out)


def test_servo_edges_are_the_simulated_broadcasts(tmp_path: Path, capsys) -> None:
    items = [nav(TAKEOFF, alt=10.0, here=True)]
    for k in range(
        6
    ):  # each DO_SET_SERVO changes output 9: on at even legs, back to rest at odd ones
        items += [nav(WAYPOINT, 40.0 * (k + 1), 0.0), do(SERVO, 9, 1900 if k % 2 == 0 else 1100)]
    plan, tlog, sim = simulate(mission(*items), tmp_path, "servo", capsys)
    assert sim["beacon_broadcasts"] == 6
    r = replay(capsys, str(tlog), "--plan", str(plan))
    got = r["beacons"]
    assert got["count"] == sim["beacon_broadcasts"] and got["by_message"] == {"SERVO_OUTPUT_RAW": 6}
    for g, w in zip(got["broadcasts"], sim["broadcasts"]):
        assert g["time_s"] == pytest.approx(w["time_s"], abs=0.05) and g["index"] == 9
    assert got["notes"] == []
    bare = replay(capsys, str(tlog))
    assert bare["beacons"]["count"] == 0 and "without --plan" in bare["beacons"]["notes"][0]


def stream_tlog(path: Path, pwm: list[int]) -> None:
    """A vehicle streaming positions and SERVO_OUTPUT_RAW (output 9 at `pwm`, one value a sample) at 4 Hz."""
    lon, lat = FRAME.to_wgs84(10.0, 10.0)
    with TlogWriter(path) as w:
        for k, value in enumerate(pwm):
            t = 1000.0 + 0.25 * k
            if k % 4 == 0:
                w.write(w.mav.heartbeat_encode(2, 3, 0, 0, 0), t)
            w.write(
                w.mav.global_position_int_encode(
                    k * 250,
                    round(float(lat) * 1e7),
                    round(float(lon) * 1e7),
                    60000,
                    10000,
                    0,
                    0,
                    0,
                    0,
                ),
                t,
            )
            w.write(w.mav.servo_output_raw_encode(k * 250000, 0, *[1500] * 8, value), t)


@pytest.mark.parametrize(
    ("pwm", "edges"),
    [
        (
            [1900] * 40,
            0,
        ),  # held at the beacon PWM all along: no broadcast, whatever the message count
        ([1100] * 40, 0),
        ([1100] * 10 + [1900] * 5 + [1100] * 10 + [1900] * 3 + [1800] * 12, 2),
    ],
)
def test_a_periodic_servo_stream_counts_changes_only(tmp_path: Path, capsys, pwm, edges) -> None:
    tlog, plan = tmp_path / "stream.tlog", tmp_path / "one.plan"
    stream_tlog(tlog, pwm)
    plan.write_text(dumps_plan(mission(nav(TAKEOFF, alt=10.0, here=True), do(SERVO, 9, 1900))))
    b = replay(capsys, str(tlog), "--plan", str(plan))["beacons"]
    assert b["count"] == edges
    assert [x["time_s"] for x in b["broadcasts"]] == [
        0.25 * k for k in range(1, len(pwm)) if pwm[k] == 1900 != pwm[k - 1]
    ]
    assert any("already at 1900" in n for n in b["notes"]) == (pwm[0] == 1900)


def test_script_broadcasts_are_reported_unauditable(tmp_path: Path, capsys) -> None:
    m = mission(
        nav(TAKEOFF, alt=10.0, here=True),
        nav(WAYPOINT, 50.0, 0.0),
        do(SCRIPT, 1, 0),
        nav(WAYPOINT, 100.0, 0.0),
        do(SCRIPT, 1, 1),
    )
    plan, tlog, sim = simulate(m, tmp_path, "script", capsys)
    assert sim["beacon_commands"] == {"DO_SEND_SCRIPT_MESSAGE": 2}
    b = replay(capsys, str(tlog), "--plan", str(plan))["beacons"]
    assert b["count"] == 0 and any(
        "2 DO_SEND_SCRIPT_MESSAGE" in n and "cannot be audited" in n for n in b["notes"]
    )
    assert main(["replay", str(tlog), "--plan", str(plan)]) == 0
    assert "cannot be audited" in capsys.readouterr().out


def test_a_final_loiter_unlim_held_at_the_end_is_reached(tmp_path: Path, capsys) -> None:
    items = [
        nav(TAKEOFF, alt=10.0, here=True),
        nav(WAYPOINT, 60.0, 0.0),
        nav(LOITER_UNLIM, 60.0, 60.0),
    ]
    plan, tlog, sim = simulate(mission(*items), tmp_path, "loiter", capsys)
    assert sim["ended"] == "loiter" and sim["items_not_reached"] == []
    p = replay(capsys, str(tlog), "--plan", str(plan))["plan"]
    assert (
        p["items_not_reached"] == []
        and p["reached_by_position"] == [3]
        and p["items"] == sim["items"]
    )
    moved = tmp_path / "moved.plan"  # the same flight against a loiter 20 m from where it ended
    moved.write_text(dumps_plan(mission(*items[:2], nav(LOITER_UNLIM, 60.0, 80.0))))
    p = replay(capsys, str(tlog), "--plan", str(moved))["plan"]
    assert p["items_not_reached"] == [3] and p["reached_by_position"] == []


def test_planned_servo_beacons_are_pulses_that_every_log_shows(
    tmp_path: Path, capsys, paper_scene_path
) -> None:
    """`--beacon-command servo` pulses the output (DO_REPEAT_SERVO), so each virtual beacon is an edge."""
    plan = tmp_path / "servo.plan"
    assert (
        main(
            [
                str(paper_scene_path),
                "--cell-size",
                "50",
                "--resolution",
                "50",
                "--beacon",
                "points",
                "--beacon-command",
                "servo",
                "-o",
                str(plan),
                "--json",
            ]
        )
        == 0
    )
    planned = json.loads(capsys.readouterr().out)["mission"]["sorties"][0]["beacons"]
    tlog = tmp_path / "servo.tlog"
    assert main(["simulate", str(plan), "--tlog", str(tlog), "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)
    assert sim["beacon_broadcasts"] == planned > 0
    r = replay(capsys, str(tlog), "--plan", str(plan))
    assert r["beacons"]["count"] == planned and r["beacons"]["notes"] == []

"""A whole split plan flown in order: the sortie set found by its base name, `simulate BASE`
offline, `upload BASE --start --wait` against `sim-vehicle`, the flight-time estimate behind
--wait. Networked tests on 127.0.0.1 only, bounded, every process killed at the end.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import numpy as np
import pytest

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.cli import main
from mission.commands import GLOBAL_FRAMES, is_nav
from mission.firmware import FIRMWARES
from mission.fly.flight_time import estimate_s
from mission.fly.sim import fly, report
from mission.formats import read_mission
from mission.formats.sortie_set import find_sortie_files, mission_files, sortie_paths
from mission.logs.tlog import read_tlog
from tests.link_util import EXAMPLE, free_udp_port, output, sim_vehicle

# 28 items: three sorties (the trigger stays on across the r-long steps between cells)
SPLIT = ["--cell-size", "50", "--resolution", "50", "--speed", "10", "--max-items", "28"]


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def split_plan(request, tmp_path_factory) -> tuple[Path, dict]:
    """The paper scenario at 50 m cells, split into several sorties: the base name and the
    plan command's report."""
    base = tmp_path_factory.mktemp(request.param) / "paper"
    argv = [str(EXAMPLE), *SPLIT, "--firmware", request.param, "-o", str(base)]
    out = tmp_path_factory.mktemp("report") / "r.json"
    assert main([*argv, "--report", str(out)]) == 0
    return base, json.loads(out.read_text())["mission"]


# --- the sortie set -------------------------------------------------------------------------


def test_a_base_name_finds_its_sorties_in_numeric_order(tmp_path: Path) -> None:
    base = tmp_path / "out"
    paths = sortie_paths(base, ".plan", 12)
    assert [p.name for p in paths[:2]] == ["out_1.plan", "out_2.plan"]
    for p in reversed(paths):
        p.write_text("{}")
    (tmp_path / "out_x.plan").write_text("{}")  # not a sortie
    (tmp_path / "out_3.waypoints").write_text("")  # another format
    assert find_sortie_files(str(base)) == paths  # out_10 after out_9
    assert mission_files([str(paths[4]), str(base)]) == [paths[4], *paths]
    assert sortie_paths(base, ".plan", 1) == [tmp_path / "out.plan"]


def test_a_gap_two_kinds_of_output_or_nothing_is_one_line_of_bad_input(tmp_path: Path) -> None:
    base = tmp_path / "out"
    for k in (1, 2, 4):
        (tmp_path / f"out_{k}.plan").write_text("{}")
    with pytest.raises(InputError, match=r"sortie 3 of 4 is missing \(out_3.plan\)"):
        find_sortie_files(str(base))
    (tmp_path / "out_3.plan").write_text("{}")
    (tmp_path / "out.plan").write_text("{}")
    with pytest.raises(InputError, match="both out.plan and out_1.plan exist"):
        find_sortie_files(str(base))
    with pytest.raises(InputError, match="no such mission file, nor a sortie set"):
        find_sortie_files(str(tmp_path / "nothing"))
    (tmp_path / "solo.waypoints").write_text("")
    assert find_sortie_files(str(tmp_path / "solo")) == [tmp_path / "solo.waypoints"]


def test_upload_of_several_files_needs_start_and_wait(split_plan, capsys) -> None:
    base, _ = split_plan
    assert main(["upload", str(base), "--connect", f"udpin://127.0.0.1:{free_udp_port()}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "needs --start --wait" in err


# --- the flight-time estimate ---------------------------------------------------------------


def test_the_estimate_follows_the_planner_and_the_simulated_flight(split_plan) -> None:
    base, planned = split_plan
    files = find_sortie_files(str(base))
    assert len(files) == len(planned["sorties"]) >= 3
    for path, sortie in zip(files, planned["sorties"]):
        mission = read_mission(path)
        estimate = estimate_s(mission)
        flown = report(fly(mission))["flight_time_s"]
        assert estimate == pytest.approx(sortie["time_s"], rel=0.1)  # the planner's own model
        assert estimate == pytest.approx(flown, rel=0.25)  # an independent, kinematic flight


# --- simulate BASE --------------------------------------------------------------------------


def test_simulate_flies_every_sortie_in_order_and_reports_each(
    split_plan, tmp_path, capsys
) -> None:
    base, planned = split_plan
    tlog = tmp_path / "flight.tlog"
    assert main(["simulate", str(base), "--json", "--tlog", str(tlog)]) == 0
    result = json.loads(capsys.readouterr().out)
    files = find_sortie_files(str(base))
    sorties = result["sorties"]
    assert [s["mission"] for s in sorties] == [str(p) for p in files]
    assert result["battery_swaps"] == len(files) - 1
    for s, path in zip(sorties, files):
        assert s["ended"] == "landed" and s["items_not_reached"] == []
        assert s["items"] == len(FIRMWARES[s["firmware"]].reported_seqs(read_mission(path).items))
        assert Path(s["tlog"]["path"]).is_file()
    assert [Path(s["tlog"]["path"]).name for s in sorties] == [
        f"flight_{k}.tlog" for k in range(1, len(files) + 1)
    ]
    assert result["flight_time_s"] == pytest.approx(sum(s["flight_time_s"] for s in sorties))
    assert result["items_reached"] == result["items"] == sum(s["items"] for s in sorties)
    assert main(["simulate", str(base)]) == 0
    text = capsys.readouterr().out
    assert [f"sortie {k} of {len(files)}:" in text for k in range(1, len(files) + 1)] == [
        True
    ] * len(files)
    assert f"all {len(files)} sorties ({len(files) - 1} battery swaps)" in text


# --- upload BASE --start --wait -------------------------------------------------------------


def _nav_positions(path: Path) -> np.ndarray:
    """(lat, lon) of every NAV item with a position."""
    items = read_mission(path).items
    return np.array(
        [(it.lat, it.lon) for it in items
         if is_nav(it.command) and it.frame in GLOBAL_FRAMES and (it.lat, it.lon) != (0.0, 0.0)]
    )  # fmt: skip


@pytest.mark.timeout(240)
def test_upload_flies_every_sortie_and_the_log_covers_every_sortie(
    split_plan, tmp_path, capsys
) -> None:
    base, _ = split_plan
    firmware = read_mission(find_sortie_files(str(base))[0]).firmware
    files = find_sortie_files(str(base))
    port = free_udp_port()
    tlog = tmp_path / "vehicle.tlog"
    vehicle_args = ("--connect", f"udpout:127.0.0.1:{port}", "--speedup", "200",
                    "--autopilot", firmware, "--tlog", str(tlog), "--json")  # fmt: skip
    with sim_vehicle(tmp_path, *vehicle_args) as vehicle:
        argv = ["upload", str(base), "--connect", f"udpin://127.0.0.1:{port}", "--start",
                "--wait", "--battery-swap", "0.5", "--json"]  # fmt: skip
        rc = main(argv)
        captured = capsys.readouterr()
        err = captured.err.splitlines()
        assert rc == 0, captured.err
        vehicle.send_signal(signal.SIGTERM)
        assert vehicle.wait(timeout=20) == 0
        flown = json.loads(output(vehicle)[0])
    result = json.loads(captured.out)
    n = len(files)
    assert [s["source"] for s in result["sorties"]] == [str(p) for p in files]
    assert all(s["finished"] and s["started"] for s in result["sorties"])
    assert all(s["disarmed"] for s in result["sorties"][:-1])
    assert result["finished"] and err[-1].endswith("mission finished")
    assert f"{n} sorties" in err[-1]
    swaps = [line for line in err if "battery swap" in line]
    assert len(swaps) == n - 1 and all("starts in 0.5 s" in line for line in swaps)

    log = read_tlog(tlog)
    fw = FIRMWARES[firmware]
    expected = [s for p in files for s in fw.reported_seqs(read_mission(p).items)]
    assert [seq for _, seq in log.reached] == expected  # every sortie's items, in order
    assert flown["items_reached"] == len(expected) and flown["mission_finished"]
    frame = LocalFrame(float(log.lat[0]), float(log.lon[0]))
    track = np.column_stack(frame.to_local(log.lon, log.lat))
    for path in files:
        points = _nav_positions(path)
        xy = np.column_stack(frame.to_local(points[:, 1], points[:, 0]))
        gaps = np.min(np.hypot(*(xy[:, None, :] - track[None, :, :]).transpose(2, 0, 1)), axis=1)
        assert gaps.max() < 10.0, (path.name, gaps.max())  # the vehicle went to every waypoint
    rc = main(["replay", str(tlog), "--area", str(EXAMPLE), "--json"])
    audit = json.loads(capsys.readouterr().out)
    assert rc == 0 and audit["clean"] and audit["area"]["inside_obstacles"]["time_s"] == 0

"""The whole chain over 127.0.0.1: plan -> `sim-vehicle` (a subprocess) -> `upload` (MAVSDK) ->
from tests.paths import MISSION_PLANNER_FILE
flight -> the vehicle's .tlog audited by `replay`; with packet loss; with MAVProxy; bad inputs.

Ports are picked at runtime; every wait is bounded; every vehicle process is killed at the end.
"""

from __future__ import annotations

import dataclasses
import json
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from mission.cli import main
from mission.formats import read_mission
from mission.formats.plan import dumps_plan
from tests.link_util import (
    EXAMPLE,
    ROOT,
    as_tuples,
    download,
    expected_items,
    free_udp_port,
    output,
    sim_vehicle,
)
from tests.paths import MISSION_PLANNER_FILE

SPEEDUP = "200"


@pytest.fixture(scope="module")
def paper_plan(tmp_path_factory) -> Path:
    """The paper scenario at 50 m cells (r = 50 m, 10 m/s): one sortie of about 90 items."""
    path = tmp_path_factory.mktemp("plan") / "paper50.plan"
    options = "--cell-size 50 --resolution 50 --speed 10".split()
    assert main([str(EXAMPLE), *options, "-o", str(path)]) == 0
    return path


def _upload(
    capsys, plan: Path, port: int, *args: str, scheme: str = "udpin"
) -> tuple[int, str, list[str]]:
    """`mission-gen upload PLAN --connect SCHEME://127.0.0.1:PORT ARGS` in process:
    exit status, stdout, stderr lines."""
    rc = main(["upload", str(plan), "--connect", f"{scheme}://127.0.0.1:{port}", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err.splitlines()


def _flying_vehicle(tmp_path: Path, port: int, *args: str):
    """A vehicle sending to 127.0.0.1:PORT, fast, with its report as JSON on stdout."""
    return sim_vehicle(
        tmp_path, "--connect", f"udpout:127.0.0.1:{port}", "--speedup", SPEEDUP, "--json", *args
    )


def _held_by_mavsdk(port: int) -> list[tuple]:
    """The mission the vehicle holds, downloaded through MAVSDK (a link without loss)."""
    from mission.fly.upload import Session

    with Session(f"udpin://127.0.0.1:{port}", timeout_s=20) as session:
        session.connect()
        return as_tuples(session.mission_raw.download_mission())


def _replay(capsys, tlog: Path, plan: Path) -> tuple[int, dict]:
    rc = main(["replay", str(tlog), "--area", str(EXAMPLE), "--plan", str(plan), "--json"])
    return rc, json.loads(capsys.readouterr().out)


@pytest.mark.timeout(120)
def test_upload_start_wait_flies_the_paper_mission_and_its_log_replays_clean(
    paper_plan, tmp_path, capsys
):
    port = free_udp_port()
    tlog = tmp_path / "flight.tlog"
    with _flying_vehicle(tmp_path, port, "--tlog", str(tlog), "--exit-after-mission") as vehicle:
        rc, _, err = _upload(capsys, paper_plan, port, "--timeout", "30")
        assert rc == 0, err
        assert _held_by_mavsdk(port) == expected_items(paper_plan)

        rc, out, err = _upload(
            capsys, paper_plan, port, "--start", "--wait", "--timeout", "60", "--json"
        )
        assert rc == 0, err
        report = json.loads(out)
        n_items = len(read_mission(paper_plan).items)
        assert report["finished"] and report["started"]
        assert report["uploaded"]["mission"] == n_items + 1  # ArduPilot: home is item 0
        assert report["uploaded"]["fence"] > 0
        assert err[-1].startswith("mission-gen upload:") and "mission finished" in err[-1]
        assert vehicle.wait(timeout=30) == 0  # --exit-after-mission
        stdout, stderr = output(vehicle)
    flown = json.loads(stdout)
    assert flown["mission_finished"] and flown["stored"]["mission"] == n_items + 1
    assert "Traceback" not in stderr

    rc, audit = _replay(capsys, tlog, paper_plan)
    assert rc == 0 and audit["clean"] and audit["area"]["inside_obstacles"]["time_s"] == 0
    assert audit["plan"]["items_not_reached"] == []
    assert audit["beacons"]["count"] == flown["broadcasts"] > 0
    assert tlog.stat().st_size < 1_000_000


@pytest.mark.timeout(150)
def test_with_20_percent_loss_the_upload_succeeds_or_fails_cleanly(paper_plan, tmp_path, capsys):
    port = free_udp_port()
    tlog = tmp_path / "lossy.tlog"
    with _flying_vehicle(
        tmp_path, port, "--loss", "0.2", "--seed", "7", "--tlog", str(tlog)
    ) as vehicle:
        rc, out, err = _upload(
            capsys, paper_plan, port, "--start", "--wait", "--timeout", "90", "--json"
        )
        assert rc in (0, 1)
        assert len([line for line in err if "done" not in line]) == 1  # a summary or an error
        held = as_tuples(download(port, timeout=30))
        expected = expected_items(paper_plan)
        if rc == 0:
            assert json.loads(out)["finished"]
            assert held == expected
        else:
            assert "timed out" in err[-1] or "lost the vehicle" in err[-1]
            assert held in ([], expected)  # never half a mission
        vehicle.send_signal(signal.SIGTERM)
        assert vehicle.wait(timeout=20) == 0
        flown = json.loads(output(vehicle)[0])
    assert flown["link"]["dropped_out"] > 0 and flown["link"]["dropped_in"] > 0
    assert tlog.stat().st_size > 0  # written on SIGTERM
    if rc == 0:
        assert _replay(capsys, tlog, paper_plan)[1]["clean"]


@pytest.mark.timeout(90)
def test_mavproxy_downloads_the_same_mission(paper_plan, tmp_path, capsys):
    port = free_udp_port()
    saved = tmp_path / "way.txt"  # where MAVProxy's `wp save` writes (QGC WPL 110)
    with sim_vehicle(tmp_path, "--connect", f"udpout:127.0.0.1:{port}"):
        rc, _, err = _upload(capsys, paper_plan, port, "--timeout", "30")
        assert rc == 0, err
        commands = (
            "set requireexit True; repeat add 1 wp list; repeat add 3 wp save; repeat add 4.5 exit"
        )
        mavproxy = subprocess.run(
            [
                str(Path(sys.executable).parent / "mavproxy.py"),
                f"--master=udpin:127.0.0.1:{port}",
                "--non-interactive",
                f"--state-basedir={tmp_path}",
                "--default-modules=wp,mode,cmdlong,arm,fence,rally,misc",
                f"--cmd={commands}",
            ],
            capture_output=True,
            text=True,
            timeout=40,
            cwd=tmp_path,
        )
    assert saved.is_file(), mavproxy.stdout[-2000:]
    plan, got = read_mission(paper_plan), read_mission(saved)  # MAVProxy writes 6 decimals
    assert got.home[:2] == pytest.approx(plan.home[:2], abs=1e-6)
    assert [(i.command, i.frame) for i in got.items] == [(i.command, i.frame) for i in plan.items]
    for a, b in zip(got.items, plan.items):
        assert a.params == pytest.approx(b.params, abs=1e-6, nan_ok=True)  # NaN yaw stays NaN


@pytest.fixture(scope="module")
def idle_vehicle(tmp_path_factory):
    """One vehicle standing at the paper scenario's home, for the tests that only upload."""
    tmp = tmp_path_factory.mktemp("idle")
    port = free_udp_port()
    with sim_vehicle(tmp, "--connect", f"udpout:127.0.0.1:{port}", "--home", "36.0,120.12,10"):
        yield port


def _mission_file(tmp_path: Path, paper_plan: Path, name: str, items) -> Path:
    mission = read_mission(paper_plan)
    path = tmp_path / name
    path.write_text(dumps_plan(type(mission)(tuple(items), mission.home)))
    return path


@pytest.mark.timeout(60)
def test_the_vehicle_refuses_an_unsupported_command_naming_the_item(
    paper_plan, idle_vehicle, tmp_path, capsys
):
    items = list(read_mission(paper_plan).items[:5])
    items[3] = type(items[3])(31010, 2, (0.0,) * 7)  # MAV_CMD_USER_1: no autopilot runs it
    plan = _mission_file(tmp_path, paper_plan, "user.plan", items)
    rc, _, err = _upload(capsys, plan, idle_vehicle, "--timeout", "20")
    assert rc == 1 and len(err) == 1
    assert "refused the mission" in err[0] and "UNSUPPORTED" in err[0]
    assert "item seq 4 (command 31010)" in err[0]  # ArduPilot: home is seq 0


@pytest.mark.timeout(60)
def test_the_vehicle_refuses_more_items_than_it_can_store(
    paper_plan, idle_vehicle, tmp_path, capsys
):
    item = read_mission(paper_plan).items[3]
    plan = _mission_file(tmp_path, paper_plan, "big.plan", [item] * 650)  # 651 with home
    rc, _, err = _upload(capsys, plan, idle_vehicle, "--timeout", "20")
    assert rc == 1 and len(err) == 1 and "too many items" in err[0]


@pytest.mark.timeout(60)
def test_fence_and_rally_points_are_uploaded_with_the_mission(
    paper_plan, idle_vehicle, tmp_path, capsys
):
    mission = read_mission(paper_plan)
    assert mission.fence
    rally = ((36.0005, 120.1205, 25.0), (35.9995, 120.1195, 30.0))
    plan = tmp_path / "rally.plan"
    plan.write_text(dumps_plan(dataclasses.replace(mission, rally=rally)))
    rc, out, err = _upload(capsys, plan, idle_vehicle, "--timeout", "20", "--json")
    assert rc == 0, err
    counts = json.loads(out)["uploaded"]
    assert list(counts) == ["fence", "rally points", "mission"]  # fence first, mission last
    assert counts["rally points"] == 2
    for mission_type, kind in ((1, "geofence_items"), (2, "rally_items"), (0, "mission_items")):
        assert as_tuples(download(idle_vehicle, 10, mission_type)) == expected_items(plan, kind)


@pytest.mark.timeout(60)
def test_a_mission_planner_file_uploads_with_its_home(idle_vehicle, capsys):
    source = MISSION_PLANNER_FILE
    rc, out, err = _upload(capsys, source, idle_vehicle, "--timeout", "20", "--json")
    assert rc == 0, err
    assert json.loads(out)["uploaded"]["mission"] == len(read_mission(source).items) + 1


@pytest.mark.timeout(60)
def test_a_plan_mavsdk_refuses_is_bad_input(paper_plan, idle_vehicle, tmp_path, capsys):
    text = paper_plan.read_text()
    nan_token = tmp_path / "nan.plan"  # JSON has no NaN; Python's json reads it, MAVSDK does not
    nan_token.write_text(
        text.replace(
            '"params": [\n                    0.0', '"params": [\n                    NaN', 1
        )
    )
    assert nan_token.read_text() != text
    rc, _, err = _upload(capsys, nan_token, idle_vehicle, "--timeout", "20")
    assert rc == 2 and len(err) == 1 and "MAVSDK refuses" in err[0]
    float_version = tmp_path / "version.plan"
    float_version.write_text(text.replace('"version": 1,', '"version": 1.0,', 1))
    rc, _, err = _upload(capsys, float_version, idle_vehicle, "--timeout", "20")
    assert rc == 2 and len(err) == 1 and "version" in err[0]


@pytest.mark.timeout(30)
@pytest.mark.parametrize("scheme", ["udpin", "udpout"])
def test_no_vehicle_fails_in_one_line_within_the_timeout(paper_plan, scheme, capsys):
    rc, _, err = _upload(capsys, paper_plan, free_udp_port(), "--timeout", "1", scheme=scheme)
    assert rc == 1 and len(err) == 1 and "no vehicle found" in err[0]


@pytest.mark.timeout(30)
def test_sim_vehicle_on_a_port_in_use_exits_2_in_one_line(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        with sim_vehicle(tmp_path, "--connect", f"udpin:127.0.0.1:{port}") as proc:
            assert proc.wait(timeout=20) == 2
            _, err = output(proc)
    assert err.strip().count("\n") == 0 and "port in use" in err and "Traceback" not in err


def test_sim_vehicle_refuses_a_malformed_url(capsys):
    assert main(["sim-vehicle", "--connect", "serial:/dev/null"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "expected udpout:HOST:PORT" in err


def test_the_mission_generator_is_importable_without_mavsdk_at_cli_start():
    """`mission-gen plan` must not pay for MAVSDK or mavutil: the link commands import them late."""
    code = "import sys, mission.cli.upload, mission.cli.sim_vehicle; print('mavsdk' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=30
    )
    assert result.stdout.strip() == "False"

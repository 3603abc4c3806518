"""Logs that tools trust, read back by pymavlink's own mavlogdump.py: MAVLink sequence numbers
without gaps, heartbeats at 1 Hz of simulated time, the same telemetry from `simulate --tlog` as
from `sim-vehicle --tlog`, and a vehicle killed with SIGKILL leaves a log that `replay` reads."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from mission.cli import main
from mission.formats.plan import dumps_plan
from tests.link_util import free_udp_port, raw_upload, sim_vehicle
from tests.vehicle_util import LAND, TAKEOFF, WAYPOINT, mission, nav

TELEMETRY = {
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "ATTITUDE",
    "MISSION_CURRENT",
    "GPS_RAW_INT",
    "SYS_STATUS",
    "EXTENDED_SYS_STATE",
    "VFR_HUD",
    "BATTERY_STATUS",
    "HOME_POSITION",
}
_LINE = re.compile(r"^(\S+ \S+): (\w+) .* srcSystem=(\d+) srcComponent=(\d+) seq=(\d+)$")


def mavlogdump(path: Path) -> list[tuple[float, str, int, int, int]]:
    """(seconds of the day, type, system, component, seq) of every message, by mavlogdump.py."""
    tool = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run(
        [str(tool), "--show-seq", "--show-source", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    rows = []
    for line in out.splitlines():
        m = _LINE.match(line)
        if m:
            clock = m.group(1).split()[1]
            h, mi, s = clock.split(":")
            rows.append(
                (
                    int(h) * 3600 + int(mi) * 60 + float(s),
                    m.group(2),
                    int(m.group(3)),
                    int(m.group(4)),
                    int(m.group(5)),
                )
            )
    return rows


def check_vehicle_log(rows, system: int = 1) -> Counter:
    """No sequence gap in the vehicle's messages; heartbeats at 1 Hz of the log's own time."""
    mine = [r for r in rows if (r[2], r[3]) == (system, 1)]
    seqs = [r[4] for r in mine]
    gaps = [(a, b) for a, b in zip(seqs, seqs[1:]) if b != (a + 1) % 256]
    assert gaps == [] and len(seqs) > 100
    beats = [r[0] for r in mine if r[1] == "HEARTBEAT"]
    span = beats[-1] - beats[0]
    assert span > 60 and len(beats) - 1 == pytest.approx(span, rel=0.05)
    return Counter(r[1] for r in mine)


def _plan(tmp_path: Path, firmware: str = "ardupilot") -> Path:
    corners = [(150, 0), (150, 150), (0, 150), (0, 0)]
    path = tmp_path / "square.plan"
    items = [nav(TAKEOFF), *[nav(WAYPOINT, x, y) for x, y in corners], nav(LAND, here=True)]
    path.write_text(dumps_plan(mission(*items, firmware=firmware)))
    return path


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_simulate_tlog_is_sequenced_with_the_vehicle_telemetry(tmp_path, capsys, firmware):
    tlog = tmp_path / "sim.tlog"
    assert main(["simulate", str(_plan(tmp_path, firmware)), "--tlog", str(tlog)]) == 0
    capsys.readouterr()
    kinds = check_vehicle_log(mavlogdump(tlog))
    assert TELEMETRY <= set(kinds)


@pytest.mark.timeout(90)
def test_sim_vehicle_tlog_at_speedup_200_heartbeats_in_simulated_time(tmp_path):
    port = free_udp_port()
    tlog = tmp_path / "vehicle.tlog"
    args = (
        "--connect",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        "200",
        "--tlog",
        str(tlog),
        "--home",
        "36.0,120.12,10",
        "--json",
    )
    with sim_vehicle(tmp_path, *args) as vehicle:
        time.sleep(3.0)  # about 600 simulated seconds
        vehicle.send_signal(signal.SIGTERM)
        assert vehicle.wait(timeout=20) == 0
    kinds = check_vehicle_log(mavlogdump(tlog))
    assert TELEMETRY <= set(kinds)


@pytest.mark.timeout(90)
def test_a_killed_vehicle_leaves_a_log_replay_reads(tmp_path, capsys):
    from mission.mavlink_env import mavutil

    port = free_udp_port()
    tlog = tmp_path / "killed.tlog"
    args = (
        "--connect",
        f"udpin:127.0.0.1:{port}",
        "--speedup",
        "20",
        "--tlog",
        str(tlog),
        "--home",
        "36.0,120.12,10",
    )
    with sim_vehicle(tmp_path, *args) as vehicle:
        # home (ArduPilot item 0), then waypoints northwards: a takeoff and a long leg
        assert raw_upload(port, [36.0] + [36.0 + k * 1e-3 for k in range(1, 6)], 20.0) == 0
        gcs = mavutil().mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=245, source_component=190
        )
        for command in (400, 300):  # arm, MISSION_START
            for _ in range(20):
                gcs.mav.command_long_send(
                    1, 1, command, 0, 1 if command == 400 else 0, 0, 0, 0, 0, 0, 0
                )
                ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
                if ack is not None and ack.command == command:
                    assert ack.result == 0
                    break
        time.sleep(3.0)  # a minute of flight
        vehicle.send_signal(signal.SIGKILL)
        vehicle.wait(timeout=10)
        gcs.close()
    assert tlog.stat().st_size > 0
    assert main(["replay", str(tlog), "--json"]) in (0, 1)
    audit = json.loads(capsys.readouterr().out)
    assert audit["vehicle"]["autopilot"] == 3
    assert audit["distance_m"] > 50 and audit["duration_s"] > 30

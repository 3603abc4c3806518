"""Ctrl-C: `mission-gen upload` exits within a second of SIGINT while it waits for a vehicle,
while it uploads and while it follows a flight, with one line saying what the vehicle holds.

The uploader is a real process (SIGINT goes to it); 127.0.0.1 only; every wait bounded.
"""

from __future__ import annotations

import dataclasses
import errno
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from mission.commands import FENCE
from mission.formats.plan import dumps_plan
from mission.model import FencePolygon
from tests.link_util import ROOT, free_udp_port, sim_vehicle
from tests.upload_vehicle import ScriptedVehicle
from tests.vehicle_util import LAND, TAKEOFF, WAYPOINT, mission, nav

GRACE_S = 1.0


def _listening(port: int) -> bool:
    """Whether someone holds UDP port on 127.0.0.1 (the uploader, once MAVSDK opened it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            return exc.errno == errno.EADDRINUSE
    return False


def _wait_for(condition: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _interrupt(proc: subprocess.Popen, err: Path) -> tuple[int, float, list[str]]:
    """SIGINT; exit status, seconds until the process was gone, its stderr lines."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        rc = proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    return rc, time.monotonic() - t0, err.read_text().splitlines()


def _uploader(tmp_path: Path, plan: Path, port: int, *args: str) -> tuple[subprocess.Popen, Path]:
    err = tmp_path / "upload.err"
    argv = [sys.executable, "-m", "mission", "upload", str(plan), "--connect",
            f"udpin://127.0.0.1:{port}", "--timeout", "60", *args]  # fmt: skip
    with open(err, "w") as f:
        return subprocess.Popen(
            argv, stdout=subprocess.DEVNULL, stderr=f, cwd=ROOT, preexec_fn=_default_sigint
        ), err


def _default_sigint() -> None:
    """Ctrl-C's default in the uploader, whatever pytest inherited: a shell starts a background
    job with SIGINT ignored, children inherit that, and Python then installs no handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _plan(tmp_path: Path, corners: int) -> Path:
    path = tmp_path / "square.plan"
    square = [(60, 0), (60, 60), (0, 60), (0, 0)] * corners
    m = mission(nav(TAKEOFF), *[nav(WAYPOINT, x, y) for x, y in square], nav(LAND, here=True))
    path.write_text(dumps_plan(m))
    return path


@pytest.mark.timeout(60)
def test_ctrl_c_while_waiting_for_a_vehicle_that_never_comes(tmp_path: Path) -> None:
    port = free_udp_port()
    proc, err = _uploader(tmp_path, _plan(tmp_path, 1), port)
    _wait_for(lambda: _listening(port), 30, "the uploader to open its port")
    time.sleep(0.5)  # well inside the wait for a heartbeat
    rc, took, lines = _interrupt(proc, err)
    assert rc == 130 and took < GRACE_S, (rc, took, lines)
    assert lines == ["mission-gen upload: interrupted"]


@pytest.mark.timeout(60)
def test_ctrl_c_while_uploading_says_what_the_vehicle_may_hold(tmp_path: Path) -> None:
    port = free_udp_port()
    plan = tmp_path / "fenced.plan"
    m = mission(nav(TAKEOFF), nav(WAYPOINT, 60, 0), nav(LAND, here=True))
    fence = ((36.0, 120.12), (36.001, 120.12), (36.001, 120.121))
    plan.write_text(dumps_plan(dataclasses.replace(m, fence=(FencePolygon(fence, True),))))
    with ScriptedVehicle(port).running() as vehicle:
        vehicle.stall = {FENCE}  # the fence upload never ends
        proc, err = _uploader(tmp_path, plan, port)
        _wait_for(lambda: FENCE in vehicle.counts_seen, 30, "the fence upload to begin")
        time.sleep(0.3)
        rc, took, lines = _interrupt(proc, err)
        assert vehicle.held(FENCE) == []
    assert rc == 130 and took < GRACE_S, (rc, took, lines)
    assert len(lines) == 1 and lines[0].startswith("mission-gen upload: interrupted; ")
    assert "its old mission" in lines[0] and "an unknown (old or new) fence" in lines[0]


@pytest.mark.timeout(90)
def test_ctrl_c_while_following_the_flight(tmp_path: Path) -> None:
    port = free_udp_port()
    with sim_vehicle(tmp_path, "--connect", f"udpout:127.0.0.1:{port}", "--speedup", "2"):
        proc, err = _uploader(tmp_path, _plan(tmp_path, 4), port, "--start", "--wait")
        _wait_for(lambda: " done (" in err.read_text(), 45, "a progress line")
        rc, took, lines = _interrupt(proc, err)
    assert rc == 130 and took < GRACE_S, (rc, took, lines)
    assert lines[-1] == (
        "mission-gen upload: interrupted;"
        " the vehicle holds the new mission, the new rally points and the new fence"
    )

"""Helpers for the networked tests: free ports, a sim-vehicle subprocess that is always killed,
and a ground-station download through pymavlink with fast re-requests (MAVSDK's own download
re-requests only after its timeout, too slow over a lossy link for a test).
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from mission.mavlink_env import mavutil
from tests.paths import EXAMPLE, ROOT  # noqa: F401  (EXAMPLE is re-exported for the link tests)

# What a MISSION_ITEM_INT carries; 'current' differs between upload and download by design.
FIELDS = (
    "seq",
    "frame",
    "command",
    "autocontinue",
    "param1",
    "param2",
    "param3",
    "param4",
    "x",
    "y",
    "z",
)


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nobody holds right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def sim_vehicle(tmp_path: Path, *args: str) -> Iterator[subprocess.Popen]:
    """`mission-gen sim-vehicle ARGS` as a subprocess; killed on the way out whatever happens.

    stdout / stderr go to files (never a pipe that could fill up and block the vehicle);
    read them with output(proc)."""
    out = open(tmp_path / "vehicle.out", "w+")
    err = open(tmp_path / "vehicle.err", "w+")
    proc = subprocess.Popen(
        [sys.executable, "-m", "mission", "sim-vehicle", *args], stdout=out, stderr=err, cwd=ROOT
    )
    proc.files = (out, err)  # type: ignore[attr-defined]
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        out.close()
        err.close()


def output(proc: subprocess.Popen) -> tuple[str, str]:
    """What the vehicle printed so far on stdout and stderr."""
    texts = []
    for f in proc.files:  # type: ignore[attr-defined]
        f.flush()
        f.seek(0)
        texts.append(f.read())
    return texts[0], texts[1]


def as_tuples(items) -> list[tuple]:
    """MAVSDK MissionItems or MISSION_ITEM_INT messages as comparable tuples (NaN as None)."""

    def value(v):
        return None if isinstance(v, float) and math.isnan(v) else v

    return [tuple(value(getattr(it, f)) for f in FIELDS) for it in items]


def expected_items(
    plan: Path, kind: str = "mission_items", firmware: str = "ardupilot"
) -> list[tuple]:
    """The items MAVSDK uploads for this .plan to this firmware (ArduPilot: home as item 0);
    kind is an attribute of MAVSDK's MissionImportData: mission_items, geofence_items, rally_items."""
    from mission.formats.mavsdk_import import import_plan, offline_mission_raw

    with offline_mission_raw(firmware) as mission_raw:
        return as_tuples(getattr(import_plan(mission_raw, plan), kind))


def download(port: int, timeout: float, mission_type: int = 0) -> list:
    """The list the vehicle holds, asked for on udpin 127.0.0.1:port (the vehicle sends there)."""
    mav = mavutil()
    conn = mav.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=250, source_component=190
    )
    deadline = time.monotonic() + timeout
    try:
        # any message will do: it tells the socket where the vehicle is
        assert conn.recv_match(blocking=True, timeout=timeout) is not None, "nothing from the vehicle"
        count = None
        while count is None:
            assert time.monotonic() < deadline, "no MISSION_COUNT from the vehicle"
            conn.mav.mission_request_list_send(1, 1, mission_type)
            m = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=0.05)
            count = None if m is None else m.count
        items: list = []
        while len(items) < count:
            assert time.monotonic() < deadline, f"download stalled at item {len(items)} of {count}"
            conn.mav.mission_request_int_send(1, 1, len(items), mission_type)
            m = conn.recv_match(
                type="MISSION_ITEM_INT",
                blocking=True,
                timeout=0.05,
                condition=f"MISSION_ITEM_INT.seq=={len(items)}",
            )
            if m is not None:
                items.append(m)
        return items
    finally:
        conn.close()

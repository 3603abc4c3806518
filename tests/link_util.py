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

mavlink = mavutil().mavlink
GCS = (245, 190)  # MAVSDK's ground-station system and component
HOME = (36.0, 120.12, 10.0)
MISSION = 0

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


def download(port: int, timeout: float, mission_type: int = 0, scheme: str = "udpin") -> list:
    """The list the vehicle holds, asked for on udpin 127.0.0.1:port (the vehicle sends there),
    or with scheme udpout sent to a vehicle listening there."""
    mav = mavutil()
    conn = mav.mavlink_connection(
        f"{scheme}:127.0.0.1:{port}", source_system=250, source_component=190
    )
    deadline = time.monotonic() + timeout
    try:
        if scheme == "udpin":  # any message will do: it tells the socket where the vehicle is
            message = conn.recv_match(blocking=True, timeout=timeout)
            assert message is not None, "nothing from the vehicle"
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


# --- in-process: the autopilot on a loopback, the test as ground station -----------------------


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Loopback:
    """A mavutil-like connection: frames written are parsed back for the test to read."""

    def __init__(self) -> None:
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.out: list = []
        self.inbox: list = []

    def write(self, frame: bytes) -> None:
        self.out.extend(self.parser.parse_buffer(frame) or [])

    def recv_msg(self):
        return self.inbox.pop(0) if self.inbox else None

    def select(self, timeout: float) -> None:
        pass

    def close(self) -> None:
        pass

    def take(self, kind: str) -> list:
        """Remove and return every sent message of one type."""
        got = [m for m in self.out if m.get_type() == kind]
        self.out = [m for m in self.out if m.get_type() != kind]
        return got


class Ground:
    """A ground station: encodes messages as system / component (MAVSDK's 245 / 190 by default)
    would send them from network address `source` (what Link gives a message on a UDP socket)."""

    def __init__(self, system: int = GCS[0], component: int = GCS[1], source=None) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self.parser = mavlink.MAVLink(None)
        self.source = source

    def __call__(self, msg):
        out = self.parser.parse_buffer(msg.pack(self.mav))[0]
        out.source = self.source
        return out

    def item(
        self,
        seq: int,
        command: int = 16,
        frame: int = 3,
        lat: float = 36.001,
        lon: float = 120.121,
        params: tuple = (0, 0, 0, 0),
        kind: int = MISSION,
        alt: float = 20.0,
    ):
        return self(
            self.mav.mission_item_int_encode(
                1,
                1,
                seq,
                frame,
                command,
                0,
                1,
                *params,
                round(lat * 1e7),
                round(lon * 1e7),
                alt,
                kind,
            )
        )


def autopilot(name: str = "ardupilot", home=None, loss: float = 0.0):
    """A MockAutopilot of one flavour on a Loopback, its clock a FakeClock (speedup 1)."""
    from mission.firmware import FIRMWARES
    from mission.fly.autopilot import MockAutopilot
    from mission.fly.link import Link

    conn = Loopback()
    link = Link(conn, 1, loss=loss, seed=3)
    return MockAutopilot(link, FIRMWARES[name], speedup=1.0, home=home, clock=FakeClock()), conn


def command(ap, conn: Loopback, number: int, *params: float, gcs: Ground | None = None) -> int:
    """COMMAND_LONG to the autopilot; the result of its one COMMAND_ACK, sent back to the sender."""
    gcs = gcs or Ground()
    p = list(params) + [0.0] * (7 - len(params))
    ap._dispatch(gcs(gcs.mav.command_long_encode(1, 1, number, 0, *p)))
    (ack,) = conn.take("COMMAND_ACK")
    assert ack.command == number and (ack.target_system, ack.target_component) == GCS
    return ack.result


def fly_for(ap, seconds: float) -> None:
    """Advance the autopilot's fake clock and simulated time by `seconds` (speedup 1)."""
    for _ in range(int(seconds / 0.5)):
        ap._clock.t += 0.5
        ap._advance(ap._clock.t)
        ap.missions.poll()


def raw_upload(
    port: int, lats: list[float], timeout: float, ids: tuple[int, int] = GCS
) -> int | None:
    """Upload waypoints at these latitudes to the vehicle listening on udpin 127.0.0.1:port with
    pymavlink, answering whatever item the vehicle asks for; the MISSION_ACK result (None: none
    within the timeout). Two of these at once are two ground stations on their own sockets."""
    conn = mavutil().mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=ids[0], source_component=ids[1]
    )
    deadline = time.monotonic() + timeout
    try:
        while conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2) is None:
            assert time.monotonic() < deadline, "no vehicle"
            conn.mav.heartbeat_send(6, 8, 0, 0, 4)  # a ground station: the vehicle learns of us
        conn.mav.mission_count_send(1, 1, len(lats), MISSION)
        while time.monotonic() < deadline:
            m = conn.recv_match(
                type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                blocking=True,
                timeout=0.1,
            )
            if m is None or (m.target_system, m.target_component) != ids:
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            if m.seq < len(lats):
                conn.mav.mission_item_int_send(
                    1,
                    1,
                    m.seq,
                    3,
                    16,
                    0,
                    1,
                    0,
                    0,
                    0,
                    0,
                    round(lats[m.seq] * 1e7),
                    1201200000,
                    20.0,
                    MISSION,
                )
        return None
    finally:
        conn.close()

"""Telemetry logs (.tlog): writing them (any frames, or a simulated flight as telemetry) and
reading one vehicle's flight back out of them (ours or any autopilot's).

A .tlog record is an 8-byte big-endian timestamp (microseconds since the Unix epoch) followed by
one raw MAVLink frame; QGroundControl, MAVProxy and mavutil read it. Frames come from pymavlink's
MAVLink 2 encoder, never packed by hand. Real logs carry BAD_DATA records, several systems
(ground-station heartbeats, radios) and positions with lat = lon = 0 before a GPS fix, so the
reader picks the vehicle by its heartbeat and counts no-fix samples and leaves them out.
"""

from __future__ import annotations

import io
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from geo.errors import InputError
from mission.atomic import atomic_write
from mission.firmware import BEACON_MESSAGES, FIRMWARES
from mission.fly import telemetry
from mission.fly.battery import Battery
from mission.fly.dynamics import VehicleParams
from mission.fly.sim import Flight
from mission.fly.vehicle import MISSION_STATE_COMPLETE

SIM_EPOCH = (
    1_704_067_200.0  # 2024-01-01T00:00:00Z: simulated logs start here, so they are reproducible
)
_TIMESTAMP = struct.Struct(">Q")
_NOT_VEHICLES = {
    6,
    18,
    26,
    27,
    30,
    31,
}  # MAV_TYPE: GCS, onboard controller, gimbal, ADS-B, camera, charger
_AUTOPILOT_INVALID = 8
_WANTED = {
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "MISSION_ITEM_REACHED",
    "MISSION_CURRENT",
    *BEACON_MESSAGES,
}
# Timestamps of a flight: the Unix epoch to 2100 (s); later ones (0xFFFF...) are corrupt records,
# left out. Logs of tests and simulators may start near 0.
_T_MIN, _T_MAX = 0.0, 4_102_444_800.0
_RESYNC_BYTES = 1 << 16  # how far into a log its first whole record is looked for
SERVO_PORT_WIDTH = 8  # SERVO_OUTPUT_RAW.port: a set of 8 outputs (0 = MAIN 1-8, 1 = AUX 9-16)
FLUSH_S = 0.25  # wall seconds between flushes of a streamed log


class TlogWriter:
    """Collects timestamped MAVLink frames; by default the file appears whole on close(), never
    half-written. With stream=True (a live vehicle) every record goes to the file as it comes and
    is flushed within FLUSH_S, so a killed process leaves a log replay reads up to its last
    whole record.

    write(msg, t) takes raw frame bytes, a received message (its own bytes are kept) or a message
    built with `writer.mav.<name>_encode(...)` (packed here as system/component of the writer,
    with increasing MAVLink sequence numbers, as a link's encoder sends them);
    write_frame(frame, t) takes raw bytes only.
    Used as a context manager, an exception discards the log (an unstreamed one).
    """

    def __init__(
        self, path: str | Path, system: int = 1, component: int = 1, stream: bool = False
    ) -> None:
        self.path = Path(path)
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self._buf: Any = open(self.path, "wb") if stream else io.BytesIO()
        self._stream = stream
        self._flushed = time.monotonic()
        self.records = 0

    def write(self, msg: mavlink.MAVLink_message | bytes, t: float) -> None:
        """Append one message or raw frame, stamped t (seconds since the Unix epoch)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            self.write_frame(bytes(msg), t)
        elif getattr(msg, "_msgbuf", None):
            self.write_frame(msg.get_msgbuf(), t)
        else:
            self.write_frame(msg.pack(self.mav), t)
            self.mav.seq = (self.mav.seq + 1) % 256  # as MAVLink.send counts

    def write_frame(self, frame: bytes, t: float) -> None:
        """Append one raw MAVLink frame (as sent or received on a link), stamped t."""
        self._buf.write(_TIMESTAMP.pack(int(round(t * 1e6))) + frame)
        self.records += 1
        if self._stream and time.monotonic() - self._flushed >= FLUSH_S:
            self._buf.flush()
            self._flushed = time.monotonic()

    def close(self) -> None:
        """Write the file (atomically), or finish the streamed one."""
        if self._stream:
            self._buf.close()
        else:
            atomic_write(self.path, self._buf.getvalue())

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()


def flight_messages(
    flight: Flight, mav: mavlink.MAVLink, epoch: float = SIM_EPOCH
) -> Iterator[tuple[float, Any]]:
    """(epoch time, message) pairs in time order: what the vehicle would have sent.

    The live vehicle's telemetry streams at their rates (mission.fly.telemetry.STREAMS: HEARTBEAT
    and MISSION_CURRENT at 1 Hz, SYS_STATUS, GPS_RAW_INT, ATTITUDE, VFR_HUD, BATTERY_STATUS, ...)
    with the battery drained by the same model, but GLOBAL_POSITION_INT at the sample rate (the
    track replay audits); and at each event MISSION_CURRENT, MISSION_ITEM_REACHED and the
    firmware's message for each beacon broadcast (as sim-vehicle sends them).
    """
    fw = FIRMWARES[flight.mission.firmware]
    stored = fw.stored_items(flight.mission)
    params = VehicleParams()
    battery = Battery(params.battery_mah, params.cells)
    fence = bool(flight.mission.fence)
    due = dict.fromkeys(telemetry.STREAMS, 0.0)
    out: list[tuple[float, int, Any]] = []  # (time, order, message); order keeps ties stable
    times, vel = flight.times, flight.vel_ned
    for i, t in enumerate(times):
        t = float(t)
        vn, ve, vd = (float(v) for v in vel[i])
        alt_rel = float(flight.alt_rel[i])
        on_ground = not flight.armed[i] or (alt_rel < 0.05 and abs(vd) < 0.05)
        if i:
            dt = t - float(times[i - 1])
            battery.drain(dt, not on_ground, float(np.hypot(vn, ve)))
            accel = tuple(float(a) for a in (vel[i] - vel[i - 1]) / max(dt, 1e-9))
        else:
            accel = (0.0, 0.0, 0.0)
        seq = int(flight.current_seq[i])
        snap = telemetry.Snapshot(
            t, telemetry.Position(float(flight.lat[i]), float(flight.lon[i]), alt_rel + flight.home[2],
                                  alt_rel, vn, ve, vd, float(flight.heading[i])),
            flight.modes[i], bool(flight.armed[i]), on_ground,
            stored[seq].command if seq < len(stored) else None, (accel[1], accel[0], -accel[2]),
            flight.home, (seq, flight.mission_count, int(flight.mission_state[i])), battery, fence,
        )  # fmt: skip
        for name, interval in telemetry.STREAMS.items():
            if name != "GLOBAL_POSITION_INT" and t + 1e-9 >= due[name]:
                due[name] = max(due[name] + interval, t)
                msg = telemetry.stream_message(mav, fw, name, snap)
                if msg is not None:
                    out.append((t, len(out), msg))
        out.append((t, len(out), telemetry.stream_message(mav, fw, "GLOBAL_POSITION_INT", snap)))
    relays = 0
    for e in flight.events:
        msgs, relays = _event_messages(mav, flight, e, relays, epoch)
        out.extend((e.time_s + delay, len(out) + k, msg) for k, (delay, msg) in enumerate(msgs))
    out.sort(key=lambda r: (r[0], r[1]))
    for t, _, msg in out:
        yield epoch + t, msg


def _mission_current(
    mav: mavlink.MAVLink, flight: Flight, i: int, seq: int | None = None, state: int | None = None
) -> Any:
    fw = FIRMWARES[flight.mission.firmware]
    return telemetry.mission_current(
        mav, fw, int(flight.current_seq[i]) if seq is None else seq, flight.mission_count,
        int(flight.mission_state[i]) if state is None else state, flight.modes[i],
    )  # fmt: skip


def _event_messages(
    mav: mavlink.MAVLink, flight: Flight, e: Any, relays: int, epoch: float
) -> tuple[list[tuple[float, Any]], int]:
    """Messages for one event, each with its delay after the event, and the relay bits after it."""
    i = min(int(np.searchsorted(flight.times, e.time_s)), len(flight.times) - 1)
    if e.kind in ("current_changed", "mission_finished"):
        state = MISSION_STATE_COMPLETE if e.kind == "mission_finished" else None
        return [(0.0, _mission_current(mav, flight, i, e.seq, state))], relays
    if e.kind == "item_reached":
        return [(0.0, mav.mission_item_reached_encode(e.seq))], relays
    if e.kind != "beacon":
        return [], relays
    ctx = telemetry.BeaconContext(
        FIRMWARES[flight.mission.firmware], mav.srcSystem, epoch + e.time_s, e.time_s, flight.home[2],
        float(flight.heading[i]),
    )  # fmt: skip
    return telemetry.beacon_messages(mav, e, ctx, relays)


def write_flight_tlog(flight: Flight, path: str | Path, epoch: float = SIM_EPOCH) -> int:
    """Record a simulated flight as the vehicle's (system 1, component 1) telemetry; returns records."""
    writer = TlogWriter(path)
    for t, msg in flight_messages(flight, writer.mav, epoch):
        writer.write(msg, t)
    writer.close()
    return writer.records


@dataclass
class FlightLog:
    """What a .tlog holds about one vehicle: its fixed positions and its mission/beacon messages."""

    path: str
    size: int
    messages: int = 0
    bad_data: int = 0
    trailing_bytes: int = 0  # bytes of an incomplete record at the end (a truncated log)
    sysid: int = 0
    compid: int = 0
    autopilot: int = 0
    mav_type: int = 0
    systems: list[dict[str, Any]] = field(default_factory=list)
    no_fix: int = 0
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # epoch s, fixed samples only
    lat: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lon: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alt_rel: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alt_amsl: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reached: list[tuple[float, int]] = field(default_factory=list)
    current: list[tuple[float, int, int]] = field(default_factory=list)  # time, seq, mission_state
    beacons: list[dict[str, Any]] = field(default_factory=list)
    start: float = 0.0  # epoch s of the vehicle's first message
    servo_t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # SERVO_OUTPUT_RAW times
    servo_pwm: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 0))
    )  # [sample, output - 1], NaN: not sent
    skipped_bytes: int = 0  # bytes before the first whole record (a log cut at its front)
    bad_time: int = 0  # messages whose timestamp is no date of a flight (left out)
    bad_position: int = 0  # GLOBAL_POSITION_INT out of latitude / longitude range (left out)


def _frame_length(buf: bytes) -> int:
    """Length of the MAVLink frame starting buf (0: no frame starts there)."""
    if len(buf) < 3 or buf[0] not in (mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2):
        return 0
    if buf[0] == mavlink.PROTOCOL_MARKER_V1:
        return mavlink.HEADER_LEN_V1 + buf[1] + 2  # the header counts STX; + CRC
    signed = buf[2] & mavlink.MAVLINK_IFLAG_SIGNED
    return (
        mavlink.HEADER_LEN_V2 + buf[1] + 2 + (mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)
    )


def _record_at(data: bytes, at: int) -> int:
    """Length of the whole record (timestamp and a frame whose CRC checks) at `at`, else 0."""
    size = _frame_length(data[at + _TIMESTAMP.size :])
    frame = data[at + _TIMESTAMP.size : at + _TIMESTAMP.size + size]
    if (
        not size
        or len(frame) < size
        or not _T_MIN <= _TIMESTAMP.unpack_from(data, at)[0] * 1e-6 <= _T_MAX
    ):
        return 0
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    try:
        msgs = parser.parse_buffer(frame) or []
    except mavlink.MAVError:
        return 0
    whole = len(msgs) == 1 and msgs[0].get_type() != "BAD_DATA"
    return _TIMESTAMP.size + size if whole else 0


def first_record(f: Any) -> int:
    """Move `f` to the first of two consecutive whole records within _RESYNC_BYTES (a log cut at
    its front starts inside one); the bytes skipped. At 0 when no such pair is found: mavutil's
    robust parsing then counts what it cannot read."""
    data = f.read(_RESYNC_BYTES)
    for at in range(max(len(data) - _TIMESTAMP.size, 0)):
        size = _record_at(data, at)
        if size and (at + size >= len(data) or _record_at(data, at + size)):
            f.seek(at)
            return at
    f.seek(0)
    return 0


def _raw_messages(path: Path) -> tuple[list[Any], FlightLog]:
    """Every frame mavutil can read (robust parsing: BAD_DATA is counted, not fatal)."""
    from mission.mavlink_env import mavutil

    if not path.is_file():
        raise InputError(
            f"{path}: cannot read: {'is a directory' if path.is_dir() else 'no such file'}"
        )
    log = FlightLog(str(path), path.stat().st_size)
    try:
        # the streaming reader: mavlink_connection's mmap index of a .tlog fails on a torn first record
        conn = mavutil().mavlogfile(str(path), robust_parsing=True)
        log.skipped_bytes = first_record(conn.f)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    kept: list[Any] = []
    counts: dict[tuple[int, int], int] = {}
    try:
        while True:
            msg = conn.recv_msg()
            if msg is None:
                break
            kind = msg.get_type()
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                log.bad_data += 1
                continue
            log.messages += 1
            key = (msg.get_srcSystem(), msg.get_srcComponent())
            counts[key] = counts.get(key, 0) + 1
            if kind in _WANTED:
                kept.append(msg)
        log.trailing_bytes = conn.mav.buf_len()
    finally:
        conn.close()
    if log.messages == 0:
        raise InputError(
            f"{path}: not a MAVLink telemetry log: no valid MAVLink frame in {log.size} bytes"
        )
    log.systems = [{"sysid": s, "compid": c, "messages": n} for (s, c), n in sorted(counts.items())]
    return kept, log


def read_tlog(path: str | Path) -> FlightLog:
    """Read a .tlog and pick the vehicle: the system whose heartbeat is an autopilot's."""
    path = Path(path)
    msgs, log = _raw_messages(path)
    beats: dict[tuple[int, int], tuple[int, int, int]] = {}  # (sys, comp) -> type, autopilot, count
    positions: dict[int, int] = {}
    for m in msgs:
        key = (m.get_srcSystem(), m.get_srcComponent())
        if m.get_type() == "HEARTBEAT":
            n = beats.get(key, (0, 0, 0))[2]
            beats[key] = (m.type, m.autopilot, n + 1)
        elif m.get_type() == "GLOBAL_POSITION_INT":
            positions[key[0]] = positions.get(key[0], 0) + 1
    for s in log.systems:
        if (s["sysid"], s["compid"]) in beats:
            s["mav_type"] = beats[(s["sysid"], s["compid"])][0]
    vehicles = [
        k
        for k, (typ, ap, _) in beats.items()
        if typ not in _NOT_VEHICLES and ap != _AUTOPILOT_INVALID
    ]
    if vehicles:
        log.sysid, log.compid = max(vehicles, key=lambda k: (positions.get(k[0], 0), beats[k][2]))
        log.mav_type, log.autopilot = beats[(log.sysid, log.compid)][:2]
    elif positions:
        log.sysid = max(positions, key=positions.__getitem__)
    else:
        raise InputError(
            f"{path}: no vehicle in the log: no autopilot HEARTBEAT and no GLOBAL_POSITION_INT"
        )
    _collect(log, [m for m in msgs if m.get_srcSystem() == log.sysid])
    if not log.t.size:
        what = "no GLOBAL_POSITION_INT"
        if log.no_fix or log.bad_position or log.bad_time:
            what = (
                f"{log.no_fix} GLOBAL_POSITION_INT without a GPS fix, {log.bad_position} out of "
                f"range and {log.bad_time} message(s) with a timestamp after 2100"
            )
        raise InputError(f"{path}: nothing to audit: system {log.sysid} sent {what}")
    return log


def _collect(log: FlightLog, msgs: list[Any]) -> None:
    rows = []
    servos: list[tuple[float, int, list[int]]] = []
    relays = 0
    timed = [m for m in msgs if _T_MIN <= float(m._timestamp) <= _T_MAX]
    log.bad_time = len(msgs) - len(timed)
    log.start = float(timed[0]._timestamp) if timed else 0.0
    for m in timed:
        kind, t = m.get_type(), float(m._timestamp)
        if kind == "GLOBAL_POSITION_INT":
            if m.lat == 0 and m.lon == 0:
                log.no_fix += 1
            elif not (abs(m.lat) <= 900_000_000 and abs(m.lon) <= 1_800_000_000):
                log.bad_position += 1
            else:
                rows.append((t, m.lat * 1e-7, m.lon * 1e-7, m.relative_alt * 1e-3, m.alt * 1e-3))
        elif kind == "MISSION_ITEM_REACHED":
            log.reached.append((t, int(m.seq)))
        elif kind == "MISSION_CURRENT":
            log.current.append((t, int(m.seq), int(getattr(m, "mission_state", 0) or 0)))
        elif kind == "CAMERA_FEEDBACK":
            log.beacons.append(
                {
                    "t": t,
                    "source": kind,
                    "lat": m.lat * 1e-7,
                    "lon": m.lng * 1e-7,
                    "alt_rel": float(m.alt_rel),
                    "index": int(m.img_idx),
                }
            )
        elif kind == "SERVO_OUTPUT_RAW":
            servos.append(
                (t, int(m.port), [int(getattr(m, f"servo{k}_raw", 0) or 0) for k in range(1, 17)])
            )
        elif kind == "CAMERA_TRIGGER":
            log.beacons.append({"t": t, "source": kind, "index": int(m.seq)})
        elif kind == "RELAY_STATUS":
            rising = int(m.on) & ~relays
            relays = int(m.on)
            for bit in range(16):
                if rising >> bit & 1:
                    log.beacons.append({"t": t, "source": kind, "index": bit})
    table = np.array(sorted(rows), dtype=float).reshape(-1, 5)
    log.t, log.lat, log.lon, log.alt_rel, log.alt_amsl = table.T
    place_beacons(log, log.beacons)
    servos.sort(key=lambda r: r[0])
    width = SERVO_PORT_WIDTH * max((port for _, port, _ in servos), default=0) + 16
    log.servo_t = np.array([t for t, _, _ in servos], dtype=float)
    log.servo_pwm = np.full((len(servos), width), np.nan)
    for i, (_, port, pwm) in enumerate(servos):
        log.servo_pwm[i, SERVO_PORT_WIDTH * port : SERVO_PORT_WIDTH * port + 16] = pwm


def place_beacons(log: FlightLog, beacons: list[dict[str, Any]]) -> None:
    """Broadcasts whose message has no position: where the vehicle was at that time."""
    for b in beacons:
        if "lat" not in b and log.t.size:
            b["lat"] = float(np.interp(b["t"], log.t, log.lat))
            b["lon"] = float(np.interp(b["t"], log.t, log.lon))
            b["alt_rel"] = float(np.interp(b["t"], log.t, log.alt_rel))

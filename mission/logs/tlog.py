"""Telemetry logs (.tlog): a writer anyone can feed, and a simulated flight rendered as telemetry.

A .tlog record is an 8-byte big-endian timestamp (microseconds since the Unix epoch) followed by
one raw MAVLink frame; QGroundControl, MAVProxy and mavutil read it. Frames come from pymavlink's
MAVLink 2 encoder, never packed by hand.
"""

from __future__ import annotations

import io
import math
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.atomic import atomic_write
from mission.firmware import AUTOPILOTS
from mission.fly.beacon_telemetry import BeaconContext, beacon_messages
from mission.fly.sim import Flight
from mission.fly.vehicle import MISSION_STATE_COMPLETE

SIM_EPOCH = 1_704_067_200.0  # 2024-01-01T00:00:00Z: simulated logs start here, so they are reproducible
_TIMESTAMP = struct.Struct(">Q")


class TlogWriter:
    """Collects timestamped MAVLink frames; the file appears whole on close(), never half-written.

    write(msg, t) takes raw frame bytes, a received message (its own bytes are kept) or a message
    built with `writer.mav.<name>_encode(...)` (packed here as system/component of the writer);
    write_frame(frame, t) takes raw bytes only.
    Used as a context manager, an exception discards the log.
    """

    def __init__(self, path: str | Path, system: int = 1, component: int = 1) -> None:
        self.path = Path(path)
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self._buf = io.BytesIO()
        self.records = 0

    def write(self, msg: mavlink.MAVLink_message | bytes, t: float) -> None:
        """Append one message or raw frame, stamped t (seconds since the Unix epoch)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            self.write_frame(bytes(msg), t)
        else:
            self.write_frame(msg.get_msgbuf() if getattr(msg, "_msgbuf", None) else msg.pack(self.mav), t)

    def write_frame(self, frame: bytes, t: float) -> None:
        """Append one raw MAVLink frame (as sent or received on a link), stamped t."""
        self._buf.write(_TIMESTAMP.pack(int(round(t * 1e6))))
        self._buf.write(frame)
        self.records += 1

    def close(self) -> None:
        """Write the file (atomically)."""
        atomic_write(self.path, self._buf.getvalue())

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()


def _modes(firmware: str) -> tuple[int, dict[str, int]]:
    """MAV_AUTOPILOT and the custom_mode numbers of the firmware sim-vehicle impersonates."""
    autopilot = AUTOPILOTS[firmware]
    return autopilot.mav_autopilot, autopilot.modes


def flight_messages(flight: Flight, mav: mavlink.MAVLink, epoch: float = SIM_EPOCH) -> Iterator[tuple[float, Any]]:
    """(epoch time, message) pairs in time order: what the vehicle would have sent.

    HEARTBEAT and MISSION_CURRENT at 1 Hz, GLOBAL_POSITION_INT at the sample rate; and at each
    event MISSION_CURRENT, MISSION_ITEM_REACHED, CAMERA_FEEDBACK (ArduPilot) or CAMERA_TRIGGER
    (PX4) per camera broadcast, RELAY_STATUS for relays and SERVO_OUTPUT_RAW for servos.
    A script message (DO_SEND_SCRIPT_MESSAGE) leaves no trace: only the Lua script could send one.
    """
    firmware = flight.mission.firmware
    autopilot, modes = _modes(firmware)
    home_alt = flight.home[2]
    out: list[tuple[float, int, Any]] = []  # (time, order, message); order keeps ties stable
    last_beat = -math.inf
    for i, t in enumerate(flight.times):
        if t - last_beat >= 1.0 - 1e-9:
            last_beat = t
            armed = bool(flight.armed[i])
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
            status = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
            out.append((t, len(out), mav.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, autopilot, base, modes.get(flight.modes[i], 0), status)))
            out.append((t, len(out), _mission_current(mav, flight, i)))
        vn, ve, vd = flight.vel_ned[i]
        out.append((t, len(out), mav.global_position_int_encode(
            int(round(t * 1000)), int(round(flight.lat[i] * 1e7)), int(round(flight.lon[i] * 1e7)),
            int(round((flight.alt_rel[i] + home_alt) * 1000)), int(round(flight.alt_rel[i] * 1000)),
            int(round(vn * 100)), int(round(ve * 100)), int(round(vd * 100)),
            int(round(flight.heading[i] * 100)) % 36000)))
    relays = 0
    for e in flight.events:
        msgs, relays = _event_messages(mav, flight, e, relays, epoch)
        out.extend((e.time_s + delay, len(out) + k, msg) for k, (delay, msg) in enumerate(msgs))
    out.sort(key=lambda r: (r[0], r[1]))
    for t, _, msg in out:
        yield epoch + t, msg


def _mission_current(mav: mavlink.MAVLink, flight: Flight, i: int) -> Any:
    total = flight.mission_count - (1 if flight.mission.firmware == "ardupilot" else 0)
    return mav.mission_current_encode(int(flight.current_seq[i]), total, int(flight.mission_state[i]), 0)


def _event_messages(
    mav: mavlink.MAVLink, flight: Flight, e: Any, relays: int, epoch: float
) -> tuple[list[tuple[float, Any]], int]:
    """Messages for one event, each with its delay after the event, and the relay bits after it."""
    i = min(int(np.searchsorted(flight.times, e.time_s)), len(flight.times) - 1)
    if e.kind in ("current_changed", "mission_finished"):
        msg = _mission_current(mav, flight, i)
        msg.seq = e.seq
        if e.kind == "mission_finished":
            msg.mission_state = MISSION_STATE_COMPLETE
        return [(0.0, msg)], relays
    if e.kind == "item_reached":
        return [(0.0, mav.mission_item_reached_encode(e.seq))], relays
    if e.kind != "beacon":
        return [], relays
    camera = "CAMERA_TRIGGER" if flight.mission.firmware == "px4" else "CAMERA_FEEDBACK"
    ctx = BeaconContext(
        camera, mav.srcSystem, epoch + e.time_s, e.time_s, flight.home[2], float(flight.heading[i])
    )
    return beacon_messages(mav, e, ctx, relays)


def write_flight_tlog(flight: Flight, path: str | Path, epoch: float = SIM_EPOCH) -> int:
    """Record a simulated flight as the vehicle's (system 1, component 1) telemetry; returns records."""
    writer = TlogWriter(path)
    for t, msg in flight_messages(flight, writer.mav, epoch):
        writer.write(msg, t)
    writer.close()
    return writer.records

"""The telemetry an autopilot sends, encoded once for the live vehicle and the .tlog writer.

Why one encoder: sim-vehicle (mission.fly.autopilot) and a simulated flight's log
(mission.logs.tlog) must say the same thing for the same vehicle state, as the firmware they
impersonate would (mission.firmware): HEARTBEAT, GLOBAL_POSITION_INT, MISSION_CURRENT, and per
beacon broadcast the firmware's message -- CAMERA_FEEDBACK (ArduPilot) or CAMERA_TRIGGER (PX4)
for a camera-style broadcast, RELAY_STATUS for a relay (and its drop half a DO_REPEAT_RELAY
period later), SERVO_OUTPUT_RAW for a servo (and its return to trim half a DO_REPEAT_SERVO
period later). A Lua script message leaves no trace: only the script itself could send one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # CAMERA_FEEDBACK is ArduPilot's

from mission.commands import TYPE_QUADROTOR
from mission.firmware import Firmware
from mission.fly.vehicle import MISSION_STATE_NO_MISSION, Event

SERVO_TRIM_PWM = 1500  # ArduPilot's SERVOn_TRIM default: where DO_REPEAT_SERVO returns to


@dataclass(frozen=True)
class BeaconContext:
    """What the messages need beyond the event: who sends, when, and from where."""

    firmware: Firmware
    system_id: int
    epoch_s: float  # Unix time of the event
    boot_s: float  # time since the autopilot booted
    home_alt: float  # AMSL of home, m
    heading_deg: float


def beacon_messages(
    mav: mavlink.MAVLink, event: Event, ctx: BeaconContext, relays: int
) -> tuple[list[tuple[float, Any]], int]:
    """(delay after the event, message) pairs and the relay 'on' bits after the event."""
    d = event.detail
    message = ctx.firmware.beacon_message.get(int(d["command"]))
    if message == "CAMERA_TRIGGER":
        usec = int(round(ctx.epoch_s * 1e6))
        return [(0.0, mav.camera_trigger_encode(usec, int(d["index"])))], relays
    if message == "CAMERA_FEEDBACK":
        usec = int(round(ctx.epoch_s * 1e6))
        msg = mav.camera_feedback_encode(
            usec, ctx.system_id, 0, int(d["index"]), round(event.lat * 1e7), round(event.lon * 1e7),
            event.alt_rel + ctx.home_alt, event.alt_rel, 0.0, 0.0, ctx.heading_deg, 0.0,
            mavlink.CAMERA_FEEDBACK_PHOTO, int(d["index"]),
        )  # fmt: skip
        return [(0.0, msg)], relays
    boot_ms = int(round(ctx.boot_s * 1000)) & 0xFFFFFFFF
    if message == "RELAY_STATUS":
        bit = 1 << min(max(int(d["relay"]), 0), 15)
        state = int(d.get("state", 1))
        on = relays ^ bit if state == 2 else (relays | bit if state else relays & ~bit)
        msgs = [(0.0, mav.relay_status_encode(boot_ms, on, relays | bit))]
        if "period" in d:  # DO_REPEAT_RELAY: the relay drops back off half a period later
            half = 0.5 * float(d["period"])
            off = mav.relay_status_encode(boot_ms + int(half * 1000), on & ~bit, relays | bit)
            msgs.append((half, off))
            on &= ~bit
        return msgs, on
    if message == "SERVO_OUTPUT_RAW":

        def outputs(delay: float, value: int) -> Any:
            pwm = [0] * 16
            if 1 <= int(d["servo"]) <= 16:
                pwm[int(d["servo"]) - 1] = value
            usec = (boot_ms + int(delay * 1000)) * 1000 & 0xFFFFFFFF
            return (delay, mav.servo_output_raw_encode(usec, 0, *pwm))

        msgs = [outputs(0.0, int(d["pwm"]))]
        if "period" in d:  # DO_REPEAT_SERVO: back to trim half a period later
            msgs.append(outputs(0.5 * float(d["period"]), SERVO_TRIM_PWM))
        return msgs, relays
    return [], relays


@dataclass(frozen=True)
class Position:
    """Where the vehicle is, as telemetry reports it (the position estimate)."""

    lat: float
    lon: float
    alt_amsl: float
    alt_rel: float
    vn: float  # m/s north, east, down
    ve: float
    vd: float
    heading_deg: float


def heartbeat(mav: mavlink.MAVLink, fw: Firmware, mode: str, armed: bool) -> Any:
    """HEARTBEAT as the firmware sends it (base_mode and custom_mode its own)."""
    status = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
    return mav.heartbeat_encode(TYPE_QUADROTOR, fw.mav_autopilot, fw.base_mode(mode, armed),
                                fw.modes[mode], status)


def global_position_int(mav: mavlink.MAVLink, boot_s: float, p: Position | None) -> Any:
    """GLOBAL_POSITION_INT; without a position (no GPS fix yet) all zero, heading unknown."""
    boot_ms = int(round(boot_s * 1000)) & 0xFFFFFFFF
    if p is None:
        return mav.global_position_int_encode(boot_ms, 0, 0, 0, 0, 0, 0, 0, 0xFFFF)
    return mav.global_position_int_encode(
        boot_ms, round(p.lat * 1e7), round(p.lon * 1e7), round(p.alt_amsl * 1000),
        round(p.alt_rel * 1000), round(p.vn * 100), round(p.ve * 100), round(p.vd * 100),
        round(p.heading_deg * 100) % 36000,
    )  # fmt: skip


def mission_current(mav: mavlink.MAVLink, fw: Firmware, seq: int, stored: int, state: int,
                    mode: str) -> Any:
    """MISSION_CURRENT as ArduPilot's GCS_MAVLINK::send_mission_current sends it: total
    excludes home where the firmware stores it, mission_mode 1 in AUTO, else 0 (unknown)."""
    if stored == 0:
        return mav.mission_current_encode(0, 0, MISSION_STATE_NO_MISSION, 0)
    total = stored - fw.first_seq
    return mav.mission_current_encode(seq, total, state, 1 if mode == "AUTO" else 0)

"""The telemetry an autopilot sends, encoded once for the live vehicle and the .tlog writer.

Why one encoder: sim-vehicle (mission.fly.autopilot) and a simulated flight's log
(mission.logs.tlog) must say the same thing for the same vehicle state, as the firmware they
impersonate would (mission.firmware): HEARTBEAT, GLOBAL_POSITION_INT, MISSION_CURRENT, SYS_STATUS,
GPS_RAW_INT, ATTITUDE, VFR_HUD, BATTERY_STATUS, EXTENDED_SYS_STATE, STATUSTEXT, and per
beacon broadcast the firmware's message -- CAMERA_FEEDBACK (ArduPilot) or CAMERA_TRIGGER (PX4)
for a camera-style broadcast, RELAY_STATUS for a relay (and its drop half a DO_REPEAT_RELAY
period later), SERVO_OUTPUT_RAW for a servo (and its return to trim half a DO_REPEAT_SERVO
period later). A Lua script message leaves no trace: only the script itself could send one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # CAMERA_FEEDBACK is ArduPilot's

from mission import commands as cmd
from mission.commands import TYPE_QUADROTOR
from mission.firmware import Firmware
from mission.fly.battery import Battery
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
    return mav.heartbeat_encode(
        TYPE_QUADROTOR, fw.mav_autopilot, fw.base_mode(mode, armed), fw.modes[mode], status
    )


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


def mission_current(
    mav: mavlink.MAVLink, fw: Firmware, seq: int, stored: int, state: int, mode: str
) -> Any:
    """MISSION_CURRENT as ArduPilot's GCS_MAVLINK::send_mission_current sends it: total
    excludes home where the firmware stores it, mission_mode 1 in AUTO, else 0 (unknown)."""
    if stored == 0:
        return mav.mission_current_encode(0, 0, MISSION_STATE_NO_MISSION, 0)
    total = stored - fw.first_seq
    return mav.mission_current_encode(seq, total, state, 1 if mode == "AUTO" else 0)


GRAVITY = 9.80665
STATUSTEXT_CHUNK = 50  # characters a STATUSTEXT carries
# SYS_STATUS sensors every flavour reports present, enabled and healthy.
_SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
)
_LANDING = (cmd.NAV_LAND, cmd.NAV_RETURN_TO_LAUNCH)


def _boot_ms(boot_s: float) -> int:
    return int(round(boot_s * 1000)) & 0xFFFFFFFF


def sys_status(mav: mavlink.MAVLink, battery: Battery, fence: bool, fixed: bool) -> Any:
    """SYS_STATUS with health only among the present bits (MAVSDK reads is_armable from the
    PREARM_CHECK bit: healthy once the vehicle has a position); the geofence is present with a
    stored fence, never breached."""
    present = _SENSORS | mavlink.MAV_SYS_STATUS_PREARM_CHECK
    present |= mavlink.MAV_SYS_STATUS_GEOFENCE if fence else 0
    health = (
        present
        if fixed
        else present & ~(mavlink.MAV_SYS_STATUS_PREARM_CHECK | mavlink.MAV_SYS_STATUS_SENSOR_GPS)
    )
    return mav.sys_status_encode(
        present, present, health, 200, round(battery.voltage * 1000),
        round(battery.current_a * 100), battery.remaining, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip


def battery_status(mav: mavlink.MAVLink, battery: Battery) -> Any:
    """BATTERY_STATUS of battery 0: cell voltages (the rest unused), current, consumed mAh."""
    cell_mv = round(1000 * battery.voltage / battery.cells)
    cells = [cell_mv] * min(battery.cells, 10) + [0xFFFF] * (10 - min(battery.cells, 10))
    return mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 0x7FFF, cells,
        round(battery.current_a * 100), round(battery.consumed_mah), -1, battery.remaining,
    )  # fmt: skip


def gps_raw_int(mav: mavlink.MAVLink, boot_s: float, p: Position | None) -> Any:
    """GPS_RAW_INT: a 3-D fix with 12 satellites, or no fix (before a position)."""
    usec = int(boot_s * 1e6)
    if p is None:
        return mav.gps_raw_int_encode(usec, 1, 0, 0, 0, 0xFFFF, 0xFFFF, 0, 0xFFFF, 0)
    return mav.gps_raw_int_encode(
        usec, 3, round(p.lat * 1e7), round(p.lon * 1e7), round(p.alt_amsl * 1000), 80, 120,
        round(math.hypot(p.vn, p.ve) * 100), round(p.heading_deg * 100) % 36000, 12,
    )  # fmt: skip


def attitude(
    mav: mavlink.MAVLink, boot_s: float, heading_deg: float, accel_enu: tuple[float, float, float]
) -> Any:
    """ATTITUDE of a multicopter that tilts to accelerate: pitch forward (negative) against
    the acceleration along its heading, roll into the acceleration across it."""
    yaw = math.radians(heading_deg)
    ae, an, _ = accel_enu
    forward = an * math.cos(yaw) + ae * math.sin(yaw)
    right = -an * math.sin(yaw) + ae * math.cos(yaw)
    pitch, roll = -math.atan2(forward, GRAVITY), math.atan2(right, GRAVITY)
    return mav.attitude_encode(
        _boot_ms(boot_s), roll, pitch, math.atan2(math.sin(yaw), math.cos(yaw)), 0.0, 0.0, 0.0
    )


def vfr_hud(mav: mavlink.MAVLink, p: Position | None, airborne: bool) -> Any:
    """VFR_HUD: ground speed (no airspeed sensor: the same), heading, throttle, AMSL, climb."""
    if p is None:
        return mav.vfr_hud_encode(0.0, 0.0, 0, 0, 0.0, 0.0)
    speed = math.hypot(p.vn, p.ve)
    return mav.vfr_hud_encode(
        speed, speed, round(p.heading_deg) % 360, 50 if airborne else 0, p.alt_amsl, -p.vd
    )


def landed_state(on_ground: bool, mode: str, command: int | None, vd: float) -> int:
    """MAV_LANDED_STATE: climbing in GUIDED or on a NAV_TAKEOFF is a takeoff, descending in LAND,
    or on the final descent of an RTL or NAV_LAND, a landing."""
    if on_ground:
        return mavlink.MAV_LANDED_STATE_ON_GROUND
    auto_item = command if mode == "AUTO" else None
    if vd < -0.2 and (mode == "GUIDED" or auto_item == cmd.NAV_TAKEOFF):
        return mavlink.MAV_LANDED_STATE_TAKEOFF
    if vd > 0.2 and (mode in ("LAND", "RTL") or auto_item in _LANDING):
        return mavlink.MAV_LANDED_STATE_LANDING
    return mavlink.MAV_LANDED_STATE_IN_AIR


def extended_sys_state(mav: mavlink.MAVLink, state: int) -> Any:
    return mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, state)


def statustext(mav: mavlink.MAVLink, severity: int, text: str, chunk_id: int) -> list[Any]:
    """STATUSTEXT, in 50-character chunks sharing a nonzero id (MAVLink 2) when longer."""
    data = text.encode("utf-8", "replace")
    if len(data) <= STATUSTEXT_CHUNK:
        return [mav.statustext_encode(severity, data)]
    chunks = [data[i : i + STATUSTEXT_CHUNK] for i in range(0, len(data), STATUSTEXT_CHUNK)]
    if len(chunks[-1]) == STATUSTEXT_CHUNK:
        chunks.append(b"")  # a text that fills its last chunk ends with an empty (NUL) one
    return [mav.statustext_encode(severity, c, chunk_id, k) for k, c in enumerate(chunks)]


# Telemetry streams and their intervals in simulated seconds (SET_MESSAGE_INTERVAL changes them
# on the live vehicle); a simulated flight's log carries the same ones at the same rates.
STREAMS = {
    "HEARTBEAT": 1.0,
    "GLOBAL_POSITION_INT": 0.5,
    "ATTITUDE": 1.0,
    "MISSION_CURRENT": 1.0,
    "GPS_RAW_INT": 2.0,
    "SYS_STATUS": 2.0,
    "EXTENDED_SYS_STATE": 2.0,
    "VFR_HUD": 1.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 10.0,
}


@dataclass(frozen=True)
class Snapshot:
    """The vehicle as telemetry sees it at one instant (position None: no GPS fix yet)."""

    boot_s: float
    position: Position | None
    mode: str
    armed: bool
    on_ground: bool
    command: int | None  # of the item being flown
    accel_enu: tuple[float, float, float]
    home: tuple[float, float, float] | None
    mission: tuple[int, int, int]  # current seq, items stored, MISSION_STATE
    battery: Battery
    fence: bool  # a fence is stored


def home_position(mav: mavlink.MAVLink, home: tuple[float, float, float]) -> Any:
    lat, lon, alt = home
    return mav.home_position_encode(
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
    )


def stream_message(mav: mavlink.MAVLink, fw: Firmware, name: str, s: Snapshot) -> Any | None:
    """One message of a telemetry stream (None: nothing to say, as HOME_POSITION without one)."""
    p = s.position
    if name == "HEARTBEAT":
        return heartbeat(mav, fw, s.mode, s.armed)
    if name == "GLOBAL_POSITION_INT":
        return global_position_int(mav, s.boot_s, p)
    if name == "ATTITUDE":
        return attitude(mav, s.boot_s, p.heading_deg if p else 0.0, s.accel_enu)
    if name == "MISSION_CURRENT":
        return mission_current(mav, fw, *s.mission, s.mode)
    if name == "GPS_RAW_INT":
        return gps_raw_int(mav, s.boot_s, p)
    if name == "SYS_STATUS":
        return sys_status(mav, s.battery, s.fence, p is not None)
    if name == "EXTENDED_SYS_STATE":
        vd = p.vd if p else 0.0
        return extended_sys_state(mav, landed_state(s.on_ground, s.mode, s.command, vd))
    if name == "VFR_HUD":
        return vfr_hud(mav, p, not s.on_ground)
    if name == "BATTERY_STATUS":
        return battery_status(mav, s.battery)
    if name == "HOME_POSITION":
        return None if s.home is None else home_position(mav, s.home)
    return None

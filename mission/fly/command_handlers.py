"""What the autopilot does with COMMAND_LONG / COMMAND_INT, legacy SET_MODE and
MISSION_SET_CURRENT: every handler answers a MAV_RESULT, whatever the values.

Why its own module: the commands are the ground station's vocabulary (arm, modes, takeoff, RTL,
land, start / pause / continue, speed, set-current, message requests); the autopilot module runs
the link and the clock. NaN in a parameter MAVSDK leaves unused means "not given" (MAVLink's
rule), an out-of-range or non-finite value is refused, never converted blindly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from mission.commands import GLOBAL_FRAMES
from mission.firmware import LOCATION_ALT_MAX_M
from mission.fly.telemetry import STREAMS
from mission.fly.vehicle import MISSION_STATE_ACTIVE, Vehicle
from mission.mavlink_env import mavutil

if TYPE_CHECKING:
    from mission.fly.autopilot import MockAutopilot

mavlink = mavutil().mavlink
ACCEPTED, DENIED, FAILED = (
    mavlink.MAV_RESULT_ACCEPTED,
    mavlink.MAV_RESULT_DENIED,
    mavlink.MAV_RESULT_FAILED,
)
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
_FORCE = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM p2: disarm even in the air


def whole(value: float, low: int = 0, high: int = 0xFFFF) -> int | None:
    """A parameter meant as an integer in [low, high]; None for NaN, infinity or out of range."""
    if not math.isfinite(value) or not low <= value <= high:
        return None
    return int(value)


def params_of(msg: Any) -> tuple[float, ...]:
    """The seven params of a COMMAND_LONG, or of a COMMAND_INT (x / y in degrees where global)."""
    if msg.get_type() == "COMMAND_INT":
        scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1.0
        return (msg.param1, msg.param2, msg.param3, msg.param4, msg.x / scale, msg.y / scale, msg.z)
    return (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)


def with_vehicle(ap: MockAutopilot, action: Callable[[Vehicle], bool]) -> int:
    if ap.vehicle is None:
        return mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # no position yet
    return ACCEPTED if action(ap.vehicle) else DENIED


def _arm(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    if p[0] == 1.0:
        return with_vehicle(ap, lambda v: v.arm())
    if p[0] == 0.0:
        return with_vehicle(ap, lambda v: v.disarm(force=p[1] == _FORCE))
    return DENIED


def _set_mode(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    mode = ap.autopilot.decode_mode(p)
    return DENIED if mode is None else with_vehicle(ap, lambda v: v.set_mode(mode))


def _mission_start(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    """As ArduPilot: a mission already running goes on (a repeated command must not restart it)."""
    first = whole(p[0], 1) if p[0] >= 1 else None
    if p[0] >= 1 and first is None:
        return DENIED

    def start(v: Vehicle) -> bool:
        running = v.mode == "AUTO" and v.armed and v.mission_state == MISSION_STATE_ACTIVE
        return True if running and first is None else v.start_mission(first)

    return with_vehicle(ap, start)


def _takeoff(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    alt = p[6]
    if ap.vehicle is None:
        return with_vehicle(ap, lambda v: False)
    if math.isnan(alt):
        alt = ap.vehicle.params.takeoff_alt
    elif ap.autopilot.takeoff_amsl:
        alt -= ap.vehicle.home[2]
    if not abs(alt) < LOCATION_ALT_MAX_M:
        return DENIED
    return with_vehicle(ap, lambda v: v.takeoff(alt))


def _reposition(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    if (
        any(math.isinf(x) for x in p[4:7])
        or not (math.isnan(p[4]) or -90 <= p[4] <= 90)
        or not (math.isnan(p[5]) or -180 <= p[5] <= 180)
    ):
        return DENIED

    def go(v: Vehicle) -> bool:
        s = v.state
        alt = s.alt_rel if math.isnan(p[6]) else p[6] - v.home[2]
        if not abs(alt) < LOCATION_ALT_MAX_M:
            return False
        return v.goto(s.lat if math.isnan(p[4]) else p[4], s.lon if math.isnan(p[5]) else p[5], alt)

    return with_vehicle(ap, go)


def _set_current(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    seq = whole(p[0])
    return DENIED if seq is None else set_current(ap, seq)


def set_current(ap: MockAutopilot, seq: int) -> int:
    """DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: refused with a STATUSTEXT naming the item
    (PX4's "WP CURR CMD: Not in list"); MISSION_CURRENT tells the new one either way."""
    result = with_vehicle(ap, lambda v: v.set_current(seq))
    if result != ACCEPTED:
        ap.say(mavlink.MAV_SEVERITY_WARNING, f"Mission set current {seq} refused: not in list")
    ap.link.send(ap.stream("MISSION_CURRENT"))
    return result


def _pause_continue(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    if p[0] == 0.0:
        return with_vehicle(ap, lambda v: v.pause())
    if p[0] == 1.0:
        return with_vehicle(ap, lambda v: v.resume())
    return DENIED


def _change_speed(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    """As ArduCopter: FAILED unless the speed is above zero."""
    if ap.vehicle is None:
        return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    return ACCEPTED if ap.vehicle.body.change_speed(whole(p[0]), p[1]) else FAILED


def _request_message(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    number = whole(p[0], 0, 0xFFFFFF)
    name = ap.message_names.get(number) if number is not None else None
    msg = ap.stream(name) if name else None
    if msg is None:
        return UNSUPPORTED
    ap.link.send(msg)
    return ACCEPTED


def _message_interval(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    number = whole(p[0], 0, 0xFFFFFF)
    name = ap.message_names.get(number) if number is not None else None
    if name is None or name == "HEARTBEAT":
        return UNSUPPORTED
    interval_us = p[1]
    if math.isnan(interval_us):
        return DENIED
    if interval_us == 0:
        interval = STREAMS.get(name, 0.0)
    else:
        interval = -1.0 if interval_us < 0 else interval_us / 1e6
    ap.set_stream(name, interval)
    return ACCEPTED


def _autopilot_version(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    ap.link.send(ap.stream("AUTOPILOT_VERSION"))
    return ACCEPTED


def _home(ap: MockAutopilot, p: tuple[float, ...]) -> int:
    msg = ap.stream("HOME_POSITION")
    if msg is None:
        return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    ap.link.send(msg)
    return ACCEPTED


COMMANDS: dict[int, Callable[[MockAutopilot, tuple[float, ...]], int]] = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm,
    mavlink.MAV_CMD_DO_SET_MODE: _set_mode,
    mavlink.MAV_CMD_MISSION_START: _mission_start,
    mavlink.MAV_CMD_NAV_TAKEOFF: _takeoff,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda ap, p: with_vehicle(
        ap, lambda v: v.return_to_launch()
    ),
    mavlink.MAV_CMD_NAV_LAND: lambda ap, p: with_vehicle(ap, lambda v: v.land()),
    mavlink.MAV_CMD_DO_REPOSITION: _reposition,
    mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: _set_current,
    mavlink.MAV_CMD_DO_PAUSE_CONTINUE: _pause_continue,
    mavlink.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _message_interval,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _autopilot_version,
    mavlink.MAV_CMD_GET_HOME_POSITION: _home,
}


def on_command(ap: MockAutopilot, msg: Any) -> None:
    """Run a COMMAND_LONG / COMMAND_INT and answer COMMAND_ACK to its sender."""
    handler = COMMANDS.get(msg.command)
    result = UNSUPPORTED if handler is None else ap.guarded(handler, ap, params_of(msg))
    ack = ap.mav.command_ack_encode(
        msg.command,
        result,
        target_system=msg.get_srcSystem(),
        target_component=msg.get_srcComponent(),
    )
    ap.link.send(ack, getattr(msg, "source", None))


def on_set_mode(ap: MockAutopilot, msg: Any) -> None:
    """Legacy SET_MODE: the custom mode, acknowledged as ArduPilot does (COMMAND_ACK for 11)."""
    mode = ap.autopilot.mode_of(msg.custom_mode)
    result = DENIED if mode is None else with_vehicle(ap, lambda v: v.set_mode(mode))
    ack = ap.mav.command_ack_encode(
        mavlink.MAVLINK_MSG_ID_SET_MODE,
        result,
        target_system=msg.get_srcSystem(),
        target_component=msg.get_srcComponent(),
    )
    ap.link.send(ack, getattr(msg, "source", None))

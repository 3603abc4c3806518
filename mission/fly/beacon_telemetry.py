"""The telemetry a real autopilot sends when it fires the beacon, for one broadcast event.

Shared by the offline .tlog writer and sim-vehicle, so a simulated log and a live one say the
same thing: CAMERA_FEEDBACK (ArduPilot) or CAMERA_TRIGGER (PX4) for a camera-style broadcast,
RELAY_STATUS for a relay (and its drop half a DO_REPEAT_RELAY period later), SERVO_OUTPUT_RAW
for a servo (and its return to trim half a DO_REPEAT_SERVO period later). A Lua script message
leaves no trace: only the script itself could send one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # CAMERA_FEEDBACK is ArduPilot's

from mission.fly.vehicle import Event

SERVO_TRIM_PWM = 1500  # ArduPilot's SERVOn_TRIM default: where DO_REPEAT_SERVO returns to


@dataclass(frozen=True)
class BeaconContext:
    """What the messages need beyond the event: who sends, when, and from where."""

    camera_message: str  # "CAMERA_FEEDBACK" or "CAMERA_TRIGGER"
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
    if d["kind"] == "camera":
        usec = int(round(ctx.epoch_s * 1e6))
        if ctx.camera_message == "CAMERA_TRIGGER":
            return [(0.0, mav.camera_trigger_encode(usec, int(d["index"])))], relays
        msg = mav.camera_feedback_encode(
            usec, ctx.system_id, 0, int(d["index"]), round(event.lat * 1e7), round(event.lon * 1e7),
            event.alt_rel + ctx.home_alt, event.alt_rel, 0.0, 0.0, ctx.heading_deg, 0.0,
            mavlink.CAMERA_FEEDBACK_PHOTO, int(d["index"]),
        )  # fmt: skip
        return [(0.0, msg)], relays
    boot_ms = int(round(ctx.boot_s * 1000)) & 0xFFFFFFFF
    if d["kind"] == "relay":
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
    if d["kind"] == "servo":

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

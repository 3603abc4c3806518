"""What a ground station sees of each firmware: identity, mode numbers, storage, refusals.

Shared by sim-vehicle (which impersonates the firmware) and the offline .tlog writer (which
stamps heartbeats with the same mode numbers), so neither needs the other.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.fly.protocol import FENCE, MISSION, RALLY
from mission.fly.vehicle import (
    DO_REPEAT_RELAY,
    DO_REPEAT_SERVO,
    DO_SEND_SCRIPT_MESSAGE,
    DO_SET_RELAY,
    DO_SET_SERVO,
)


def _px4_mode(main: int, sub: int = 0) -> int:
    """PX4 packs its main and sub mode into custom_mode's third and fourth bytes."""
    return (main << 16) | (sub << 24)


@dataclass(frozen=True)
class Autopilot:
    """What a ground station sees of a firmware: identity, mode numbers, limits, checks."""

    name: str
    mav_autopilot: int
    modes: dict[str, int]  # vehicle mode -> custom_mode; the first entry of a number decodes it
    capacity: dict[int, int]  # items per mission type (ArduPilot's includes home)
    rejected: frozenset[int]  # mission commands the firmware refuses outright
    version: int  # flight_sw_version: major, minor, patch, type (0xff = official)
    beacon_message: str  # what the firmware emits when it fires the camera

    def decode_mode(self, params: tuple[float, ...]) -> str | None:
        """The vehicle mode a DO_SET_MODE asks for (p2 custom mode; PX4: p2 main, p3 sub)."""
        if self.mav_autopilot == mavlink.MAV_AUTOPILOT_PX4:
            number = _px4_mode(int(params[1]), int(params[2]))
        else:
            number = int(params[1])
        return next((m for m, n in self.modes.items() if n == number), None)


_USER_COMMANDS = frozenset(range(mavlink.MAV_CMD_USER_1, mavlink.MAV_CMD_USER_5 + 1))
AUTOPILOTS = {
    "ardupilot": Autopilot(
        name="ardupilot",
        mav_autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        modes={"STABILIZE": 0, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9},
        capacity={MISSION: 650, FENCE: 100, RALLY: 10},
        rejected=_USER_COMMANDS,
        version=(4 << 24) | (5 << 16) | (7 << 8) | 0xFF,
        beacon_message="CAMERA_FEEDBACK",
    ),
    "px4": Autopilot(
        name="px4",
        mav_autopilot=mavlink.MAV_AUTOPILOT_PX4,
        modes={
            "STABILIZE": _px4_mode(7),
            "AUTO": _px4_mode(4, 4),
            "LOITER": _px4_mode(4, 3),
            "GUIDED": _px4_mode(4, 3),
            "RTL": _px4_mode(4, 5),
            "LAND": _px4_mode(4, 6),
        },
        capacity={MISSION: 2000, FENCE: 64, RALLY: 8},
        rejected=_USER_COMMANDS
        | {DO_SET_RELAY, DO_REPEAT_RELAY, DO_SET_SERVO, DO_REPEAT_SERVO, DO_SEND_SCRIPT_MESSAGE},
        version=(1 << 24) | (15 << 16) | (0 << 8) | 0xFF,
        beacon_message="CAMERA_TRIGGER",
    ),
}

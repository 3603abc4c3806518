"""Each autopilot flavour described once: storage, refusals, modes and what it says on the wire.

Why one place: the planner (sortie size), the file writers, the kinematic vehicle, sim-vehicle,
the .tlog writer and the replay audit all depend on the same firmware facts; each asks this
module instead of deciding for itself. Facts come from the firmware sources named beside them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from mission import commands as cmd
from mission.model import Mission, MissionItem

# Frames a mission item may use on either firmware (the model flies no local frames).
_MISSION_FRAMES = cmd.GLOBAL_FRAMES | {cmd.FRAME_MISSION}

# Commands whose param4 is the heading (MAVLink common.xml: "NaN to use the current system yaw
# heading mode"). 0 there is an order to face north: PX4's parse_mavlink_mission_item
# (src/modules/mavlink/mavlink_mission.cpp) stores wrap_2pi(radians(param4)) as the item's yaw,
# and its navigator turns to a finite yaw only (mission_block.cpp is_mission_item_reached:
# PX4_ISFINITE(_mission_item.yaw)); a NaN yaw keeps MIS_YAWMODE (face the next waypoint).
_YAW_PARAM4 = frozenset({cmd.NAV_WAYPOINT, cmd.NAV_LOITER_UNLIM, cmd.NAV_LAND, cmd.NAV_TAKEOFF})


def _px4_mode(main: int, sub: int = 0) -> int:
    """PX4 packs its main and sub mode into custom_mode's third and fourth bytes."""
    return (main << 16) | (sub << 24)


def _version(major: int, minor: int, patch: int) -> int:
    """flight_sw_version: major, minor, patch, type (0xff = official)."""
    return (major << 24) | (minor << 16) | (patch << 8) | 0xFF


@dataclass(frozen=True)
class FenceCapacity:
    """What a firmware's fence storage holds, counted in vertices."""

    vertices: float
    per_polygon: float = 0.0  # storage one polygon takes beyond its vertices, in vertices


@dataclass(frozen=True)
class Firmware:
    """What a ground station sees of one autopilot flavour, and what it accepts."""

    name: str
    label: str  # as users write it, in warnings
    mav_autopilot: int
    home_is_item_0: bool  # stores home as mission item 0 (the uploaded list starts with it)
    modes: dict[str, int]  # vehicle mode -> custom_mode; the first entry of a number decodes it
    base_flags: int  # HEARTBEAT base_mode bits set in every mode
    mode_flags: dict[str, int]  # base_mode bits a mode adds
    mission_capacity: int  # items, home included where home_is_item_0
    fence_capacity: int  # fence items (polygon vertices) the mission protocol accepts
    fence_storage: FenceCapacity  # what the stored polygons may take (fence.fit_fence)
    rally_capacity: int
    refused: frozenset[int]  # mission commands it refuses outright (MAV_MISSION_UNSUPPORTED)
    positionless_frames: frozenset[int] | None  # frames for commands without a position; None: any
    nan_params: dict[int, frozenset[int]]  # command -> params (1..4) that may be NaN; else none
    takeoff_amsl: bool  # a MAV_CMD_NAV_TAKEOFF command's p7 is AMSL (else above home)
    version: int
    beacon_message: dict[int, str | None]  # beacon command -> telemetry message it emits

    @property
    def first_seq(self) -> int:
        """Sequence number of the first mission item on the vehicle (the one function that
        decides whether home is stored in front of the items)."""
        return 1 if self.home_is_item_0 else 0

    def uploaded_count(self, items: int) -> int:
        """How many items a mission of `items` items occupies on the vehicle."""
        return items + self.first_seq

    def stored_items(self, mission: Mission) -> list[MissionItem]:
        """The list the autopilot stores after an upload (MAVSDK inserts home where it goes)."""
        items = list(mission.items)
        if self.first_seq:
            lat, lon, alt = mission.home
            items.insert(0, MissionItem(cmd.NAV_WAYPOINT, cmd.FRAME_GLOBAL, (0, 0, 0, 0, lat, lon, alt)))
        return items

    def reported_seqs(self, items: Sequence[MissionItem]) -> list[int]:
        """Sequence numbers, on the vehicle, of the items it reports reached: all but DO_JUMP."""
        return [self.first_seq + i for i, it in enumerate(items) if it.command != cmd.DO_JUMP]

    @property
    def capacity(self) -> dict[int, int]:
        """Items per MAV_MISSION_TYPE, as the mission protocol checks MISSION_COUNT."""
        return {cmd.MISSION: self.mission_capacity, cmd.FENCE: self.fence_capacity,
                cmd.RALLY: self.rally_capacity}

    def accepts_frame(self, command: int, frame: int) -> bool:
        """Whether a mission command may come in this frame (global or MISSION; DO items in
        positionless_frames)."""
        if frame not in _MISSION_FRAMES:
            return False
        return cmd.is_nav(command) or self.positionless_frames is None \
            or frame in self.positionless_frames

    def bad_nan_param(self, command: int, params: Sequence[float]) -> int | None:
        """The first of p1..p4 (1-based) that is NaN or infinite where the firmware refuses it."""
        allowed = self.nan_params.get(command, frozenset())
        for k, value in enumerate(params[:4], start=1):
            if math.isinf(value) or (math.isnan(value) and k not in allowed):
                return k
        return None

    def yaw(self, command: int) -> float:
        """param4 of a NAV item the planner writes: NaN (the autopilot's own heading mode,
        QGroundControl's null) where the command's p4 is a heading and the firmware takes NaN
        there (nan_params: ArduPilot's AP_Mission::sanity_check_params refuses NaN in p4 of
        LOITER_UNLIM), else 0."""
        if command in _YAW_PARAM4 and 4 in self.nan_params.get(command, frozenset()):
            return math.nan
        return 0.0

    def base_mode(self, mode: str, armed: bool) -> int:
        """HEARTBEAT base_mode for a vehicle mode."""
        armed_flag = cmd.MODE_FLAG_SAFETY_ARMED if armed else 0
        return self.base_flags | self.mode_flags.get(mode, 0) | armed_flag

    def decode_mode(self, params: tuple[float, ...]) -> str | None:
        """The vehicle mode a DO_SET_MODE asks for (p2 custom mode; PX4: p2 main, p3 sub)."""
        if self.mav_autopilot == cmd.AUTOPILOT_PX4:
            number = _px4_mode(int(params[1]), int(params[2]))
        else:
            number = int(params[1])
        return next((m for m, n in self.modes.items() if n == number), None)


_CAMERA = (cmd.DO_SET_CAM_TRIGG_DIST, cmd.DO_DIGICAM_CONTROL, cmd.IMAGE_START_CAPTURE)
_ARDUPILOT_ONLY = frozenset({cmd.DO_SET_RELAY, cmd.DO_REPEAT_RELAY, cmd.DO_SET_SERVO,
                             cmd.DO_REPEAT_SERVO, cmd.DO_SEND_SCRIPT_MESSAGE})
_GUIDED = cmd.MODE_FLAG_GUIDED_ENABLED
_PX4_AUTO = cmd.MODE_FLAG_AUTO_ENABLED | cmd.MODE_FLAG_GUIDED_ENABLED | cmd.MODE_FLAG_STABILIZE_ENABLED

FIRMWARES: dict[str, Firmware] = {
    "ardupilot": Firmware(
        name="ardupilot",
        label="ArduPilot",
        mav_autopilot=cmd.AUTOPILOT_ARDUPILOTMEGA,
        # libraries/AP_Mission/AP_Mission.cpp: write_home_to_storage() keeps home as command 0.
        home_is_item_0=True,
        modes={"STABILIZE": 0, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9},
        # ArduCopter/GCS_MAVLink_Copter.cpp base_mode(): STABILIZE | MANUAL_INPUT | CUSTOM_MODE
        # always, GUIDED while the position controller runs, never AUTO_ENABLED.
        base_flags=cmd.MODE_FLAG_STABILIZE_ENABLED | cmd.MODE_FLAG_MANUAL_INPUT_ENABLED
        | cmd.MODE_FLAG_CUSTOM_MODE_ENABLED,
        mode_flags={"AUTO": _GUIDED, "GUIDED": _GUIDED, "LOITER": _GUIDED, "RTL": _GUIDED,
                    "LAND": _GUIDED},
        # libraries/StorageManager/StorageManager.cpp, Copter layout on 16 KB boards: mission
        # 2422 + 2132 + 5204 bytes at 15 a command (AP_Mission) = 650 with home; fence
        # 48 + 256 + 256 bytes, AC_PolyFence_loader::max_items() = bytes / 8 = 70; rally
        # 90 + 300 + 300 bytes at 15 a point (AP_Rally) = 46.
        mission_capacity=650,
        fence_capacity=70,
        # AC_PolyFence_loader::fence_storage_space_required (libraries/AC_Fence/
        # AC_PolyFence_loader.cpp): 4 header bytes, 1 end marker, per polygon 1 type byte and 1
        # count byte, 8 bytes a vertex; write_fence refuses more than the 560 bytes above.
        fence_storage=FenceCapacity((560 - 4 - 1) / 8, 2 / 8),
        rally_capacity=46,
        refused=cmd.USER_COMMANDS,
        positionless_frames=None,
        # AP_Mission::sanity_check_params: NaN only in p4 of these (VTOL_LAND also p3).
        nan_params={
            cmd.NAV_WAYPOINT: frozenset({4}), cmd.NAV_LAND: frozenset({4}),
            cmd.NAV_TAKEOFF: frozenset({4}), cmd.NAV_VTOL_TAKEOFF: frozenset({4}),
            cmd.NAV_VTOL_LAND: frozenset({3, 4}),
        },
        takeoff_amsl=False,
        version=_version(4, 5, 7),
        # AP_Camera sends CAMERA_FEEDBACK per picture; AP_Relay and SRV_Channels report in
        # RELAY_STATUS and SERVO_OUTPUT_RAW; a script message reaches only the Lua script.
        beacon_message={
            **dict.fromkeys(_CAMERA, "CAMERA_FEEDBACK"),
            cmd.DO_SET_RELAY: "RELAY_STATUS", cmd.DO_REPEAT_RELAY: "RELAY_STATUS",
            cmd.DO_SET_SERVO: "SERVO_OUTPUT_RAW", cmd.DO_REPEAT_SERVO: "SERVO_OUTPUT_RAW",
            cmd.DO_SEND_SCRIPT_MESSAGE: None,
        },
    ),
    "px4": Firmware(
        name="px4",
        label="PX4",
        mav_autopilot=cmd.AUTOPILOT_PX4,
        home_is_item_0=False,
        modes={
            "STABILIZE": _px4_mode(7),
            "AUTO": _px4_mode(4, 4),
            "LOITER": _px4_mode(4, 3),
            "GUIDED": _px4_mode(4, 3),
            "RTL": _px4_mode(4, 5),
            "LAND": _px4_mode(4, 6),
        },
        # src/modules/mavlink/mavlink_messages.cpp get_mavlink_navigation_mode(): CUSTOM_MODE
        # always; AUTO | GUIDED | STABILIZE in every AUTO_* state; MANUAL_INPUT | STABILIZE in
        # STABILIZED.
        base_flags=cmd.MODE_FLAG_CUSTOM_MODE_ENABLED,
        mode_flags={"STABILIZE": cmd.MODE_FLAG_MANUAL_INPUT_ENABLED | cmd.MODE_FLAG_STABILIZE_ENABLED,
                    **dict.fromkeys(("AUTO", "GUIDED", "LOITER", "RTL", "LAND"), _PX4_AUTO)},
        # NuttX boards: 2000 mission items; src/lib/dataman/dataman.h DM_KEY_FENCE_POINTS_MAX 64
        # and DM_KEY_SAFE_POINTS_MAX 32, less the first of each that mavlink_mission.h's
        # MAX_COUNT keeps for the stats.
        mission_capacity=2000,
        fence_capacity=63,
        fence_storage=FenceCapacity(63),  # one dataman fence point a vertex
        rally_capacity=31,
        refused=cmd.USER_COMMANDS | _ARDUPILOT_ONLY,
        # src/modules/mavlink/mavlink_mission.cpp parse_mavlink_mission_item(): commands without
        # a position only in MAV_FRAME_MISSION.
        positionless_frames=frozenset({cmd.FRAME_MISSION}),
        # Not checked against PX4's source: the rule the mock always applied (NaN yaw, p4, of
        # any NAV command; QGroundControl writes it as null).
        nan_params={c: frozenset({4}) for c in range(cmd.NAV_LAST)},
        takeoff_amsl=True,  # as the mock always took it; not rechecked in PX4's source
        version=_version(1, 15, 0),
        beacon_message={**dict.fromkeys(_CAMERA, "CAMERA_TRIGGER")},  # camera_trigger module
    ),
}

# Every message some firmware emits for a beacon: what a log audit looks for.
BEACON_MESSAGES = frozenset(
    m for fw in FIRMWARES.values() for m in fw.beacon_message.values() if m is not None
)


def firmware(name: str) -> Firmware:
    """The description of a firmware by its name ('ardupilot' or 'px4')."""
    try:
        return FIRMWARES[name]
    except KeyError:
        raise ValueError(f"firmware must be one of {', '.join(FIRMWARES)}, not {name!r}") from None

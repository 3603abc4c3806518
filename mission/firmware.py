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

# libraries/AP_Common/Location.h: LOCATION_ALT_MAX_M, the largest altitude a Location holds; the
# model refuses it on either firmware (PX4 stores it, and its feasibility check refuses it later).
LOCATION_ALT_MAX_M = 83000.0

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
class MissionProtocol:
    """How the firmware's vehicle side runs an upload, as a ground station sees it."""

    request: str  # the message it asks for each item with
    rerequest_s: float  # asks for the awaited item again after this long
    give_up_s: float  # no item for this long: the upload is cancelled (OPERATION_CANCELLED)
    out_of_sequence: int | None  # MISSION_ACK for an item other than the awaited one; None: ignored
    foreign_item: int | None  # MISSION_ACK for an item from another uploader; None: ignored
    busy_count: int  # MISSION_ACK for a MISSION_COUNT from another uploader during an upload
    busy_download: (
        int | None
    )  # MISSION_ACK for a download asked for during an upload; None: ignored
    jump_target_checked: bool  # DO_JUMP to item 0 or past the end is MAV_MISSION_ERROR
    min_fence_vertices: int  # a polygon vertex whose p1 (vertex count) is lower: MAV_MISSION_ERROR
    done_text: str | None  # STATUSTEXT once an upload is stored


@dataclass(frozen=True)
class Param:
    """One parameter as the firmware names it; `model` is the VehicleParams field behind it
    (value = field * scale, e.g. 100 for a cm parameter over metres), else it only stores."""

    name: str
    unit: str
    low: float
    high: float
    model: str | None = None
    scale: float = 1.0
    default: float = 0.0  # for parameters without a model field
    param_type: int = cmd.PARAM_TYPE_REAL32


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
    position_commands: frozenset[int]  # commands it stores with a position
    position_frames: frozenset[int]  # frames those may come in
    # Commands it takes without a position, and their frames; None: any known command, any frame.
    positionless_commands: frozenset[int] | None
    positionless_frames: frozenset[int] | None
    nan_params: dict[int, frozenset[int]] | None  # command -> p1..p4 that may be NaN; None: any
    protocol: MissionProtocol
    params: tuple[Param, ...]
    int_params_bytewise: bool  # PARAM_VALUE carries an integer's bytes (else its value as float)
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
            items.insert(
                0, MissionItem(cmd.NAV_WAYPOINT, cmd.FRAME_GLOBAL, (0, 0, 0, 0, lat, lon, alt))
            )
        return items

    def reported_seqs(self, items: Sequence[MissionItem]) -> list[int]:
        """Sequence numbers, on the vehicle, of the items it reports reached: all but DO_JUMP."""
        return [self.first_seq + i for i, it in enumerate(items) if it.command != cmd.DO_JUMP]

    @property
    def capacity(self) -> dict[int, int]:
        """Items per MAV_MISSION_TYPE, as the mission protocol checks MISSION_COUNT."""
        return {
            cmd.MISSION: self.mission_capacity,
            cmd.FENCE: self.fence_capacity,
            cmd.RALLY: self.rally_capacity,
        }

    def bad_nan_param(self, command: int, params: Sequence[float]) -> int | None:
        """The first of p1..p4 (1-based) that is NaN or infinite where the firmware refuses it."""
        if self.nan_params is None:
            return None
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
        takes_nan = self.nan_params is None or 4 in self.nan_params.get(command, frozenset())
        return math.nan if command in _YAW_PARAM4 and takes_nan else 0.0

    def base_mode(self, mode: str, armed: bool) -> int:
        """HEARTBEAT base_mode for a vehicle mode."""
        armed_flag = cmd.MODE_FLAG_SAFETY_ARMED if armed else 0
        return self.base_flags | self.mode_flags.get(mode, 0) | armed_flag

    def decode_mode(self, params: tuple[float, ...]) -> str | None:
        """The vehicle mode a DO_SET_MODE asks for (p2 custom mode; PX4: p2 main, p3 sub);
        None for a number no mode has, NaN or out of range included."""
        main, sub = params[1], params[2]
        if not (
            _small_whole(main) and (self.mav_autopilot != cmd.AUTOPILOT_PX4 or _small_whole(sub))
        ):
            return None
        if self.mav_autopilot == cmd.AUTOPILOT_PX4:
            return self.mode_of(_px4_mode(int(main), int(sub)))
        return self.mode_of(int(main))

    def mode_of(self, custom_mode: int) -> str | None:
        """The vehicle mode of a HEARTBEAT / SET_MODE custom_mode (the first mode with it)."""
        return next((m for m, n in self.modes.items() if n == custom_mode), None)


def _small_whole(value: float) -> bool:
    """A mode number as a float: finite, whole and within a byte."""
    return math.isfinite(value) and value == int(value) and 0 <= value < 256


_CAMERA = (cmd.DO_SET_CAM_TRIGG_DIST, cmd.DO_DIGICAM_CONTROL, cmd.IMAGE_START_CAPTURE)
_ARDUPILOT_ONLY = frozenset(
    {
        cmd.DO_SET_RELAY,
        cmd.DO_REPEAT_RELAY,
        cmd.DO_SET_SERVO,
        cmd.DO_REPEAT_SERVO,
        cmd.DO_SEND_SCRIPT_MESSAGE,
    }
)
_GUIDED = cmd.MODE_FLAG_GUIDED_ENABLED
_PX4_AUTO = (
    cmd.MODE_FLAG_AUTO_ENABLED | cmd.MODE_FLAG_GUIDED_ENABLED | cmd.MODE_FLAG_STABILIZE_ENABLED
)

# libraries/AP_Mission/AP_Mission.cpp stored_in_location(): the commands ArduPilot keeps with a
# Location; mavlink_int_to_mission_cmd() checks their lat / lon / alt and frame (terrain frames
# on Copter, built with AP_TERRAIN_AVAILABLE) and leaves the frame of every other command alone.
_AP_POSITION_COMMANDS = frozenset(
    {
        cmd.NAV_WAYPOINT,
        cmd.NAV_LOITER_UNLIM,
        cmd.NAV_LOITER_TURNS,
        cmd.NAV_LOITER_TIME,
        cmd.NAV_LAND,
        cmd.NAV_TAKEOFF,
        cmd.NAV_CONTINUE_AND_CHANGE_ALT,
        cmd.NAV_LOITER_TO_ALT,
        cmd.NAV_SPLINE_WAYPOINT,
        cmd.NAV_GUIDED_ENABLE,
        cmd.DO_SET_HOME,
        cmd.DO_LAND_START,
        cmd.DO_GO_AROUND,
        cmd.DO_SET_ROI,
        cmd.NAV_VTOL_TAKEOFF,
        cmd.NAV_VTOL_LAND,
        cmd.NAV_PAYLOAD_PLACE,
    }
)
_AP_POSITION_FRAMES = cmd.GLOBAL_FRAMES | {cmd.FRAME_MISSION}
# src/modules/mavlink/mavlink_mission.cpp parse_mavlink_mission_item(): in a global frame (0, 3,
# and 5 / 6 from MISSION_ITEM_INT) only these commands, else MAV_MISSION_UNSUPPORTED; in
# MAV_FRAME_MISSION only the second list (RTL and NAV_DELAY included); any other frame, terrain
# frames too, is MAV_MISSION_UNSUPPORTED_FRAME. No NaN check anywhere.
_PX4_POSITION_COMMANDS = frozenset(
    {
        cmd.NAV_WAYPOINT,
        cmd.NAV_LOITER_UNLIM,
        cmd.NAV_LOITER_TIME,
        cmd.NAV_LAND,
        cmd.NAV_TAKEOFF,
        cmd.NAV_LOITER_TO_ALT,
        cmd.NAV_ROI,
        cmd.DO_SET_ROI,
        cmd.DO_SET_ROI_LOCATION,
        cmd.NAV_VTOL_TAKEOFF,
        cmd.NAV_VTOL_LAND,
        cmd.CONDITION_GATE,
        *cmd.FENCE_COMMANDS,
        cmd.NAV_RALLY_POINT,
    }
)
_PX4_POSITIONLESS_COMMANDS = frozenset(
    {
        cmd.DO_JUMP,
        cmd.NAV_ROI,
        cmd.DO_SET_ROI,
        42600,
        211,  # DO_WINCH, DO_GRIPPER
        cmd.DO_CHANGE_SPEED,
        cmd.DO_SET_HOME,
        cmd.DO_LAND_START,
        2003,
        cmd.DO_DIGICAM_CONTROL,
        204,
        205,
        1000,
        532,
        1001,  # mount configure / control, gimbal pitch-yaw, focus, gimbal config
        cmd.IMAGE_START_CAPTURE,
        cmd.IMAGE_STOP_CAPTURE,
        2500,
        2501,
        200,  # video start / stop / control
        cmd.DO_SET_CAM_TRIGG_DIST,
        260,
        214,
        530,
        534,
        3000,  # oblique survey, trigger interval,
        cmd.NAV_DELAY,
        cmd.NAV_RETURN_TO_LAUNCH,
        196,
        197,  # camera mode / source, VTOL transition,
        112,
        114,
        187,  # ROI next offset / none, CONDITION_DELAY / _DISTANCE, DO_SET_ACTUATOR
    }
)

_CM = 100.0  # ArduPilot keeps distances and speeds in cm, cm/s, cm/s/s


_INT8, _INT16, _INT32 = cmd.PARAM_TYPE_INT8, cmd.PARAM_TYPE_INT16, cmd.PARAM_TYPE_INT32
# Names, units and ranges from ArduCopter/Parameters.cpp, AC_WPNav.cpp, AC_Fence.cpp,
# AP_Camera_Params.cpp and AP_BattMonitor_Params.cpp (4.5).
_AP_PARAMS = (
    Param("WPNAV_SPEED", "cm/s", 10, 2000, "speed", _CM),
    Param("WPNAV_ACCEL", "cm/s/s", 50, 500, "accel", _CM),
    Param("WPNAV_SPEED_UP", "cm/s", 10, 1000, "climb_rate", _CM),
    Param("WPNAV_SPEED_DN", "cm/s", 10, 500, "descent_rate", _CM),
    Param("WPNAV_ACCEL_Z", "cm/s/s", 50, 500, "accel_z", _CM),
    Param("WPNAV_RADIUS", "cm", 5, 1000, "acceptance_radius", _CM),
    Param("RTL_ALT", "cm", 30, 300000, "rtl_alt", _CM),
    # ArduPilot 4.7's name for it, in metres: MAVSDK 4.1's Action reads and sets this one.
    Param("RTL_ALT_M", "m", 0.3, 3000, "rtl_alt"),
    Param("LAND_SPEED", "cm/s", 30, 200, "land_speed", _CM),
    Param("LAND_ALT_LOW", "cm", 100, 10000, "land_alt_low", _CM),
    Param("PILOT_TKOFF_ALT", "cm", 0, 1000, "takeoff_alt", _CM),
    Param("FENCE_ENABLE", "", 0, 1, param_type=_INT8),
    Param("FENCE_TYPE", "", 0, 15, default=7, param_type=_INT8),
    Param("FENCE_ACTION", "", 0, 7, default=1, param_type=_INT8),
    Param("FENCE_ALT_MAX", "m", 10, 1000, default=100),
    Param("FENCE_RADIUS", "m", 30, 10000, default=300),
    Param("CAM1_TYPE", "", 0, 7, param_type=_INT8),
    Param("CAM1_TRIGG_DIST", "m", 0, 1000),
    Param("CAM1_DURATION", "s", 0, 5, default=0.1),
    Param("BATT_MONITOR", "", 0, 30, default=4, param_type=_INT8),
    Param("BATT_CAPACITY", "mAh", 0, 1_000_000, "battery_mah", param_type=_INT32),
    Param("BATT_LOW_VOLT", "V", 0, 100, default=14.0),
    Param("BATT_CRT_VOLT", "V", 0, 100, default=13.2),
    Param("BATT_FS_LOW_ACT", "", 0, 7, param_type=_INT8),
    Param("ARMING_CHECK", "", 0, 0x7FFFFFFF, default=1, param_type=_INT32),
)
# Names, units and ranges from PX4's module.yaml / *_params.c (mc_pos_control, navigator,
# geofence, camera_trigger, battery) for 1.15.
_PX4_PARAMS = (
    Param("MPC_XY_CRUISE", "m/s", 3, 20, "speed"),
    Param("MPC_XY_VEL_MAX", "m/s", 0, 20, "max_speed"),
    Param("MPC_ACC_HOR", "m/s^2", 2, 15, "accel"),
    Param("MPC_Z_V_AUTO_UP", "m/s", 0.5, 8, "climb_rate"),
    Param("MPC_Z_V_AUTO_DN", "m/s", 0.5, 4, "descent_rate"),
    Param("MPC_ACC_UP_MAX", "m/s^2", 2, 15, "accel_z"),
    Param("NAV_ACC_RAD", "m", 0.05, 200, "acceptance_radius"),
    Param("MPC_LAND_SPEED", "m/s", 0.6, 5, "land_speed"),
    Param("MPC_LAND_ALT2", "m", 0, 122, "land_alt_low"),
    Param("RTL_RETURN_ALT", "m", 0, 150, "rtl_alt"),
    Param("MIS_TAKEOFF_ALT", "m", 0, 80, "takeoff_alt"),
    Param("GF_ACTION", "", 0, 5, default=2, param_type=_INT32),
    Param("GF_MAX_HOR_DIST", "m", 0, 10000),
    Param("GF_MAX_VER_DIST", "m", 0, 1000),
    Param("TRIG_MODE", "", 0, 4, param_type=_INT32),
    Param("TRIG_DISTANCE", "m", 0, 10000, default=25),
    Param("BAT1_CAPACITY", "mAh", -1, 100000, "battery_mah"),
    Param("BAT1_N_CELLS", "", 1, 16, "cells", param_type=_INT32),
    Param("BAT_LOW_THR", "", 0.12, 0.5, default=0.15),
    Param("BAT_CRIT_THR", "", 0.05, 0.5, default=0.07),
)

FIRMWARES: dict[str, Firmware] = {
    "ardupilot": Firmware(
        name="ardupilot",
        label="ArduPilot",
        mav_autopilot=cmd.AUTOPILOT_ARDUPILOTMEGA,
        # libraries/AP_Mission/AP_Mission.cpp: write_home_to_storage() keeps home as command 0.
        home_is_item_0=True,
        modes={
            "STABILIZE": 0,
            "AUTO": 3,
            "GUIDED": 4,
            "LOITER": 5,
            "RTL": 6,
            "LAND": 9,
            "BRAKE": 17,
        },
        # ArduCopter/GCS_MAVLink_Copter.cpp base_mode(): STABILIZE | MANUAL_INPUT | CUSTOM_MODE
        # always, GUIDED while the position controller runs, never AUTO_ENABLED.
        base_flags=cmd.MODE_FLAG_STABILIZE_ENABLED
        | cmd.MODE_FLAG_MANUAL_INPUT_ENABLED
        | cmd.MODE_FLAG_CUSTOM_MODE_ENABLED,
        mode_flags={
            "AUTO": _GUIDED,
            "GUIDED": _GUIDED,
            "LOITER": _GUIDED,
            "RTL": _GUIDED,
            "LAND": _GUIDED,
            "BRAKE": _GUIDED,
        },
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
        position_commands=_AP_POSITION_COMMANDS,
        position_frames=_AP_POSITION_FRAMES,
        positionless_commands=None,
        positionless_frames=None,
        # AP_Mission::sanity_check_params: NaN only in p4 of these (VTOL_LAND also p3).
        nan_params={
            cmd.NAV_WAYPOINT: frozenset({4}),
            cmd.NAV_LAND: frozenset({4}),
            cmd.NAV_TAKEOFF: frozenset({4}),
            cmd.NAV_VTOL_TAKEOFF: frozenset({4}),
            cmd.NAV_VTOL_LAND: frozenset({3, 4}),
        },
        # libraries/GCS_MAVLink/MissionItemProtocol.cpp (and .h: upload_timeout_ms 8000);
        # MissionItemProtocol_Waypoints.cpp: append_item()'s DO_JUMP check, complete()'s text.
        protocol=MissionProtocol(
            request="MISSION_REQUEST",
            rerequest_s=1.0,
            give_up_s=8.0,
            out_of_sequence=cmd.MISSION_RESULT_INVALID_SEQUENCE,
            foreign_item=cmd.MISSION_RESULT_DENIED,
            busy_count=cmd.MISSION_RESULT_DENIED,
            busy_download=cmd.MISSION_RESULT_DENIED,
            jump_target_checked=True,
            min_fence_vertices=0,
            done_text="Flight plan received",
        ),
        params=_AP_PARAMS,
        int_params_bytewise=False,  # GCS_Param.cpp: vp->cast_to_float(var_type)
        takeoff_amsl=False,
        version=_version(4, 5, 7),
        # AP_Camera sends CAMERA_FEEDBACK per picture; AP_Relay and SRV_Channels report in
        # RELAY_STATUS and SERVO_OUTPUT_RAW; a script message reaches only the Lua script.
        beacon_message={
            **dict.fromkeys(_CAMERA, "CAMERA_FEEDBACK"),
            cmd.DO_SET_RELAY: "RELAY_STATUS",
            cmd.DO_REPEAT_RELAY: "RELAY_STATUS",
            cmd.DO_SET_SERVO: "SERVO_OUTPUT_RAW",
            cmd.DO_REPEAT_SERVO: "SERVO_OUTPUT_RAW",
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
        },  # no BRAKE: MAVSDK's hold and pause_mission ask PX4 for AUTO.LOITER
        # src/modules/mavlink/mavlink_messages.cpp get_mavlink_navigation_mode(): CUSTOM_MODE
        # always; AUTO | GUIDED | STABILIZE in every AUTO_* state; MANUAL_INPUT | STABILIZE in
        # STABILIZED.
        base_flags=cmd.MODE_FLAG_CUSTOM_MODE_ENABLED,
        mode_flags={
            "STABILIZE": cmd.MODE_FLAG_MANUAL_INPUT_ENABLED | cmd.MODE_FLAG_STABILIZE_ENABLED,
            **dict.fromkeys(("AUTO", "GUIDED", "LOITER", "RTL", "LAND"), _PX4_AUTO),
        },
        # NuttX boards: 2000 mission items; src/lib/dataman/dataman.h DM_KEY_FENCE_POINTS_MAX 64
        # and DM_KEY_SAFE_POINTS_MAX 32, less the first of each that mavlink_mission.h's
        # MAX_COUNT keeps for the stats.
        mission_capacity=2000,
        fence_capacity=63,
        fence_storage=FenceCapacity(63),  # one dataman fence point a vertex
        rally_capacity=31,
        refused=cmd.USER_COMMANDS | _ARDUPILOT_ONLY,
        position_commands=_PX4_POSITION_COMMANDS,
        position_frames=frozenset(
            {
                cmd.FRAME_GLOBAL,
                cmd.FRAME_GLOBAL_RELATIVE_ALT,
                cmd.FRAME_GLOBAL_INT,
                cmd.FRAME_GLOBAL_RELATIVE_ALT_INT,
            }
        ),
        positionless_commands=_PX4_POSITIONLESS_COMMANDS,
        positionless_frames=frozenset({cmd.FRAME_MISSION}),
        nan_params=None,
        # src/modules/mavlink/mavlink_mission.cpp (and .h: MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
        # 500 ms, MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT 5 s): requests in int mode, ignores an
        # out-of-sequence item, answers a second uploader's MISSION_COUNT with MAV_MISSION_ERROR,
        # rejects a foreign item and a download during an upload with a STATUSTEXT only, and
        # refuses a fence polygon vertex whose vertex count is below 3.
        protocol=MissionProtocol(
            request="MISSION_REQUEST_INT",
            rerequest_s=0.5,
            give_up_s=5.0,
            out_of_sequence=None,
            foreign_item=None,
            busy_count=cmd.MISSION_RESULT_ERROR,
            busy_download=None,
            jump_target_checked=False,
            min_fence_vertices=3,
            done_text=None,
        ),
        params=_PX4_PARAMS,
        # src/modules/mavlink/mavlink_parameters.cpp: an INT32 travels as its four bytes.
        int_params_bytewise=True,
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

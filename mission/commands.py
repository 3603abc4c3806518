"""The MAVLink numbers the project uses: mission commands, frames, mission types, mode flags.

Why plain numbers and not pymavlink's dialect: building, reading and checking a mission needs no
MAVLink encoder, so these stay importable without it (values from MAVLink's common.xml, and
ardupilotmega.xml for DO_SEND_SCRIPT_MESSAGE; tests/test_vehicle_firmware.py checks each one
against pymavlink). The one definition of "is this a NAV command" lives here too.
"""

from __future__ import annotations

# --- MAV_CMD -----------------------------------------------------------------------------------
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_LOITER_TURNS = 18
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
NAV_CONTINUE_AND_CHANGE_ALT = 30
NAV_LOITER_TO_ALT = 31
NAV_ROI = 80
NAV_SPLINE_WAYPOINT = 82
NAV_VTOL_TAKEOFF = 84
NAV_VTOL_LAND = 85
NAV_GUIDED_ENABLE = 92
NAV_DELAY = 93
NAV_PAYLOAD_PLACE = 94
NAV_LAST = (
    95  # MAVLink: "NOP - This command is only used to mark the upper limit of the NAV commands"
)
DO_SET_MODE = 176
DO_JUMP = 177
DO_CHANGE_SPEED = 178
DO_SET_HOME = 179
DO_SET_RELAY = 181
DO_REPEAT_RELAY = 182
DO_SET_SERVO = 183
DO_REPEAT_SERVO = 184
DO_LAND_START = 189
DO_GO_AROUND = 191
DO_PAUSE_CONTINUE = 193  # p1 0: pause the mission, 1: continue it
DO_SET_ROI_LOCATION = 195
DO_SET_ROI = 201
DO_DIGICAM_CONTROL = 203
DO_SET_CAM_TRIGG_DIST = 206
DO_SEND_SCRIPT_MESSAGE = 217  # ardupilotmega.xml: a Lua script's mission_receive()
IMAGE_START_CAPTURE = 2000
IMAGE_STOP_CAPTURE = 2001
NAV_FENCE_RETURN_POINT = 5000
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001  # p1: the polygon's vertex count
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
NAV_FENCE_CIRCLE_EXCLUSION = 5004  # fence items are 5000 .. 5004
NAV_RALLY_POINT = 5100
CONDITION_GATE = 4501
USER_1 = 31010
USER_5 = 31014

FENCE_COMMANDS = frozenset(range(NAV_FENCE_RETURN_POINT, NAV_FENCE_CIRCLE_EXCLUSION + 1))
USER_COMMANDS = frozenset(range(USER_1, USER_5 + 1))

# --- MAV_MISSION_RESULT (MISSION_ACK.type) ----------------------------------------------------
MISSION_RESULT_ACCEPTED = 0
MISSION_RESULT_ERROR = 1
MISSION_RESULT_UNSUPPORTED_FRAME = 2
MISSION_RESULT_UNSUPPORTED = 3
MISSION_RESULT_NO_SPACE = 4
MISSION_RESULT_INVALID_PARAM1 = 6  # .. INVALID_PARAM7 = 12: the param's number added to 5
MISSION_RESULT_INVALID_PARAM5_X = 10
MISSION_RESULT_INVALID_PARAM6_Y = 11
MISSION_RESULT_INVALID_PARAM7 = 12
MISSION_RESULT_INVALID_SEQUENCE = 13
MISSION_RESULT_DENIED = 14
MISSION_RESULT_OPERATION_CANCELLED = 15

# --- MAV_PARAM_TYPE (PARAM_VALUE.param_type) ---------------------------------------------------
PARAM_TYPE_INT8 = 2
PARAM_TYPE_INT16 = 4
PARAM_TYPE_INT32 = 6
PARAM_TYPE_REAL32 = 9

# --- MAV_FRAME ---------------------------------------------------------------------------------
FRAME_GLOBAL = 0  # AMSL, used by home on line 0 of .waypoints
FRAME_LOCAL_NED = 1
FRAME_MISSION = 2  # DO items (PX4 rejects them in any other frame)
FRAME_GLOBAL_RELATIVE_ALT = 3  # position items
FRAME_LOCAL_ENU = 4
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
TERRAIN_FRAMES = frozenset({FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT})
# Frames whose x / y are latitude / longitude (plain or 1e7 integers on the wire).
GLOBAL_FRAMES = frozenset(
    AMSL_FRAMES | TERRAIN_FRAMES | {FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT}
)
LOCAL_FRAMES = frozenset({FRAME_LOCAL_NED, FRAME_LOCAL_ENU})

# --- MAV_MISSION_TYPE, MAV_AUTOPILOT, MAV_TYPE -------------------------------------------------
MISSION = 0
FENCE = 1
RALLY = 2
AUTOPILOT_ARDUPILOTMEGA = 3
AUTOPILOT_PX4 = 12
TYPE_QUADROTOR = 2

# --- MAV_MODE_FLAG (HEARTBEAT.base_mode) -------------------------------------------------------
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MODE_FLAG_AUTO_ENABLED = 4
MODE_FLAG_GUIDED_ENABLED = 8
MODE_FLAG_STABILIZE_ENABLED = 16
MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MODE_FLAG_SAFETY_ARMED = 128


def is_nav(command: int) -> bool:
    """Whether a command is a NAV command: MAVLink numbers them below MAV_CMD_NAV_LAST (95)."""
    return command < NAV_LAST


def command_name(command: int) -> str:
    """MAV_CMD name without its prefix, for events and warnings (the number if unknown)."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink  # only for a name

    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"

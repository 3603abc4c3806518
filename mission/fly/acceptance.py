"""Whether the autopilot stores an uploaded item: the checks the real firmware makes, per flavour.

Why apart from the protocol: the transfer (who, when, in which order) is the same for every
item; what is refused, and with which MAV_MISSION_RESULT, is the firmware's (the facts are in
mission.firmware, taken from AP_Mission.cpp and PX4's mavlink_mission.cpp):
- ArduPilot: NaN / infinity in p1..p4 first (sanity_check_params), then the command (any MAVLink
  command but the refused ones), then for a command stored with a position its latitude,
  longitude, altitude and frame; a DO_JUMP to item 0 or past the end is MAV_MISSION_ERROR.
- PX4: the frame decides -- a global frame takes only the commands with a position, frame 2
  (MISSION) only those without (RTL in frame 3 is MAV_MISSION_UNSUPPORTED), any other frame is
  MAV_MISSION_UNSUPPORTED_FRAME; no NaN check; a fence polygon vertex needs a vertex count >= 3.
"""

from __future__ import annotations

import math

from mission import commands as cmd
from mission.firmware import LOCATION_ALT_MAX_M, Firmware
from mission.fly.protocol import WireItem
from mission.mavlink_env import mavutil

KNOWN_COMMANDS = frozenset(mavutil().mavlink.enums["MAV_CMD"]) | {cmd.DO_SEND_SCRIPT_MESSAGE}


def check_item(fw: Firmware, mission_type: int, item: WireItem, count: int) -> int:
    """MAV_MISSION_RESULT for one item of an upload of `count` items."""
    c = item.command
    if mission_type == cmd.FENCE:
        if c not in cmd.FENCE_COMMANDS:
            return cmd.MISSION_RESULT_UNSUPPORTED
        vertex = c in (
            cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        )
        if vertex and not item.param1 + 0.5 >= fw.protocol.min_fence_vertices:
            return cmd.MISSION_RESULT_ERROR
        return _position(item)
    if mission_type == cmd.RALLY:
        return cmd.MISSION_RESULT_UNSUPPORTED if c != cmd.NAV_RALLY_POINT else _position(item)
    if c in fw.refused:
        return cmd.MISSION_RESULT_UNSUPPORTED
    if fw.positionless_commands is None:  # ArduPilot: the command decides what is checked
        verdict = _ardupilot(fw, item)
    else:  # PX4: the frame decides which commands it may carry
        verdict = _px4(fw, item)
    if verdict != cmd.MISSION_RESULT_ACCEPTED:
        return verdict
    if c == cmd.DO_JUMP and fw.protocol.jump_target_checked:
        target = item.param1
        if not (math.isfinite(target) and 0 < int(target) < count):
            return cmd.MISSION_RESULT_ERROR
    return cmd.MISSION_RESULT_ACCEPTED


def _ardupilot(fw: Firmware, item: WireItem) -> int:
    bad = fw.bad_nan_param(item.command, (item.param1, item.param2, item.param3, item.param4))
    if bad is not None:
        return cmd.MISSION_RESULT_INVALID_PARAM1 + bad - 1
    if item.command not in KNOWN_COMMANDS:
        return cmd.MISSION_RESULT_UNSUPPORTED
    if item.command not in fw.position_commands:
        return cmd.MISSION_RESULT_ACCEPTED
    verdict = _position(item, degrees=True)
    if verdict == cmd.MISSION_RESULT_ACCEPTED and item.frame not in fw.position_frames:
        return cmd.MISSION_RESULT_UNSUPPORTED_FRAME
    return verdict


def _px4(fw: Firmware, item: WireItem) -> int:
    assert fw.positionless_commands is not None and fw.positionless_frames is not None
    if item.frame in fw.position_frames:
        if item.command not in fw.position_commands:
            return cmd.MISSION_RESULT_UNSUPPORTED
        return _position(item)
    if item.frame in fw.positionless_frames:
        if item.command not in fw.positionless_commands:
            return cmd.MISSION_RESULT_UNSUPPORTED
        return cmd.MISSION_RESULT_ACCEPTED
    return cmd.MISSION_RESULT_UNSUPPORTED_FRAME


def _position(item: WireItem, degrees: bool = False) -> int:
    """Latitude, longitude and altitude of an item with a position (AP_Mission's check_lat /
    check_lng on x / y as degrees * 1e7 whatever the frame -- `degrees` -- and its altitude
    limit, which the model applies on either firmware)."""
    if degrees or item.frame in cmd.GLOBAL_FRAMES:
        if not -90.0 <= item.x / 1e7 <= 90.0:
            return cmd.MISSION_RESULT_INVALID_PARAM5_X
        if not -180.0 <= item.y / 1e7 <= 180.0:
            return cmd.MISSION_RESULT_INVALID_PARAM6_Y
    if not abs(item.z) < LOCATION_ALT_MAX_M:  # NaN too
        return cmd.MISSION_RESULT_INVALID_PARAM7
    return cmd.MISSION_RESULT_ACCEPTED

"""Missions in local metres for the vehicle and replay tests (home at the frame's origin)."""

from __future__ import annotations

import numpy as np
from pyproj import Geod

from geo.frame import LocalFrame
from mission import commands as cmd
from mission.commands import FRAME_GLOBAL_RELATIVE_ALT, FRAME_MISSION
from mission.model import Mission, MissionItem

HOME = (36.0, 120.12, 50.0)
FRAME = LocalFrame(HOME[0], HOME[1])
GEOD = Geod(ellps="WGS84")
TAKEOFF, WAYPOINT, LOITER_TIME, RTL, LAND = (
    cmd.NAV_TAKEOFF,
    cmd.NAV_WAYPOINT,
    cmd.NAV_LOITER_TIME,
    cmd.NAV_RETURN_TO_LAUNCH,
    cmd.NAV_LAND,
)
JUMP, SPEED, TRIGG_DIST, DIGICAM, RELAY, REPEAT_RELAY, SERVO, SCRIPT, IMAGE = (
    cmd.DO_JUMP,
    cmd.DO_CHANGE_SPEED,
    cmd.DO_SET_CAM_TRIGG_DIST,
    cmd.DO_DIGICAM_CONTROL,
    cmd.DO_SET_RELAY,
    cmd.DO_REPEAT_RELAY,
    cmd.DO_SET_SERVO,
    cmd.DO_SEND_SCRIPT_MESSAGE,
    cmd.IMAGE_START_CAPTURE,
)


def nav(
    command: int,
    x: float = 0.0,
    y: float = 0.0,
    alt: float = 10.0,
    p1: float = 0.0,
    p2: float = 0.0,
    here: bool = False,
) -> MissionItem:
    lat = lon = 0.0
    if not here:
        lo, la = FRAME.to_wgs84(x, y)
        lat, lon = float(la), float(lo)
    return MissionItem(command, FRAME_GLOBAL_RELATIVE_ALT, (p1, p2, 0.0, 0.0, lat, lon, alt))


def do(command: int, *params: float) -> MissionItem:
    p = list(params) + [0.0] * (7 - len(params))
    return MissionItem(command, FRAME_MISSION, tuple(float(v) for v in p))


def mission(*items: MissionItem, firmware: str = "ardupilot", speed: float = 5.0) -> Mission:
    return Mission(tuple(items), HOME, firmware=firmware, cruise_speed=speed, source="test")


def local(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    x, y = FRAME.to_local(np.asarray(lon), np.asarray(lat))
    return np.column_stack([x, y])


def geodesic_length(lat: np.ndarray, lon: np.ndarray) -> float:
    """Path length over the ellipsoid: an independent check of distances computed in a local frame."""
    if len(lat) < 2:
        return 0.0
    _, _, d = GEOD.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    return float(np.sum(d))

"""How long a mission should take to fly, from its items, with the planner's own time model.

`upload --wait` gives a flight this estimate plus a margin before it calls it stuck, instead of
one fixed timeout that any real sortie outlasts. The model is the one `plan` splits sorties
with (mission.build.sorties): trapezoidal legs between stops (ends, turns sharper than 30
degrees, holds), hold times, the takeoff climb and, for an RTL or LAND ending, the descent.
It reads only what the file says: cruiseSpeed, slowed by any DO_CHANGE_SPEED (the slowest one
is taken for the whole flight, so the estimate errs long), positions in global frames.
"""

from __future__ import annotations

import math

import numpy as np

from geo.frame import LocalFrame
from mission.build.sorties import Limits, path_time, vertical_time
from mission.commands import (
    AMSL_FRAMES,
    DO_CHANGE_SPEED,
    GLOBAL_FRAMES,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    is_nav,
)
from mission.model import Mission

ACCELERATION = Limits.acceleration  # the planner's default, m/s^2
HOLD_COMMANDS = (NAV_WAYPOINT, NAV_LOITER_TIME)  # param1: seconds held at the point


def _finite(value: float, default: float = 0.0) -> float:
    return value if math.isfinite(value) else default


def estimate_s(mission: Mission, acceleration: float = ACCELERATION) -> float:
    """Seconds from takeoff to the end of the mission (touchdown for an RTL / LAND ending)."""
    home_lat, home_lon, home_amsl = mission.home
    speed = mission.cruise_speed
    lat, lon, holds = [home_lat], [home_lon], [0.0]
    top, lands = 0.0, False
    for it in mission.items:
        if it.command == DO_CHANGE_SPEED and _finite(it.params[1]) > 0:
            speed = min(speed, it.params[1])
        if not is_nav(it.command):
            continue
        if it.command == NAV_RETURN_TO_LAUNCH:
            lat.append(home_lat)
            lon.append(home_lon)
            holds.append(0.0)
        elif it.frame in GLOBAL_FRAMES and (it.lat, it.lon) != (0.0, 0.0):
            lat.append(it.lat)
            lon.append(it.lon)
            holds.append(max(_finite(it.params[0]), 0.0) if it.command in HOLD_COMMANDS else 0.0)
            top = max(top, it.alt - home_amsl if it.frame in AMSL_FRAMES else it.alt)
        if it.command in (NAV_RETURN_TO_LAUNCH, NAV_LAND):
            lands = True
            break  # nothing after a landing flies
    x, y = LocalFrame(home_lat, home_lon).to_local(np.array(lon), np.array(lat))
    horizontal = path_time(np.column_stack([x, y]), np.array(holds), speed, acceleration)
    return horizontal + vertical_time(top, lands)

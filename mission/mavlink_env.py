"""The one place that imports pymavlink's mavutil, in MAVLink 2 mode.

MAVSDK speaks MAVLink 2 only, and mavutil picks its wire protocol from the MAVLINK20
environment variable when its dialect is loaded; a mavutil imported elsewhere first would
frame MAVLink 1 and MAVSDK would ignore every message.
"""

from __future__ import annotations

import os
from types import ModuleType


def mavutil() -> ModuleType:
    """pymavlink.mavutil with the MAVLink 2 ardupilotmega dialect loaded."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as module

    if module.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # imported before the variable was set
        module.set_dialect(module.current_dialect)
    return module

"""MAVSDK's own .plan importer, online or offline: the check that a .plan is what MAVSDK accepts.

MAVSDK only lends its importer to a MissionRaw plugin, which needs a System. Offline, a `raw://`
connection fed one HEARTBEAT from component 1 makes a System appear without any network or
vehicle; the autopilot type in that heartbeat matters, since MAVSDK inserts
plannedHomePosition in front of the items for a firmware that stores home there (mission.firmware).

    with offline_mission_raw("px4") as mission_raw:
        data = import_plan(mission_raw, "area.plan")   # MissionImportData

The upload code passes its real MissionRaw to import_plan_text() instead.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from geo.errors import InputError, read_text
from mission.firmware import FIRMWARES

_DISCOVERY_TIMEOUT_S = 5.0


@contextmanager
def offline_mission_raw(firmware: str = "ardupilot") -> Iterator[Any]:
    """A MissionRaw bound to a fake autopilot of that firmware; no network, no vehicle."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import common as mavlink

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection("raw://")
        sdk.subscribe_raw_bytes_to_be_sent(lambda _data: None)  # nowhere to send: drop quietly
        encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        heartbeat = encoder.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR,
            FIRMWARES[firmware].mav_autopilot,
            0,
            0,
            mavlink.MAV_STATE_STANDBY,
        )
        sdk.pass_received_raw_bytes(bytes(heartbeat.pack(encoder)))
        system = sdk.first_autopilot(_DISCOVERY_TIMEOUT_S)
        if system is None:
            raise RuntimeError("MAVSDK did not discover the fake autopilot on raw://")
        yield MissionRaw(system)
    finally:
        sdk.destroy()


def import_plan(mission_raw: Any, path: str | Path) -> Any:
    """MAVSDK's MissionImportData for a .plan file; InputError (one line) if MAVSDK refuses it."""
    return import_plan_text(mission_raw, read_text(Path(path), "a .plan"), str(path))


def import_plan_text(mission_raw: Any, text: str, source: str) -> Any:
    """MAVSDK's MissionImportData for .plan text; InputError naming `source` if MAVSDK refuses it."""
    from mavsdk.plugins.mission_raw.mission_raw import MissionRawError

    try:
        return mission_raw.import_qgroundcontrol_mission_from_string(text)
    except MissionRawError as exc:
        raise InputError(f"{source}: MAVSDK refuses this .plan: {exc.result.name}") from None

"""The firmware facts and MAVLink numbers every module asks, and the one telemetry encoder."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission import commands as cmd
from mission.build.sorties import DEFAULT_MAX_ITEMS
from mission.firmware import BEACON_MESSAGES, FIRMWARES, firmware
from mission.fly.sim import fly
from mission.logs.tlog import write_flight_tlog
from mission.mavlink_env import mavutil
from tests.vehicle_util import TAKEOFF, WAYPOINT, mission, nav

_PREFIXES = {
    "FRAME_": "MAV_FRAME_",
    "MODE_FLAG_": "MAV_MODE_FLAG_",
    "AUTOPILOT_": "MAV_AUTOPILOT_",
    "TYPE_": "MAV_TYPE_",
    "MISSION_RESULT_": "MAV_MISSION_",
    "PARAM_TYPE_": "MAV_PARAM_TYPE_",
}


def test_every_mavlink_number_is_pymavlinks() -> None:
    names = [n for n in vars(cmd) if n.isupper() and isinstance(getattr(cmd, n), int)]
    assert len(names) > 40
    for name in names:
        prefix = next((p for p in _PREFIXES if name.startswith(p)), None)
        if name in ("MISSION", "FENCE", "RALLY"):
            theirs = getattr(mavlink, f"MAV_MISSION_TYPE_{name}")
        elif prefix is not None:
            theirs = getattr(mavlink, _PREFIXES[prefix] + name.removeprefix(prefix))
        else:
            theirs = getattr(mavlink, f"MAV_CMD_{name}")
        assert getattr(cmd, name) == theirs, name


def test_nav_commands_are_those_below_nav_last() -> None:
    assert all(cmd.is_nav(c) for c in (cmd.NAV_WAYPOINT, cmd.NAV_TAKEOFF, cmd.NAV_DELAY))
    assert not any(cmd.is_nav(c) for c in (cmd.DO_JUMP, cmd.NAV_LAST, cmd.IMAGE_START_CAPTURE))
    assert cmd.command_name(cmd.DO_SET_CAM_TRIGG_DIST) == "DO_SET_CAM_TRIGG_DIST"
    assert cmd.command_name(54321) == "command 54321"


@pytest.mark.parametrize("name, first", [("ardupilot", 1), ("px4", 0)])
def test_home_is_stored_in_front_of_the_items_on_ardupilot_only(name: str, first: int) -> None:
    fw = firmware(name)
    m = mission(nav(TAKEOFF), nav(WAYPOINT, 30.0, 40.0), firmware=name)
    stored = fw.stored_items(m)
    assert fw.first_seq == first and fw.uploaded_count(len(m.items)) == len(stored) == 2 + first
    assert stored[first:] == list(m.items)
    if first:
        assert (stored[0].lat, stored[0].lon, stored[0].alt) == m.home
        assert stored[0].frame == cmd.FRAME_GLOBAL
    assert fw.reported_seqs(m.items) == [first, first + 1]


def test_sortie_size_defaults_to_the_mission_capacity() -> None:
    assert DEFAULT_MAX_ITEMS == {"ardupilot": 650, "px4": 2000}
    assert FIRMWARES["ardupilot"].capacity == {cmd.MISSION: 650, cmd.FENCE: 70, cmd.RALLY: 46}
    with pytest.raises(ValueError, match="firmware must be one of ardupilot, px4, not 'inav'"):
        firmware("inav")


def test_nan_only_where_ardupilot_sanity_check_params_allows_it() -> None:
    ap, px4 = FIRMWARES["ardupilot"], FIRMWARES["px4"]
    nan = math.nan
    assert ap.bad_nan_param(cmd.NAV_WAYPOINT, (0, 0, 0, nan)) is None
    assert ap.bad_nan_param(cmd.NAV_LOITER_TIME, (0, 0, 0, nan)) == 4
    assert ap.bad_nan_param(cmd.NAV_VTOL_LAND, (0, 0, nan, nan)) is None
    assert ap.bad_nan_param(cmd.NAV_WAYPOINT, (nan, 0, 0, 0)) == 1
    assert ap.bad_nan_param(cmd.DO_CHANGE_SPEED, (1, math.inf, 0, 0)) == 2
    # mavlink_mission.cpp parse_mavlink_mission_item() checks no NaN
    assert px4.bad_nan_param(cmd.NAV_LOITER_TIME, (0, 0, 0, nan)) is None
    assert px4.bad_nan_param(cmd.DO_DIGICAM_CONTROL, (nan, 0, 0, nan)) is None


def test_px4_refuses_ardupilot_only_commands_and_positionless_items_outside_frame_2() -> None:
    ap, px4 = FIRMWARES["ardupilot"], FIRMWARES["px4"]
    assert cmd.DO_SET_RELAY in px4.refused and cmd.DO_SET_RELAY not in ap.refused
    assert cmd.USER_1 in px4.refused and cmd.USER_1 in ap.refused
    assert cmd.DO_DIGICAM_CONTROL not in px4.position_commands
    assert cmd.DO_DIGICAM_CONTROL in px4.positionless_commands
    assert cmd.FRAME_GLOBAL_RELATIVE_ALT in px4.position_frames
    assert px4.positionless_frames == {cmd.FRAME_MISSION}
    assert ap.positionless_frames is None  # ArduPilot checks the frame of positions only
    assert cmd.NAV_WAYPOINT in ap.position_commands
    assert cmd.FRAME_LOCAL_NED not in ap.position_frames
    assert BEACON_MESSAGES == {
        "CAMERA_FEEDBACK",
        "CAMERA_TRIGGER",
        "RELAY_STATUS",
        "SERVO_OUTPUT_RAW",
    }


@pytest.mark.parametrize("name", ["ardupilot", "px4"])
def test_a_simulated_log_heartbeats_as_the_firmware_does(name: str, tmp_path: Path) -> None:
    """ArduPilot never sets AUTO_ENABLED (GCS_MAVLINK_Copter::base_mode); PX4 does in AUTO."""
    m = mission(nav(TAKEOFF), nav(WAYPOINT, 0.0, 60.0), nav(cmd.NAV_LAND), firmware=name)
    path = tmp_path / "f.tlog"
    write_flight_tlog(fly(m), path)
    conn = mavutil().mavlink_connection(str(path))
    auto = FIRMWARES[name].modes["AUTO"]
    beats, currents = [], []
    while (msg := conn.recv_match(type=["HEARTBEAT", "MISSION_CURRENT"])) is not None:
        (beats if msg.get_type() == "HEARTBEAT" else currents).append(msg)
    flying = [
        b for b in beats if b.custom_mode == auto and b.base_mode & cmd.MODE_FLAG_SAFETY_ARMED
    ]
    assert flying and all(b.base_mode & cmd.MODE_FLAG_GUIDED_ENABLED for b in flying)
    assert all(bool(b.base_mode & cmd.MODE_FLAG_AUTO_ENABLED) == (name == "px4") for b in flying)
    assert {c.total for c in currents} == {len(m.items)}  # home is not counted
    assert {c.mission_mode for c in currents} <= {0, 1} and 1 in {c.mission_mode for c in currents}

"""The commands ground stations send and the telemetry they read: BRAKE, pause / continue, change
speed, legacy SET_MODE, set-current with a STATUSTEXT, SYS_STATUS bits, VFR_HUD, battery drain,
EXTENDED_SYS_STATE through takeoff and landing, attitude from acceleration, STATUSTEXT chunks."""

from __future__ import annotations

import math

import pytest

from tests.link_util import HOME, Ground, autopilot, command, fly_for, mavlink

ARM, MODE, START = (
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
    mavlink.MAV_CMD_DO_SET_MODE,
    mavlink.MAV_CMD_MISSION_START,
)


def _mission(ap, conn, n_waypoints: int = 3) -> None:
    """Home (ArduPilot item 0), takeoff, waypoints 200 m apart going north, land."""
    gcs = Ground()
    items = [
        gcs.item(0, frame=0, lat=HOME[0], lon=HOME[1]),
        gcs.item(1, 22, lat=HOME[0], lon=HOME[1]),
    ]
    items += [
        gcs.item(2 + k, lat=HOME[0] + 0.0018 * (k + 1), lon=HOME[1]) for k in range(n_waypoints)
    ]
    items.append(gcs.item(len(items), 21, lat=0.0, lon=0.0, alt=0.0))
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, len(items), 0)))
    for it in items:
        ap._dispatch(it)
    assert [a.type for a in conn.take("MISSION_ACK")] == [0]


def _flying(ap, conn) -> None:
    _mission(ap, conn)
    assert command(ap, conn, ARM, 1) == 0 and command(ap, conn, START) == 0
    fly_for(ap, 25.0)
    assert ap.vehicle.mode == "AUTO" and not ap.vehicle.landed


def test_brake_stops_the_mission_and_auto_resumes_it():
    ap, conn = autopilot("ardupilot", home=HOME)
    _flying(ap, conn)
    assert command(ap, conn, MODE, 1, 17) == 0  # ArduCopter BRAKE
    assert ap.stream("HEARTBEAT").custom_mode == 17
    fly_for(ap, 10.0)
    assert ap.vehicle.state.ground_speed < 0.3
    seq = ap.vehicle.current_seq
    assert command(ap, conn, MODE, 1, 3) == 0
    fly_for(ap, 5.0)
    assert ap.vehicle.current_seq == seq and ap.vehicle.state.ground_speed > 1.0


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_pause_and_continue(flavour):
    ap, conn = autopilot(flavour, home=HOME)
    _flying(ap, conn)
    assert command(ap, conn, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 0) == 0
    fly_for(ap, 10.0)
    assert ap.vehicle.state.ground_speed < 0.3 and ap.vehicle.mission_state == 4  # PAUSED
    assert command(ap, conn, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 1) == 0
    fly_for(ap, 5.0)
    assert ap.vehicle.mission_state == 3 and ap.vehicle.state.ground_speed > 1.0
    assert (
        command(ap, conn, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, math.nan) == mavlink.MAV_RESULT_DENIED
    )


def test_change_speed_as_a_command():
    ap, conn = autopilot("ardupilot", home=HOME)
    _flying(ap, conn)
    assert command(ap, conn, mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, 9.0, -1, 0) == 0
    fly_for(ap, 10.0)
    assert ap.vehicle.state.ground_speed > 7.0
    assert (
        command(ap, conn, mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, math.nan) == mavlink.MAV_RESULT_FAILED
    )


def test_legacy_set_mode_is_acknowledged():
    ap, conn = autopilot("ardupilot", home=HOME)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.set_mode_encode(1, 1, 5)))  # LOITER
    (ack,) = conn.take("COMMAND_ACK")
    assert (ack.command, ack.result) == (mavlink.MAVLINK_MSG_ID_SET_MODE, 0)
    assert ap.vehicle.mode == "LOITER"
    ap._dispatch(gcs(gcs.mav.set_mode_encode(1, 1, 99)))
    assert conn.take("COMMAND_ACK")[0].result == mavlink.MAV_RESULT_DENIED


def test_a_failed_set_current_says_why():
    ap, conn = autopilot("px4", home=HOME)
    _mission(ap, conn)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.mission_set_current_encode(1, 1, 999)))
    (text,) = conn.take("STATUSTEXT")
    assert "999" in text.text and "not in list" in text.text
    assert conn.take("MISSION_CURRENT")


def test_sys_status_health_is_within_present_with_prearm():
    ap, conn = autopilot("ardupilot")
    before = ap.stream("SYS_STATUS")
    prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert before.onboard_control_sensors_present & prearm
    assert not before.onboard_control_sensors_health & prearm  # no position yet
    ap, conn = autopilot("ardupilot", home=HOME)
    s = ap.stream("SYS_STATUS")
    assert s.onboard_control_sensors_health & ~s.onboard_control_sensors_present == 0
    assert s.onboard_control_sensors_health & prearm


def test_takeoff_flight_and_landing_states_battery_and_attitude():
    ap, conn = autopilot("ardupilot", home=HOME)
    _mission(ap, conn, n_waypoints=1)
    assert command(ap, conn, ARM, 1) == 0 and command(ap, conn, START) == 0
    states, pitches, hud, battery = set(), [], [], []
    for _ in range(400):
        fly_for(ap, 0.5)
        states.add(ap.stream("EXTENDED_SYS_STATE").landed_state)
        pitches.append(ap.stream("ATTITUDE").pitch)
        hud.append(ap.stream("VFR_HUD").groundspeed)
        battery.append(ap.stream("BATTERY_STATUS").battery_remaining)
        if ap.vehicle.landed and len(states) > 2:
            break
    L = mavlink
    assert {
        L.MAV_LANDED_STATE_TAKEOFF,
        L.MAV_LANDED_STATE_IN_AIR,
        L.MAV_LANDED_STATE_LANDING,
        L.MAV_LANDED_STATE_ON_GROUND,
    } <= states
    assert min(pitches) < -0.05 and max(pitches) > 0.05  # nose down to speed up, up to brake
    assert max(hud) > 4.0
    assert battery[0] > battery[-1] and all(a >= b for a, b in zip(battery, battery[1:]))


def test_a_long_statustext_is_sent_in_chunks():
    ap, conn = autopilot("ardupilot", home=HOME)
    text = "x" * 60 + "END"
    ap.say(mavlink.MAV_SEVERITY_INFO, text)
    chunks = conn.take("STATUSTEXT")
    assert len(chunks) == 2 and len({c.id for c in chunks}) == 1 and chunks[0].id != 0
    assert [c.chunk_seq for c in chunks] == [0, 1]
    assert "".join(c.text for c in chunks) == text

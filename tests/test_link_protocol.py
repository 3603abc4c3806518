"""The vehicle side of the MAVLink mission and command protocols, in process (no sockets).

A loopback stands in for the UDP link: the test plays the ground station with pymavlink's
encoder, the autopilot answers through its real Link (framing, loss, recording).
"""

from __future__ import annotations

import math

import pytest

from mission.commands import FENCE, MISSION
from mission.firmware import FIRMWARES
from mission.fly.acceptance import check_item
from mission.fly.link import Link
from mission.fly.protocol import MissionServer, WireItem
from mission.mavlink_env import mavutil
from tests.link_util import GCS, HOME, FakeClock, Ground, Loopback, autopilot, command

mavlink = mavutil().mavlink


@pytest.fixture
def server():
    clock = FakeClock()
    sent: list = []
    commits: list = []
    encoder = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    px4 = FIRMWARES["px4"]
    srv = MissionServer(
        encoder,
        lambda msg, to: sent.append(msg),
        lambda kind, item, count: check_item(px4, kind, item, count),
        {MISSION: 5, FENCE: 3, 2: 2},
        px4.protocol,
        commits.append,
        lambda severity, text: None,
        clock,
    )
    return srv, sent, commits, clock, Ground()


def _requests(sent: list) -> list[int]:
    return [m.seq for m in sent if m.get_type() == "MISSION_REQUEST_INT"]


def _acks(sent: list) -> list[int]:
    return [m.type for m in sent if m.get_type() == "MISSION_ACK"]


def test_upload_rerequests_a_lost_item_and_commits_only_at_the_end(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 3, MISSION)))
    srv.handle(gcs.item(0))
    assert _requests(sent) == [0, 1]
    # item 1 is lost: nothing happens before the re-request timeout, then seq 1 again
    clock.t += srv.rules.rerequest_s / 2
    srv.poll()
    assert _requests(sent) == [0, 1]
    clock.t += srv.rules.rerequest_s
    srv.poll()
    assert _requests(sent) == [0, 1, 1]
    srv.handle(gcs.item(0))  # a stray duplicate is ignored
    srv.handle(gcs.item(1))
    assert srv.stored[MISSION] == () and commits == []
    srv.handle(gcs.item(2, lat=-33.5, lon=-70.25))
    assert _acks(sent) == [mavlink.MAV_MISSION_ACCEPTED]
    assert commits == [MISSION]
    held = srv.stored[MISSION]
    assert [w.seq for w in held] == [0, 1, 2]
    assert held[2].params()[4:6] == pytest.approx((-33.5, -70.25), abs=1e-7)


def test_an_abandoned_upload_keeps_the_previous_mission(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 1, MISSION)))
    srv.handle(gcs.item(0))
    old = srv.stored[MISSION]
    assert len(old) == 1
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 4, MISSION)))
    srv.handle(gcs.item(0, lat=35.0))
    srv.handle(gcs.item(1, lat=35.0))
    for _ in range(int(srv.rules.give_up_s / srv.rules.rerequest_s) + 5):
        clock.t += srv.rules.rerequest_s * 1.01
        srv.poll()
    assert _acks(sent)[-1] == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert srv.stored[MISSION] == old  # never half of the new one
    n = len(_requests(sent))
    clock.t += 10 * srv.rules.rerequest_s
    srv.poll()
    assert len(_requests(sent)) == n  # given up: no more requests


def test_the_ground_station_can_cancel_an_upload(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 3, MISSION)))
    srv.handle(
        gcs(gcs.mav.mission_ack_encode(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, MISSION))
    )
    n = len(_requests(sent))
    clock.t += 3 * srv.rules.rerequest_s
    srv.poll()
    assert len(_requests(sent)) == n and commits == []


def test_more_items_than_storage_is_refused_with_no_space(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 6, MISSION)))
    assert _acks(sent) == [mavlink.MAV_MISSION_NO_SPACE]
    assert _requests(sent) == []


def test_a_refused_item_ends_the_upload_with_its_reason(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 3, MISSION)))
    srv.handle(gcs.item(0))
    srv.handle(
        gcs.item(1, command=mavlink.MAV_CMD_DO_SET_RELAY, frame=2, lat=0, lon=0)
    )  # PX4 has no relays
    assert _acks(sent) == [mavlink.MAV_MISSION_UNSUPPORTED]
    assert commits == [] and srv.stored[MISSION] == ()


def _wire(command: int, frame: int, params=(0.0, 0.0, 0.0, 0.0), lat: float = 36.0) -> WireItem:
    return WireItem(0, frame, command, 0, 1, *params, round(lat * 1e7), round(120.0 * 1e7), 20.0)


@pytest.mark.parametrize(
    "autopilot, item, kind, expected",
    [
        ("ardupilot", _wire(16, 3), MISSION, mavlink.MAV_MISSION_ACCEPTED),
        ("ardupilot", _wire(mavlink.MAV_CMD_USER_1, 2), MISSION, mavlink.MAV_MISSION_UNSUPPORTED),
        ("ardupilot", _wire(54321, 3), MISSION, mavlink.MAV_MISSION_UNSUPPORTED),
        (
            "ardupilot",
            _wire(mavlink.MAV_CMD_DO_SET_RELAY, 2),
            MISSION,
            mavlink.MAV_MISSION_ACCEPTED,
        ),
        ("px4", _wire(mavlink.MAV_CMD_DO_SET_RELAY, 2), MISSION, mavlink.MAV_MISSION_UNSUPPORTED),
        (  # mavlink_mission.cpp: a global frame takes only commands with a position
            "px4",
            _wire(mavlink.MAV_CMD_DO_DIGICAM_CONTROL, 3),
            MISSION,
            mavlink.MAV_MISSION_UNSUPPORTED,
        ),
        (
            "ardupilot",
            _wire(mavlink.MAV_CMD_DO_DIGICAM_CONTROL, 3),
            MISSION,
            mavlink.MAV_MISSION_ACCEPTED,
        ),
        (
            "ardupilot",
            _wire(178, 2, (1.0, math.nan, -1, 0)),
            MISSION,
            mavlink.MAV_MISSION_INVALID_PARAM1 + 1,
        ),
        ("ardupilot", _wire(16, 3, (0, 0, 0, math.nan)), MISSION, mavlink.MAV_MISSION_ACCEPTED),
        ("ardupilot", _wire(16, 3, lat=95.0), MISSION, mavlink.MAV_MISSION_INVALID_PARAM5_X),
        ("ardupilot", _wire(16, 1), MISSION, mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
        (
            "ardupilot",
            _wire(mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0),
            FENCE,
            mavlink.MAV_MISSION_ACCEPTED,
        ),
        ("ardupilot", _wire(16, 3), FENCE, mavlink.MAV_MISSION_UNSUPPORTED),
        ("px4", _wire(mavlink.MAV_CMD_NAV_RALLY_POINT, 3), 2, mavlink.MAV_MISSION_ACCEPTED),
    ],
)
def test_item_checks_follow_the_firmware(autopilot, item, kind, expected):
    assert check_item(FIRMWARES[autopilot], kind, item, 5) == expected


def test_download_answers_int_and_legacy_requests(server):
    srv, sent, commits, clock, gcs = server
    srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 2, MISSION)))
    srv.handle(gcs.item(0, lat=36.1234567, lon=120.7654321))
    srv.handle(gcs.item(1, command=mavlink.MAV_CMD_DO_DIGICAM_CONTROL, frame=2, lat=0, lon=0))
    sent.clear()
    srv.handle(gcs(gcs.mav.mission_request_list_encode(1, 1, MISSION)))
    assert [(m.get_type(), m.count) for m in sent] == [("MISSION_COUNT", 2)]
    srv.handle(gcs(gcs.mav.mission_request_int_encode(1, 1, 0, MISSION)))
    srv.handle(gcs(gcs.mav.mission_request_encode(1, 1, 0, MISSION)))  # MAVProxy's legacy request
    srv.handle(gcs(gcs.mav.mission_request_int_encode(1, 1, 7, MISSION)))
    as_int, as_float, beyond = sent[1:]
    assert (as_int.get_type(), as_int.x, as_int.y) == ("MISSION_ITEM_INT", 361234567, 1207654321)
    assert as_float.get_type() == "MISSION_ITEM"
    assert (as_float.x, as_float.y) == pytest.approx((36.1234567, 120.7654321), abs=1e-6)
    assert (as_int.target_system, as_int.target_component) == GCS
    assert (
        beyond.get_type() == "MISSION_ACK" and beyond.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    )


def test_clear_all_empties_every_list(server):
    srv, sent, commits, clock, gcs = server
    for kind, number in (
        (MISSION, 16),
        (FENCE, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION),
    ):
        srv.handle(gcs(gcs.mav.mission_count_encode(1, 1, 1, kind)))
        vertices = (3, 0, 0, 0)  # PX4 refuses a polygon vertex of fewer than 3
        srv.handle(
            gcs.item(
                0, command=number, frame=3 if kind == MISSION else 0, kind=kind, params=vertices
            )
        )
    assert len(srv.stored[MISSION]) == len(srv.stored[FENCE]) == 1
    srv.handle(gcs(gcs.mav.mission_clear_all_encode(1, 1, mavlink.MAV_MISSION_TYPE_ALL)))
    assert srv.stored[MISSION] == srv.stored[FENCE] == ()
    assert _acks(sent)[-1] == mavlink.MAV_MISSION_ACCEPTED


# --- the autopilot: commands, identity, telemetry ------------------------------------------


def test_a_vehicle_without_a_position_cannot_arm_and_reports_no_fix():
    ap, conn = autopilot()
    assert (
        command(ap, conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    )
    gps = ap.stream("GPS_RAW_INT")
    pos = ap.stream("GLOBAL_POSITION_INT")
    assert gps.fix_type < 2 and (pos.lat, pos.lon) == (0, 0)
    assert ap.stream("HOME_POSITION") is None


def test_arm_mode_and_start_follow_ardupilot():
    ap, conn = autopilot("ardupilot", home=HOME)
    assert command(ap, conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    assert ap.vehicle.armed
    beat = ap.stream("HEARTBEAT")
    assert beat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert (
        beat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and beat.custom_mode == 0
    )  # STABILIZE
    # DO_SET_MODE with ArduPilot's custom mode 6 is RTL; an unknown number is refused
    assert command(ap, conn, mavlink.MAV_CMD_DO_SET_MODE, 1, 6) == mavlink.MAV_RESULT_ACCEPTED
    assert ap.vehicle.mode == "RTL" and ap.stream("HEARTBEAT").custom_mode == 6
    assert command(ap, conn, mavlink.MAV_CMD_DO_SET_MODE, 1, 77) == mavlink.MAV_RESULT_DENIED
    # no mission: AUTO and MISSION_START are refused
    assert command(ap, conn, mavlink.MAV_CMD_DO_SET_MODE, 1, 3) == mavlink.MAV_RESULT_DENIED
    assert command(ap, conn, mavlink.MAV_CMD_MISSION_START) == mavlink.MAV_RESULT_DENIED
    assert command(ap, conn, 31337) == mavlink.MAV_RESULT_UNSUPPORTED


def test_px4_modes_are_main_and_sub_modes():
    ap, conn = autopilot("px4", home=HOME)
    assert (
        command(ap, conn, mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 5) == mavlink.MAV_RESULT_ACCEPTED
    )  # AUTO.RTL
    assert ap.vehicle.mode == "RTL"
    assert ap.stream("HEARTBEAT").custom_mode == (4 << 16) | (5 << 24)
    assert ap.stream("HEARTBEAT").autopilot == mavlink.MAV_AUTOPILOT_PX4


def test_autopilot_version_and_requested_messages():
    ap, conn = autopilot(home=HOME)
    assert (
        command(ap, conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        == 0
    )
    (version,) = conn.take("AUTOPILOT_VERSION")
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert (
        command(ap, conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
        == 0
    )
    (home,) = conn.take("HOME_POSITION")
    assert (home.latitude, home.longitude, home.altitude) == (360000000, 1201200000, 10000)
    assert command(ap, conn, mavlink.MAV_CMD_REQUEST_MESSAGE, 397) == mavlink.MAV_RESULT_UNSUPPORTED


def test_message_intervals_are_in_simulated_time():
    ap, conn = autopilot(home=HOME)
    assert (
        command(
            ap,
            conn,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
            100_000,
        )
        == mavlink.MAV_RESULT_ACCEPTED
    )
    assert (
        command(ap, conn, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
        == 0
    )
    conn.out.clear()
    ap._clock.t += 10.0  # ten simulated seconds at speedup 1
    ap._advance(ap._clock.t)
    assert len(conn.take("GLOBAL_POSITION_INT")) == pytest.approx(100, abs=2)
    assert conn.take("ATTITUDE") == []
    assert 4 <= len(conn.take("SYS_STATUS")) <= 6  # the default 0.5 Hz


def test_a_mission_upload_places_a_vehicle_without_position_at_its_home():
    ap, conn = autopilot("ardupilot")
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, 2, MISSION)))
    ap._dispatch(gcs.item(0, frame=0, lat=35.5, lon=119.5))  # ArduPilot: item 0 is home
    ap._dispatch(gcs.item(1, command=22))
    assert ap.vehicle is not None
    assert ap.vehicle.home[:2] == pytest.approx((35.5, 119.5))
    assert ap.stream("GPS_RAW_INT").fix_type == 3


def test_link_loss_is_seeded_and_both_ways():
    def run(seed: int) -> tuple[int, int]:
        conn = Loopback()
        link = Link(conn, 1, loss=0.2, seed=seed)
        gcs = Ground()
        for _ in range(1000):
            link.send(link.encoder.heartbeat_encode(2, 3, 0, 0, 3))
        conn.inbox = [gcs(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4)) for _ in range(1000)]
        received = link.receive()
        assert len(received) == link.received == 1000 - link.dropped_in
        assert len(conn.out) == 1000 - link.dropped_out
        return link.dropped_out, link.dropped_in

    first = run(1)
    assert first == run(1)  # same seed, same drops
    assert first != run(2)
    assert all(140 < n < 260 for n in first)


def test_the_recorder_sees_what_was_sent_before_loss_and_received_after_it():
    conn = Loopback()
    frames: list[bytes] = []
    link = Link(conn, 1, loss=0.5, seed=0, record=frames.append)
    for _ in range(200):
        link.send(link.encoder.heartbeat_encode(2, 3, 0, 0, 3))
    assert len(frames) == 200 and len(conn.out) == 200 - link.dropped_out
    gcs = Ground()
    conn.inbox = [gcs(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4)) for _ in range(200)]
    link.receive()
    assert len(frames) == 200 + link.received

"""sim-vehicle refuses what the real firmware refuses, with the firmware's result code, and runs
the upload as the firmware does (request message, retry timing, replies to strays, one uploader
at a time). Each rule is shown by a real refusal through the autopilot's own dispatch.

Sources: ArduPilot libraries/AP_Mission/AP_Mission.cpp, libraries/GCS_MAVLink/
MissionItemProtocol.cpp; PX4 src/modules/mavlink/mavlink_mission.cpp (see mission.firmware).
"""

from __future__ import annotations

import math

import pytest

from mission import commands as cmd
from mission.commands import FENCE, MISSION
from tests.link_util import HOME, Ground, autopilot, command, fly_for, mavlink

R = mavlink  # MAV_MISSION_* result codes


def upload(ap, conn, items, gcs: Ground | None = None, kind: int = MISSION) -> list[int]:
    """Upload MISSION_ITEM_INTs (built by `items(gcs)`) as one ground station; the acks sent."""
    gcs = gcs or Ground()
    built = items(gcs)
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, len(built), kind)))
    for item in built:
        ap._dispatch(item)
    return [a.type for a in conn.take("MISSION_ACK")]


def one(command_: int, frame: int, params=(0, 0, 0, 0), alt: float = 20.0, lat: float = 36.001):
    return lambda g: [g.item(0, command_, frame, lat=lat, params=params, alt=alt)]


@pytest.mark.parametrize(
    "flavour, items, expected",
    [
        # PX4: commands without a position only in frame 2; RTL in frame 3 is UNSUPPORTED
        ("px4", one(cmd.NAV_RETURN_TO_LAUNCH, 3, alt=0.0), R.MAV_MISSION_UNSUPPORTED),
        ("px4", one(cmd.NAV_RETURN_TO_LAUNCH, 2, alt=0.0), R.MAV_MISSION_ACCEPTED),
        ("px4", one(cmd.NAV_WAYPOINT, 2), R.MAV_MISSION_UNSUPPORTED),
        (
            "px4",
            one(cmd.NAV_WAYPOINT, cmd.FRAME_GLOBAL_TERRAIN_ALT_INT),
            R.MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        ("px4", one(cmd.NAV_LOITER_TURNS, 3), R.MAV_MISSION_UNSUPPORTED),
        ("px4", one(cmd.DO_SET_RELAY, 2), R.MAV_MISSION_UNSUPPORTED),
        (
            "px4",
            one(cmd.NAV_WAYPOINT, 3, params=(math.nan, 0, 0, math.nan)),
            R.MAV_MISSION_ACCEPTED,
        ),
        # ArduPilot: frames are checked for commands with a position only; terrain frames are fine
        ("ardupilot", one(cmd.NAV_RETURN_TO_LAUNCH, 3, alt=0.0), R.MAV_MISSION_ACCEPTED),
        (
            "ardupilot",
            one(cmd.NAV_WAYPOINT, cmd.FRAME_GLOBAL_TERRAIN_ALT_INT),
            R.MAV_MISSION_ACCEPTED,
        ),
        ("ardupilot", one(cmd.NAV_WAYPOINT, cmd.FRAME_LOCAL_NED), R.MAV_MISSION_UNSUPPORTED_FRAME),
        # ArduPilot's NaN rule: only p4 of WAYPOINT / TAKEOFF / LAND; infinity nowhere
        (
            "ardupilot",
            one(cmd.NAV_WAYPOINT, 3, params=(math.nan, 0, 0, 0)),
            R.MAV_MISSION_INVALID_PARAM1,
        ),
        ("ardupilot", one(cmd.NAV_WAYPOINT, 3, params=(0, 0, 0, math.nan)), R.MAV_MISSION_ACCEPTED),
        (
            "ardupilot",
            one(cmd.NAV_LOITER_TIME, 3, params=(0, 0, 0, math.nan)),
            R.MAV_MISSION_INVALID_PARAM4,
        ),
        (
            "ardupilot",
            one(cmd.DO_CHANGE_SPEED, 2, params=(1, math.inf, 0, 0)),
            R.MAV_MISSION_INVALID_PARAM2,
        ),
        ("ardupilot", one(cmd.NAV_WAYPOINT, 3, alt=math.nan), R.MAV_MISSION_INVALID_PARAM7),
        ("ardupilot", one(cmd.NAV_WAYPOINT, 3, alt=1e30), R.MAV_MISSION_INVALID_PARAM7),
        ("ardupilot", one(cmd.USER_1, 2), R.MAV_MISSION_UNSUPPORTED),
        ("ardupilot", one(cmd.DO_JUMP, 2, params=(0, 1, 0, 0)), R.MAV_MISSION_ERROR),  # to item 0
        ("px4", one(cmd.DO_JUMP, 2, params=(0, 1, 0, 0)), R.MAV_MISSION_ACCEPTED),
    ],
)
def test_items_are_refused_as_the_firmware_refuses_them(flavour, items, expected):
    ap, conn = autopilot(flavour, home=HOME)
    assert upload(ap, conn, items) == [expected]
    assert len(ap.missions.stored[MISSION]) == (1 if expected == R.MAV_MISSION_ACCEPTED else 0)


def test_px4_refuses_a_fence_polygon_of_fewer_than_three_vertices():
    ap, conn = autopilot("px4", home=HOME)
    vertex = cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION
    two = lambda g: [g.item(k, vertex, 0, params=(2, 0, 0, 0), kind=FENCE) for k in range(2)]  # noqa: E731
    assert upload(ap, conn, two, kind=FENCE) == [R.MAV_MISSION_ERROR]
    three = lambda g: [g.item(k, vertex, 0, params=(3, 0, 0, 0), kind=FENCE) for k in range(3)]  # noqa: E731
    assert upload(ap, conn, three, kind=FENCE) == [R.MAV_MISSION_ACCEPTED]


@pytest.mark.parametrize("flavour, capacity", [("ardupilot", 650), ("px4", 2000)])
def test_a_count_beyond_storage_is_no_space(flavour, capacity):
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    for count, result in ((capacity + 1, R.MAV_MISSION_NO_SPACE), (capacity, None)):
        ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, count, MISSION)))
        acks = [a.type for a in conn.take("MISSION_ACK")]
        assert acks == ([] if result is None else [result])


@pytest.mark.parametrize(
    "flavour, asks_with, retry_s",
    [("ardupilot", "MISSION_REQUEST", 1.0), ("px4", "MISSION_REQUEST_INT", 0.5)],
)
def test_items_are_asked_for_with_the_firmware_message_and_retry_time(flavour, asks_with, retry_s):
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, 3, MISSION)))
    other = {"MISSION_REQUEST", "MISSION_REQUEST_INT"} - {asks_with}
    assert [m.seq for m in conn.take(asks_with)] == [0] and not conn.take(other.pop())
    ap._clock.t += retry_s * 0.9
    ap.missions.poll()
    assert conn.take(asks_with) == []  # not before the firmware's retry time
    ap._clock.t += retry_s * 0.2
    ap.missions.poll()
    assert [m.seq for m in conn.take(asks_with)] == [0]


@pytest.mark.parametrize("flavour, give_up_s", [("ardupilot", 8.0), ("px4", 5.0)])
def test_a_stalled_upload_is_cancelled_after_the_firmware_timeout(flavour, give_up_s):
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, 3, MISSION)))
    for _ in range(int(give_up_s / 0.25) - 1):
        ap._clock.t += 0.25
        ap.missions.poll()
    assert conn.take("MISSION_ACK") == []
    ap._clock.t += 0.5
    ap.missions.poll()
    assert [a.type for a in conn.take("MISSION_ACK")] == [R.MAV_MISSION_OPERATION_CANCELLED]


@pytest.mark.parametrize(
    "flavour, reply", [("ardupilot", [R.MAV_MISSION_INVALID_SEQUENCE]), ("px4", [])]
)
def test_an_item_out_of_sequence_is_answered_as_the_firmware_does(flavour, reply):
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, 2, MISSION)))
    ap._dispatch(gcs.item(1))  # item 0 was asked for
    assert [a.type for a in conn.take("MISSION_ACK")] == reply
    ap._dispatch(gcs.item(0))  # the upload goes on
    ap._dispatch(gcs.item(1))
    assert [a.type for a in conn.take("MISSION_ACK")] == [R.MAV_MISSION_ACCEPTED]


@pytest.mark.parametrize(
    "flavour, foreign, second_count",
    [
        ("ardupilot", [R.MAV_MISSION_DENIED], R.MAV_MISSION_DENIED),
        ("px4", [], R.MAV_MISSION_ERROR),
    ],
)
@pytest.mark.parametrize("other", [Ground(246, 190), Ground(source=("127.0.0.1", 40002))])
def test_a_second_uploader_never_feeds_the_upload(flavour, foreign, second_count, other):
    """Another system, or MAVSDK's same ids from another address (two `upload` runs): its
    MISSION_COUNT is refused, its items never join the upload, which completes whole."""
    ap, conn = autopilot(flavour, home=HOME)
    first = Ground(source=("127.0.0.1", 40001))
    ap._dispatch(first(first.mav.mission_count_encode(1, 1, 3, MISSION)))
    ap._dispatch(other(other.mav.mission_count_encode(1, 1, 2, MISSION)))
    assert [a.type for a in conn.take("MISSION_ACK")] == [second_count]
    ap._dispatch(first.item(0, lat=35.0))
    ap._dispatch(other.item(1, lat=37.0))  # the awaited seq, from the wrong uploader
    assert [a.type for a in conn.take("MISSION_ACK")] == foreign
    ap._dispatch(first.item(1, lat=35.0))
    ap._dispatch(first.item(2, lat=35.0))
    assert [a.type for a in conn.take("MISSION_ACK")] == [R.MAV_MISSION_ACCEPTED]
    assert {w.x for w in ap.missions.stored[MISSION]} == {350000000}  # the first one's, whole


def test_ardupilot_refuses_a_download_during_an_upload():
    ap, conn = autopilot("ardupilot", home=HOME)
    gcs, other = Ground(), Ground(246, 190)
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, 2, MISSION)))
    ap._dispatch(other(other.mav.mission_request_list_encode(1, 1, MISSION)))
    assert [a.type for a in conn.take("MISSION_ACK")] == [R.MAV_MISSION_DENIED]
    assert conn.take("MISSION_COUNT") == []


def test_the_downloaded_current_flag_is_the_item_being_flown():
    ap, conn = autopilot("ardupilot", home=HOME)
    gcs = Ground()
    items = lambda g: [g.item(0, frame=0), g.item(1, cmd.NAV_TAKEOFF), g.item(2), g.item(3)]  # noqa: E731
    assert upload(ap, conn, items) == [R.MAV_MISSION_ACCEPTED]
    assert command(ap, conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(ap, conn, mavlink.MAV_CMD_MISSION_START) == 0
    fly_for(ap, 20.0)
    flying = ap.vehicle.current_seq
    assert flying >= 2
    for seq in range(4):
        ap._dispatch(gcs(gcs.mav.mission_request_int_encode(1, 1, seq, MISSION)))
    got = conn.take("MISSION_ITEM_INT")
    assert [m.current for m in got] == [int(m.seq == flying) for m in got]


@pytest.mark.timeout(120)
def test_two_concurrent_uploads_never_splice_one_mission(tmp_path):
    """Issue 10: two ground stations with MAVSDK's ids upload two missions at once, 10 times; at
    most one succeeds and the vehicle holds exactly that one, whole."""
    from concurrent.futures import ThreadPoolExecutor

    from tests.link_util import download, free_udp_port, raw_upload, sim_vehicle

    port = free_udp_port()
    missions = {
        "a": [36.0 + k * 1e-5 for k in range(60)],
        "b": [35.5 + k * 1e-5 for k in range(60)],
    }
    with sim_vehicle(tmp_path, "--connect", f"udpin:127.0.0.1:{port}", "--home", "36.0,120.12,10"):
        for _ in range(10):
            with ThreadPoolExecutor(2) as pool:
                results = dict(
                    zip(
                        missions,
                        pool.map(lambda lats: raw_upload(port, lats, 15.0), missions.values()),
                    )
                )
            winners = [k for k, r in results.items() if r == R.MAV_MISSION_ACCEPTED]
            assert len(winners) == 1, results
            loser = next(r for k, r in results.items() if k not in winners)
            assert loser == R.MAV_MISSION_DENIED  # ArduPilot: one uploader at a time
            held = [m.x / 1e7 for m in download(port, 15.0, scheme="udpout")]
            assert held == pytest.approx(missions[winners[0]], abs=1e-7)

"""The kinematic vehicle: timing against closed-form profiles, limits, turns, DO items, beacons,
wind, noise, and the command API the MAVLink vehicle drives."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from mission.commands import NAV_LOITER_UNLIM
from mission.fly.dynamics import VehicleParams
from mission.fly.sim import fly, report
from mission.fly.vehicle import MISSION_STATE_COMPLETE, Vehicle
from tests.paths import MISSION_PLANNER_FILE
from tests.vehicle_util import (
    DIGICAM,
    FRAME,
    HOME,
    IMAGE,
    JUMP,
    LAND,
    LOITER_TIME,
    RELAY,
    REPEAT_RELAY,
    RTL,
    SCRIPT,
    SERVO,
    SPEED,
    TAKEOFF,
    TRIGG_DIST,
    WAYPOINT,
    do,
    geodesic_length,
    local,
    mission,
    nav,
)

LAWNMOWER = [(100, 0), (100, 20), (0, 20), (0, 40), (100, 40)]


def reached_times(flight) -> dict[int, float]:
    return {e.seq: e.time_s for e in flight.events if e.kind == "item_reached"}


def ground_speed(flight) -> np.ndarray:
    return np.hypot(flight.vel_ned[:, 0], flight.vel_ned[:, 1])


@pytest.mark.parametrize("length, speed", [(8.0, 5.0), (100.0, 5.0), (500.0, 5.0), (400.0, 12.0)])
def test_straight_leg_matches_the_trapezoid(length: float, speed: float) -> None:
    accel = VehicleParams().accel
    f = fly(
        mission(nav(TAKEOFF, alt=10), nav(WAYPOINT, length, 0), nav(LAND, here=True), speed=speed)
    )
    t = reached_times(f)
    leg = t[2] - t[1]
    if length >= speed * speed / accel:
        expected = length / speed + speed / accel  # accelerate, cruise, brake
    else:
        expected = 2.0 * math.sqrt(length / accel)  # triangle: never reaches cruise
    assert leg == pytest.approx(expected, abs=0.5)
    assert ground_speed(f).max() <= speed + 1e-6
    accel_seen = np.hypot(*np.diff(f.vel_ned[:, :2], axis=0).T) / np.diff(f.times)
    assert accel_seen.max() <= accel * 1.001
    climb, descent = -f.vel_ned[:, 2].min(), f.vel_ned[:, 2].max()
    assert (
        climb <= VehicleParams().climb_rate + 1e-6
        and descent <= VehicleParams().descent_rate + 1e-6
    )
    assert f.ended == "landed" and f.alt_rel[-1] == 0.0


def test_takeoff_and_landing_follow_vertical_limits() -> None:
    p = VehicleParams()
    f = fly(mission(nav(TAKEOFF, alt=30), nav(LAND, here=True)))
    t = reached_times(f)
    climb = 30.0 / p.climb_rate + p.climb_rate / p.accel_z
    assert t[1] == pytest.approx(climb, abs=1.0)
    # land: descent_rate down to land_alt_low, then land_speed to the ground
    fast = (30.0 - p.land_alt_low) / p.descent_rate
    slow = p.land_alt_low / p.land_speed
    assert t[2] - t[1] == pytest.approx(fast + slow, abs=2.5)


def test_turns_slow_the_vehicle_and_straight_waypoints_do_not() -> None:
    straight = fly(
        mission(
            nav(TAKEOFF), *[nav(WAYPOINT, x, 0) for x in (50, 100, 150, 200)], nav(LAND, here=True)
        )
    )
    t = reached_times(straight)
    # a collinear waypoint is passed at cruise speed: the legs between them take L / v
    assert t[3] - t[2] == pytest.approx(50.0 / 5.0, abs=0.05)
    square = fly(
        mission(
            nav(TAKEOFF),
            *[nav(WAYPOINT, x, y) for x, y in [(50, 0), (50, 50), (100, 50), (100, 100)]],
            nav(LAND, here=True),
        )
    )
    gs, xy = ground_speed(square), local(square.lat, square.lon)
    near_corner = np.hypot(xy[:, 0] - 50, xy[:, 1] - 50) < 2.5
    assert gs[near_corner].max() < 3.0  # slowed for the 90 degree turn
    assert 0.5 < gs[near_corner].min()  # but not stopped: it flies through
    # the turn is cut on the inside: never beyond either leg
    assert xy[:, 0].max() <= 100.0 + 0.2 and xy[:, 1].max() <= 100.0 + 0.2
    assert reached_times(square)[5] - reached_times(square)[1] > 200.0 / 5.0


def test_hold_time_delays_the_do_items_after_a_waypoint() -> None:
    f = fly(
        mission(
            nav(TAKEOFF),
            nav(WAYPOINT, 60, 0),
            nav(WAYPOINT, 60, 30, p1=7.0),
            do(DIGICAM, 0, 0, 0, 0, 1),
            nav(LAND, here=True),
        )
    )
    xy = local(f.lat, f.lon)
    arrival = f.times[np.argmax(np.hypot(xy[:, 0] - 60, xy[:, 1] - 30) < 2.0)]
    (shot,) = f.beacons
    assert shot.seq == 4 and shot.time_s >= arrival + 7.0
    assert reached_times(f)[3] == pytest.approx(shot.time_s)


def test_trigger_distance_broadcasts_every_n_metres_until_stopped() -> None:
    n = 7.0
    items = [
        nav(TAKEOFF),
        do(TRIGG_DIST, n, 0, 1),
        *[nav(WAYPOINT, x, y) for x, y in LAWNMOWER],
        do(TRIGG_DIST, 0),
        nav(WAYPOINT, 0, 0),
        nav(LAND, here=True),
    ]
    f = fly(mission(*items))
    beacons = f.beacons
    stop = reached_times(f)[8]
    assert all(b.time_s <= stop + 1e-9 for b in beacons)
    xy = local(f.lat, f.lon)
    flown = f.times <= stop
    path = geodesic_length(
        f.lat[flown & (f.times >= beacons[0].time_s)], f.lon[flown & (f.times >= beacons[0].time_s)]
    )
    # one 'trigger once' at the start, then one per n metres of displacement from the last
    assert beacons[0].detail["trigger"] == "once"
    assert len(beacons) == pytest.approx(1 + path / n, abs=4)
    lat = np.array([b.lat for b in beacons])
    lon = np.array([b.lon for b in beacons])
    spacing = np.array(
        [geodesic_length(lat[i : i + 2], lon[i : i + 2]) for i in range(len(lat) - 1)]
    )
    assert spacing == pytest.approx(n, abs=0.01)
    assert [b.detail["index"] for b in beacons] == list(range(1, len(beacons) + 1))
    assert xy.shape[0] == len(f.times)


def test_do_jump_repeats_the_section() -> None:
    f = fly(
        mission(
            nav(TAKEOFF),
            nav(WAYPOINT, 50, 0),
            nav(WAYPOINT, 50, 50),
            do(JUMP, 2, 2),
            nav(WAYPOINT, 0, 0),
            nav(LAND, here=True),
        )
    )
    counts = Counter(e.seq for e in f.events if e.kind == "item_reached")
    assert counts[2] == counts[3] == 3  # flown once, then jumped back twice
    assert counts[5] == counts[6] == 1 and 4 not in counts
    assert f.ended == "landed"


def test_do_jump_forever_stops_at_the_time_limit() -> None:
    f = fly(
        mission(
            nav(TAKEOFF),
            nav(WAYPOINT, 50, 0),
            nav(WAYPOINT, 50, 50),
            do(JUMP, 2, -1),
            nav(LAND, here=True),
        ),
        max_time_s=240.0,
    )
    assert f.ended == "time limit" and f.times[-1] == pytest.approx(240.0)
    assert Counter(e.seq for e in f.events if e.kind == "item_reached")[3] >= 3
    assert report(f)["items_not_reached"] == [5]


def test_change_speed_applies_to_the_following_legs() -> None:
    f = fly(
        mission(
            nav(TAKEOFF),
            nav(WAYPOINT, 200, 0),
            do(SPEED, 1, 10),
            nav(WAYPOINT, 400, 0),
            nav(LAND, here=True),
        )
    )
    xy, gs = local(f.lat, f.lon), ground_speed(f)
    assert gs[xy[:, 0] < 190].max() == pytest.approx(5.0, abs=1e-6)
    assert gs[(xy[:, 0] > 250) & (xy[:, 0] < 350)].min() == pytest.approx(10.0, abs=1e-6)


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_every_beacon_command_fires(firmware: str) -> None:
    items = [
        nav(TAKEOFF),
        do(DIGICAM, 0, 0, 0, 0, 1),
        do(DIGICAM, 0, 0, 0, 0, 0),
        do(IMAGE, 0, 2, 3),
        nav(WAYPOINT, 80, 0),
        do(REPEAT_RELAY, 1, 3, 1.5),
        do(SERVO, 9, 1900),
        do(SCRIPT, 7, 1, 2, 3),
        do(RELAY, 0, 1),
        nav(WAYPOINT, 80, 0, p1=6.0),
        nav(LAND, here=True),
    ]
    f = fly(mission(*items, firmware=firmware))
    names = Counter(b.detail["name"] for b in f.beacons)
    assert names["DO_DIGICAM_CONTROL"] == 1  # p5 = 0 does not shoot
    captures = [b.time_s for b in f.beacons if b.detail["name"] == "IMAGE_START_CAPTURE"]
    assert np.diff(captures) == pytest.approx([2.0, 2.0], abs=0.11)
    if firmware == "ardupilot":
        assert (
            names["DO_REPEAT_RELAY"] == 3
            and names["DO_SET_SERVO"] == names["DO_SEND_SCRIPT_MESSAGE"] == 1
        )
        assert names["DO_SET_RELAY"] == 1 and not f.warnings
        cycles = [b.time_s for b in f.beacons if b.detail["name"] == "DO_REPEAT_RELAY"]
        assert np.diff(cycles) == pytest.approx([1.5, 1.5], abs=0.11)
    else:  # PX4 has no relay, servo or script commands
        assert set(names) == {"DO_DIGICAM_CONTROL", "IMAGE_START_CAPTURE"}
        assert len(f.warnings) == 4 and all("PX4 does not support" in w for w in f.warnings)
    assert report(f)["items_not_reached"] == []


@pytest.mark.parametrize("wind", [(5.0, -3.0), (-8.0, 0.0)])
def test_wind_still_reaches_every_waypoint(wind: tuple[float, float]) -> None:
    items = [nav(TAKEOFF), *[nav(WAYPOINT, x, y) for x, y in LAWNMOWER], nav(RTL)]
    calm, windy = fly(mission(*items)), fly(mission(*items), wind=wind)
    assert report(windy)["items_not_reached"] == [] and windy.ended == "landed"
    xy = local(windy.lat, windy.lon)
    assert np.hypot(*xy[-1]) < 0.5  # RTL lands at home against the wind
    assert (
        xy[:, 0].max() < 100.0 + 3.0 and xy[:, 1].max() < 40.0 + 3.0
    )  # the controller fights the drift
    assert windy.times[-1] != calm.times[-1]


def test_gps_noise_is_deterministic_per_seed() -> None:
    items = [nav(TAKEOFF), *[nav(WAYPOINT, x, y) for x, y in LAWNMOWER], nav(RTL)]
    a, b, c = (fly(mission(*items), gps_noise_m=1.0, seed=s) for s in (1, 1, 2))
    assert np.array_equal(a.lat, b.lat) and np.array_equal(a.lon, b.lon)
    assert [e.time_s for e in a.events] == [e.time_s for e in b.events]
    assert not (len(a.lat) == len(c.lat) and np.array_equal(a.lat, c.lat))
    assert report(c)["items_not_reached"] == []
    quiet = fly(mission(*items))
    assert np.array_equal(
        quiet.lat, fly(mission(*items), seed=99).lat
    )  # no noise: the seed does not matter


def test_rtl_climbs_to_rtl_alt_flies_home_and_lands() -> None:
    f = fly(mission(nav(TAKEOFF, alt=5), nav(WAYPOINT, 80, 60, 5), nav(RTL)))
    xy = local(f.lat, f.lon)
    assert f.ended == "landed" and np.hypot(*xy[-1]) < 0.5
    assert f.alt_rel.max() == pytest.approx(VehicleParams().rtl_alt, abs=0.5)
    far = np.hypot(xy[:, 0] - 80, xy[:, 1] - 60) > 5
    homeward = (f.times > reached_times(f)[2]) & far & (np.hypot(xy[:, 0], xy[:, 1]) > 5)
    assert f.alt_rel[homeward].min() > VehicleParams().rtl_alt - 0.5


def test_loiter_time_holds_at_its_position() -> None:
    f = fly(mission(nav(TAKEOFF), nav(LOITER_TIME, 40, 0, p1=12.0), nav(LAND, here=True)))
    xy = local(f.lat, f.lon)
    there = np.hypot(xy[:, 0] - 40, xy[:, 1]) < 0.5
    assert f.times[there].max() - f.times[there].min() >= 12.0
    assert np.hypot(*xy[-1] - (40, 0)) < 0.5


def test_mission_planner_file_altitudes_below_home_are_raised_with_a_warning() -> None:
    from mission.formats import read_mission

    m = read_mission(MISSION_PLANNER_FILE)
    f = fly(m)
    assert report(f)["items_not_reached"] == []
    assert f.warnings and all("below ground" in w for w in f.warnings)
    assert f.alt_rel.min() >= 0.0


def test_command_api_as_a_ground_station_drives_it() -> None:
    v = Vehicle(HOME, firmware="ardupilot")
    assert not v.set_mode("AUTO")  # no mission
    assert not v.start_mission()
    v.load(
        [nav(WAYPOINT, 0, 0, 0), nav(TAKEOFF, alt=10), nav(WAYPOINT, 30, 0), nav(LAND, here=True)]
    )
    assert v.state.mission_state == 2 and v.state.current_seq == 1
    assert not v.start_mission()  # disarmed
    assert v.arm() and v.start_mission()
    kinds: list[tuple[str, int]] = []
    for _ in range(2000):
        kinds += [(e.kind, e.seq) for e in v.step(0.5)]
        if v.state.mission_state == MISSION_STATE_COMPLETE:
            break
    assert ("current_changed", 1) in kinds and ("item_reached", 2) in kinds
    # touchdown completes the LAND item, and that completes the mission
    assert (
        kinds.index(("landed", 3))
        < kinds.index(("item_reached", 3))
        < kinds.index(("mission_finished", 3))
    )
    s = v.state
    assert s.landed and not s.armed and s.mission_state == MISSION_STATE_COMPLETE
    lon, lat = FRAME.to_wgs84(30.0, 0.0)
    assert (s.lat, s.lon) == pytest.approx((float(lat), float(lon)), abs=1e-5)
    # GUIDED: takeoff, goto, land
    assert v.arm() and v.takeoff(20.0) and v.state.mode == "GUIDED"
    v.step(30.0)
    assert v.state.alt_rel == pytest.approx(20.0, abs=0.5) and not v.state.landed
    assert not v.disarm()  # refused in the air
    lon, lat = FRAME.to_wgs84(-40.0, 10.0)
    assert v.goto(float(lat), float(lon), 15.0)
    v.step(60.0)
    assert local(np.array([v.state.lat]), np.array([v.state.lon]))[0] == pytest.approx(
        (-40.0, 10.0), abs=0.3
    )
    assert v.land()
    events = v.step(120.0)
    assert any(e.kind == "landed" for e in events) and v.state.landed


def test_nan_params_mean_the_current_or_default_value() -> None:
    """QGroundControl writes null (NaN) for unset params: the flight is the one MAVLink defines."""
    nan = math.nan
    items = [
        nav(TAKEOFF),
        do(TRIGG_DIST, 20),
        nav(WAYPOINT, 200, 0),
        do(SPEED, nan, 10),
        do(TRIGG_DIST, nan),
        nav(WAYPOINT, 400, 0),  # ground speed; same distance
        do(SPEED, 1, nan),
        nav(LOITER_TIME, 600, 0, p1=nan),  # no change; no hold
        do(TRIGG_DIST, 0),
        nav(WAYPOINT, 600, 0, p1=nan),
        nav(LAND, here=True),
    ]
    f = fly(mission(*items), max_time_s=600.0)
    assert f.ended == "landed" and not f.warnings and report(f)["items_not_reached"] == []
    xy, gs = local(f.lat, f.lon), ground_speed(f)
    assert gs[(xy[:, 0] > 250) & (xy[:, 0] < 350)].min() == pytest.approx(10.0, abs=1e-6)
    assert gs[(xy[:, 0] > 450) & (xy[:, 0] < 550)].min() == pytest.approx(10.0, abs=1e-6)
    shots = local(np.array([b.lat for b in f.beacons]), np.array([b.lon for b in f.beacons]))[:, 0]
    after = shots[
        shots > 200.0
    ]  # the NaN distance item re-arms the trigger at 198 m, still every 20 m
    assert np.diff(after) == pytest.approx(20.0, abs=0.01) and after.max() > 590.0
    zero_holds = [
        it
        if it.command not in (LOITER_TIME, WAYPOINT)
        else nav(it.command, *local(it.lat, it.lon)[0])
        for it in items
    ]
    assert reached_times(f) == reached_times(
        fly(mission(*zero_holds))
    )  # NaN hold / loiter time: 0 s


def test_items_missing_a_value_they_need_are_skipped_with_a_warning() -> None:
    nan = math.nan
    items = [
        nav(TAKEOFF),
        do(JUMP, nan, 2),
        do(RELAY, nan, 1),
        do(SERVO, 9, nan),
        do(REPEAT_RELAY, 1, 3, nan),
        do(SCRIPT, nan, 1),
        do(IMAGE, 0, nan, nan),
        nav(WAYPOINT, 50, 0),
        nav(LAND, here=True),
    ]
    f = fly(mission(*items))
    texts = [e.detail["text"] for e in f.events if e.kind == "warning"]
    assert texts == [
        "item 2: DO_JUMP without a target item or repeat count ignored",
        "item 3: DO_SET_RELAY without a value for p1; skipped",
        "item 4: DO_SET_SERVO without a value for p2; skipped",
        "item 5: DO_REPEAT_RELAY without a value for p3; skipped",
        "item 6: DO_SEND_SCRIPT_MESSAGE without a value for p1; skipped",
    ]
    assert [b.detail["name"] for b in f.beacons] == [
        "IMAGE_START_CAPTURE"
    ]  # NaN interval: one shot
    assert f.ended == "landed" and report(f)["items_not_reached"] == []


def test_loiter_unlimited_ends_the_flight_once_reached_and_held() -> None:
    f = fly(mission(nav(TAKEOFF), nav(WAYPOINT, 60, 0), nav(NAV_LOITER_UNLIM, 60, 40, alt=15)))
    assert f.ended == "loiter" and f.times[-1] < 120.0
    assert report(f)["items_not_reached"] == [] and report(f)["items_reached"] == 3
    assert [(e.kind, e.seq) for e in f.events if e.kind in ("loitering", "mission_finished")] == [
        ("loitering", 3)
    ]
    assert 3 not in reached_times(f)  # no autopilot reports a LOITER_UNLIM reached
    xy = local(f.lat, f.lon)
    assert np.hypot(*(xy[-1] - (60, 40))) < VehicleParams().acceptance_radius
    assert f.alt_rel[-1] == pytest.approx(15.0, abs=0.5) and ground_speed(f)[-1] < 0.3
    beyond = fly(
        mission(nav(TAKEOFF), nav(NAV_LOITER_UNLIM, here=True, alt=math.nan), nav(LAND, here=True))
    )
    assert beyond.ended == "loiter" and report(beyond)["items_not_reached"] == [
        3
    ]  # never flown past it
    assert np.hypot(*local(beyond.lat, beyond.lon)[-1]) < 0.5 and beyond.alt_rel[
        -1
    ] == pytest.approx(10.0, abs=0.5)

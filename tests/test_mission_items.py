"""Trajectory -> Route -> mission items, and the beacon command registry, on synthetic trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import (
    COMMANDS,
    BeaconSettings,
    beacon_item,
    check_beacon,
    trigger_positions,
)
from mission.build.items import FlightSettings, Stops, build_route, mission_items
from mission.commands import FRAME_GLOBAL_RELATIVE_ALT, FRAME_MISSION
from mission.firmware import FIRMWARES
from planning.trajectory import Trajectory

FRAME = LocalFrame(36.0, 120.12)
FREE = shapely.box(-100, -100, 100, 100)


def traj(points, broadcast=None, cells=None) -> Trajectory:
    pts = np.asarray(points, dtype=float)
    bc = np.ones(len(pts) - 1, bool) if broadcast is None else np.asarray(broadcast, bool)
    return Trajectory(
        pts,
        bc,
        np.zeros(len(pts), np.int64) if cells is None else np.asarray(cells),
        np.zeros((0, 3)),
    )


def test_collinear_points_merge_and_near_collinear_within_tolerance() -> None:
    line = [(x, 0.0) for x in range(0, 50, 5)]
    r = build_route(traj(line), BeaconSettings(mode="none"), 0.5, FREE)
    assert r.points.tolist() == [[0.0, 0.0], [45.0, 0.0]]
    bent = [(0, 0), (10, 0.4), (20, 0)]
    assert len(build_route(traj(bent), BeaconSettings(mode="none"), 0.5, FREE)) == 2
    assert len(build_route(traj(bent), BeaconSettings(mode="none"), 0.3, FREE)) == 3
    assert len(build_route(traj(bent), BeaconSettings(mode="none"), 0.0, FREE)) == 3
    # A U-turn is not collinear even though its points lie on one line.
    back = [(0, 0), (20, 0), (5, 0)]
    assert len(build_route(traj(back), BeaconSettings(mode="none"), 0.5, FREE)) == 3


def test_never_merges_across_a_broadcast_change_or_a_beacon() -> None:
    line = [(x, 0.0) for x in range(0, 50, 5)]
    bc = [True] * 4 + [False] * 5
    r = build_route(traj(line, bc), BeaconSettings(mode="none"), 0.5, FREE)
    assert r.points[:, 0].tolist() == [0, 20, 45] and r.broadcast.tolist() == [True, False]
    r = build_route(traj(line), BeaconSettings(mode="points", every=10.0), 0.5, FREE)
    assert r.points[:, 0].tolist() == [0, 10, 20, 30, 40, 45]
    assert r.beacon.tolist() == [True] * 5 + [False]


def test_a_merge_that_would_cut_an_obstacle_is_undone() -> None:
    bent = [(0, 0), (10, 0.4), (20, 0)]
    free = shapely.difference(FREE, shapely.box(9.9, -1, 10.1, 0.1))  # the chord would cross it
    r = build_route(traj(bent), BeaconSettings(mode="none"), 0.5, free)
    assert len(r) == 3


def test_only_the_merges_that_would_cut_an_obstacle_get_their_points_back() -> None:
    """Three merged legs (broadcast changes pin points 3 and 6): the first and the last would
    cross a post their points fly over, so they are undone; the middle one stays merged."""
    pts = [(0, 0), (10, 0.3), (20, 0.3), (30, 0), (40, 0.3), (50, 0.3), (60, 0), (70, 0.3), (80, 0)]
    posts = [shapely.box(14.9, -1, 15.1, 0.1), shapely.box(69.9, -1, 70.1, 0.1)]
    free = shapely.difference(FREE, shapely.union_all(posts))
    on = [True] * 3 + [False] * 3 + [True] * 2
    r = build_route(traj(pts, on), BeaconSettings(mode="none"), 0.5, free)
    assert r.points.tolist() == [list(map(float, p)) for k, p in enumerate(pts) if k not in (4, 5)]
    assert r.broadcast.tolist() == [True, True, True, False, True, True]


def test_zero_length_legs_are_dropped_keeping_the_broadcast_flag() -> None:
    r = build_route(
        traj([(0, 0), (0, 0), (0, 10), (10, 10)], [False, True, False]),
        BeaconSettings(mode="none"),
        0.5,
        FREE,
    )
    assert r.points.tolist() == [[0, 0], [0, 10], [10, 10]] and r.broadcast.tolist() == [
        True,
        False,
    ]


def test_points_mode_marks_every_local_trajectory_vertex() -> None:
    pts = [(0, 0), (10, 0), (10, 5), (0, 5), (0, 20), (10, 20)]
    r = build_route(
        traj(pts, [True, True, True, False, True]), BeaconSettings(mode="points"), 0.5, FREE
    )
    assert r.beacon.tolist() == [True] * 6


def test_beacons_every_metres_along_each_run() -> None:
    pts = [(0, 0), (12, 0), (12, 3), (30, 3), (30, 50)]
    r = build_route(
        traj(pts, [True, True, False, True]), BeaconSettings(mode="points", every=5.0), 0.0, FREE
    )
    beacons = r.points[r.beacon]
    # run 1: 15 m long from (0, 0); run 2: 47 m long from (30, 3)
    expected = [(0, 0), (5, 0), (10, 0), (12, 3), (30, 3)] + [(30, 3 + k) for k in range(5, 50, 5)]
    np.testing.assert_allclose(beacons, expected, atol=1e-9)
    seg = r.points[1:] - r.points[:-1]
    assert (np.hypot(*seg.T) > 0).all()
    assert r.broadcast.sum() == len(r) - 2  # the one transit leg (12, 3) -> (30, 3) stays silent


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_items_frames_and_precision(firmware: str) -> None:
    flight = FlightSettings(altitude=42.0, speed=7.0)
    stops = Stops(
        np.array([(10.123456, -20.5), (30.0, 40.0)]),
        np.array([0.0, 1.5]),
        {1: (beacon_item(BeaconSettings(mode="points"), 0),)},
    )
    items = mission_items(stops, (1.0, 2.0), FRAME, flight, "rtl", firmware)
    assert [i.command for i in items] == [22, 178, 16, 16, 203, 20]
    assert items[1].params[:3] == (1.0, 7.0, -1.0)
    for it in items:
        # Only takeoff and waypoints have a position; RTL, like the DO items, is in frame 2.
        assert it.frame == (FRAME_GLOBAL_RELATIVE_ALT if it.command in (16, 22) else FRAME_MISSION)
        # The yaw of takeoff and waypoints is NaN (the autopilot's heading mode); nothing else is.
        assert math.isnan(it.params[3]) == (it.command in (16, 22))
        assert all(math.isfinite(p) for k, p in enumerate(it.params) if k != 3)
    assert items[0].alt == items[2].alt == 42.0 and items[3].params[0] == 1.5
    x, y = FRAME.to_local([items[2].lon, items[0].lon], [items[2].lat, items[0].lat])
    np.testing.assert_allclose(np.column_stack([x, y]), [(10.123456, -20.5), (1.0, 2.0)], atol=1e-6)


def _one_stop() -> Stops:
    return Stops(np.array([(5.0, 5.0)]), np.zeros(1))


@pytest.mark.parametrize("end, last", [("land", 21), ("loiter", 17), ("rtl", 20), ("none", 16)])
def test_end_actions(end: str, last: int) -> None:
    items = mission_items(_one_stop(), (0.0, 0.0), FRAME, FlightSettings(), end)
    assert items[-1].command == last
    if end in ("land", "loiter"):
        assert (items[-1].lat, items[-1].lon) == (items[-2].lat, items[-2].lon)


@pytest.mark.parametrize(
    "firmware, nan_yaw", [("ardupilot", {16, 21, 22}), ("px4", {16, 17, 21, 22})]
)
def test_yaw_is_nan_exactly_where_the_firmware_takes_it(firmware: str, nan_yaw: set[int]) -> None:
    """ArduPilot's AP_Mission::sanity_check_params refuses NaN in p4 of LOITER_UNLIM; PX4 reads
    the p4 of all four as a heading."""
    fw = FIRMWARES[firmware]
    for end in ("land", "loiter", "rtl"):
        for it in mission_items(_one_stop(), (0.0, 0.0), FRAME, FlightSettings(), end, firmware):
            assert math.isnan(it.params[3]) == (it.command in nan_yaw)
            assert fw.bad_nan_param(it.command, it.params) is None


def test_flight_settings_refuse_nonsense() -> None:
    for bad, text in [
        (FlightSettings(altitude=0), "^flight.altitude 0: must be > 0 m above home$"),
        (FlightSettings(speed=-1), "^flight.speed -1: must be > 0 m/s$"),
        (FlightSettings(speed=math.nan), "^flight.speed nan: "),
        (FlightSettings(simplify_tolerance=-0.5), "^flight.simplify_tolerance -0.5: "),
        (FlightSettings(end="crash"), "^flight.end 'crash': expected one of rtl"),
    ]:
        with pytest.raises(InputError, match=text):
            bad.check()


def test_beacon_outputs_must_exist() -> None:
    points = BeaconSettings(mode="points", command="servo")
    check_beacon(points, "ardupilot")
    for bad, text in [
        (BeaconSettings(mode="points", command="servo", servo=0), "^beacon.servo 0: "),
        (BeaconSettings(mode="points", command="relay", relay=-1), "^beacon.relay -1: "),
        (BeaconSettings(mode="points", command="servo", pwm=-5), "^beacon.pwm -5: "),
    ]:
        with pytest.raises(InputError, match=text):
            check_beacon(bad, "ardupilot")


@pytest.mark.parametrize(
    "name, command, p",
    [
        ("relay", 182, (3.0, 1.0, 2.0)),
        ("servo", 184, (9.0, 1700.0, 1.0)),
        ("digicam", 203, (0.0, 0.0, 0.0)),
        ("image", 2000, (0.0, 0.0, 1.0)),
        ("script", 217, (4.0, 5.0, 0.0)),
    ],
)
def test_beacon_commands(name: str, command: int, p: tuple) -> None:
    s = BeaconSettings(mode="points", command=name, hold=2.0, relay=3, pwm=1700, script_id=4)
    item = beacon_item(s, 5)
    assert item.command == command and item.frame == FRAME_MISSION and item.params[:3] == p
    assert all(math.isfinite(v) for v in item.params)


def test_firmware_refusals_name_the_alternative() -> None:
    for name in ("relay", "servo", "script"):
        with pytest.raises(
            InputError,
            match="^beacon.command .*: px4 does not execute .*use beacon.command digicam or image$",
        ):
            check_beacon(BeaconSettings(mode="points", command=name), "px4")
        check_beacon(BeaconSettings(mode="points", command=name), "ardupilot")
    for name in ("digicam", "image"):
        check_beacon(BeaconSettings(mode="points", command=name), "px4")
    with pytest.raises(InputError, match="^beacon.command 'laser': expected one of relay"):
        check_beacon(BeaconSettings(mode="points", command="laser"), "ardupilot")
    with pytest.raises(InputError, match="^beacon.every -1: must be > 0 m$"):
        check_beacon(BeaconSettings(every=-1.0), "ardupilot")
    assert set(COMMANDS) == {"relay", "servo", "digicam", "image", "script"}


def test_trigger_positions_use_straight_line_distance() -> None:
    np.testing.assert_allclose(
        trigger_positions(np.array([[0, 0], [12, 0]]), 5.0), [(0, 0), (5, 0), (10, 0)]
    )
    # Around a corner the autopilot measures from the last trigger, not along the path.
    np.testing.assert_allclose(
        trigger_positions(np.array([[0, 0], [4, 0], [4, 4]]), 5.0), [(0, 0), (4, 3)]
    )
    assert len(trigger_positions(np.array([[0, 0], [4, 0]]), 5.0)) == 1


def test_simplify_keeps_what_a_point_by_point_greedy_merge_keeps() -> None:
    """The run-at-once greedy merge keeps exactly the points of testing one point at a time
    (pinned points, zero-length legs, collinear runs and points right at the tolerance)."""
    from mission.build.items import _greedy_keep, _segment_distances

    rng = np.random.default_rng(2)
    pts = np.cumsum(rng.choice([0.0, 1.0, 2.0], (4000, 2)) * rng.choice([-1, 1], (4000, 2)), axis=0)
    pts[::13] = pts[1::13]
    pinned = rng.random(4000) < 0.05
    pinned[[0, -1]] = True
    for tolerance in (0.5, 1.0, 2.0**-0.5, 3.0):
        keep, anchor = [0], 0
        for j in range(1, len(pts) - 1):
            dropped = pts[anchor + 1 : j + 1]
            if pinned[j] or _segment_distances(dropped, pts[anchor], pts[j + 1]).max() > tolerance:
                keep.append(j)
                anchor = j
        keep.append(len(pts) - 1)
        assert np.array_equal(_greedy_keep(pts, pinned, tolerance), keep)


def test_an_item_table_gives_the_items_the_constructor_makes() -> None:
    import copy
    import pickle

    from mission.model import ItemTable, MissionItem

    params = [(1.0, 0.0, 0.0, math.nan, 51.5, -0.1, 30.0), (-0.0, 0.0, 0.0, 0.0, 1e-9, 2.0, 5.0)]
    made = (
        MissionItem(16, FRAME_GLOBAL_RELATIVE_ALT, params[0]),
        MissionItem(178, 2, params[1], autocontinue=False),
    )
    table = ItemTable.of(made)
    assert len(table) == 2 and [repr(it) for it in table] == [repr(it) for it in made]
    assert table[1] == made[1] and table[-1] == made[1] and table[0].lat == 51.5
    assert table == made and made == table  # as a tuple of the same items, NaN yaw included
    assert table != made[::-1] and table != made[:1] and table[:1] == made[:1]
    assert pickle.loads(pickle.dumps(table)) == table and copy.copy(table) == table
    assert hash(table) == hash(ItemTable.of(made))
    with pytest.raises(AttributeError):
        table.command = table.frame  # type: ignore[misc]
    with pytest.raises(ValueError):
        table.params[0, 4] = 0.0  # the columns are read-only
    assert isinstance(table[0].params[4], float) and isinstance(table[0].command, int)

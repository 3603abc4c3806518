"""Distance-mode broadcasts: the trigger is on along the local trajectories only, and the
report's broadcast count is what the kinematic vehicle fires."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from geo.frame import LocalFrame
from mission.build.beacon import BeaconSettings, flown_corners, trigger_legs
from mission.build.items import FlightSettings
from mission.build.sorties import Limits, SortieContext, build_sorties
from mission.commands import DO_SET_CAM_TRIGG_DIST, NAV_RETURN_TO_LAUNCH, NAV_WAYPOINT
from mission.fly.sim import fly
from planning.pipeline import PlanOptions, plan
from planning.workspace import Workspace

FRAME = LocalFrame(36.0, 120.12)
AREA = shapely.box(-150, -100, 150, 100)
OBSTACLES = [shapely.box(-45, -100, -35, 55), shapely.box(60, -30, 90, 10)]
HOME = (-120.0, -80.0)
EVERY = 10.0
COUNT_TOLERANCE = 0.02  # flown vs reported broadcasts: the vehicle's arcs are not exactly ours


def test_trigger_legs_bridge_only_gaps_shorter_than_the_spacing() -> None:
    broadcast = np.array([1, 1, 0, 1, 0, 0, 1, 0], dtype=bool)
    legs = np.array([5, 5, 3, 5, 6, 6, 5, 1.0])
    on = trigger_legs(broadcast, legs, 10.0)
    assert on.tolist() == [
        True,
        True,
        True,
        True,
        False,
        False,
        True,
        False,
    ]  # 3 m bridged, 12 m not
    assert trigger_legs(broadcast, legs, 0.0).tolist() == broadcast.tolist()


def test_flown_corners_are_arcs_tangent_to_both_legs() -> None:
    pts = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [20.0, 21.0]])
    arcs = flown_corners(pts, 2.0)
    np.testing.assert_allclose(arcs[1, [0, -1]], [[18.0, 0.0], [20.0, 2.0]], atol=1e-9)
    np.testing.assert_allclose(
        np.hypot(*(arcs[1] - [18.0, 2.0]).T), 2.0
    )  # quarter circle, radius 2
    np.testing.assert_allclose(
        arcs[2, [0, -1]], [[20.0, 19.5], [20.0, 20.5]], atol=1e-9
    )  # half the short leg
    np.testing.assert_allclose(arcs[[0, 3]], np.repeat(pts[[0, 3], None], arcs.shape[1], axis=1))


@pytest.fixture(scope="module")
def sorties():
    ws = Workspace(AREA, np.array(OBSTACLES, dtype=object), source="synthetic")
    # greedy: its backtracks and transits are what the trigger must be off on (best's walk of
    # adjacent cells has few, and its time-budgeted search differs between runs)
    result = plan(ws, PlanOptions(cell_size=20.0, planner="greedy", resolution=EVERY))
    built = build_sorties(
        SortieContext(
            result.trajectory,
            ws,
            result.graph,
            FRAME,
            HOME,
            FlightSettings(),
            BeaconSettings(every=EVERY),
            Limits(120),
            firmware="ardupilot",
        )
    )
    return result.trajectory, built


def trigger_legs_of(mission) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[bool], int]:
    """The mission's legs from home through its waypoints (back home on RTL), in local metres,
    whether the trigger is on along each, and the number of trigger-on items."""
    hx, hy = FRAME.to_local(np.array([mission.home[1]]), np.array([mission.home[0]]))
    home = last = np.array([hx[0], hy[0]])
    state, legs, on, ons = False, [], [], 0
    for it in mission.items:
        if it.command in (NAV_WAYPOINT, NAV_RETURN_TO_LAUNCH):
            here = home
            if it.command == NAV_WAYPOINT:
                x, y = FRAME.to_local(np.array([it.lon]), np.array([it.lat]))
                here = np.array([x[0], y[0]])
            legs.append((last, here))
            on.append(state)
            last = here
        elif it.command == DO_SET_CAM_TRIGG_DIST:
            state = it.params[0] > 0
            ons += state
    return legs, on, ons


def test_trigger_is_on_along_local_trajectories_and_off_on_transits(sorties) -> None:
    traj, built = sorties
    assert len(built) > 1
    pts, bc = traj.points, traj.broadcast
    local_length = float(np.hypot(*np.diff(pts, axis=0)[bc].T).sum())
    on_length, runs = 0.0, 0
    for s in built:
        legs, on, ons = trigger_legs_of(s.mission)
        assert not on[0] and not on[-1]  # from home and back home: off
        on_length += sum(float(np.hypot(*(b - a))) for (a, b), o in zip(legs, on) if o)
        runs += ons
    # Every local-trajectory leg is flown with the trigger on; on top of that only the bridged
    # gaps between runs, each at most the spacing. A trigger left on across transits and
    # backtracks (the earlier behaviour) flies far more.
    cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    edges = np.diff(np.r_[0, bc.astype(int), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    gaps = cum[starts[1:]] - cum[ends[:-1]]
    bridgeable = float(gaps[gaps <= EVERY * (1 + 1e-9)].sum())
    assert local_length - 1e-6 <= on_length <= local_length + bridgeable + 1e-6
    # on / off per local trajectory (not once per sortie): on again after every gap not bridged
    assert runs >= int(np.sum(gaps > EVERY * (1 + 1e-9))) + 1


def test_reported_broadcasts_are_what_the_vehicle_fires(sorties) -> None:
    _, built = sorties
    planned = flown = 0
    for s in built:
        flight = fly(s.mission)
        planned += len(s.beacons)
        flown += len(flight.beacons)
        # every broadcast is fired on a leg flown with the trigger on (arcs: within 2 m of it)
        legs, on, _ = trigger_legs_of(s.mission)
        on_lines = shapely.multilinestrings([np.array(ab) for ab, o in zip(legs, on) if o])
        lon, lat = (
            np.array([b.lon for b in flight.beacons]),
            np.array([b.lat for b in flight.beacons]),
        )
        x, y = FRAME.to_local(lon, lat)
        assert shapely.distance(shapely.points(x, y), on_lines).max() <= 2.0
    assert planned > 50
    assert abs(flown - planned) <= math.ceil(COUNT_TOLERANCE * planned)

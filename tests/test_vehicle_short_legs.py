"""Short lanes and sharp corners: the vehicle reaches every waypoint in bounded time and flies
close to the planned legs.

Why: transect coverage packs lanes of a few metres, a lane spacing apart; a vehicle entering
such a lane at the speed of a long one overshot its turn, passed wide of the next waypoint and
flew on past it for ever (ArduPilot completes a fly-through waypoint along the track, see
mission.fly.vehicle).
"""

from __future__ import annotations

import pytest
from shapely.geometry import LineString, MultiPoint

from mission.fly.sim import fly, report
from tests.vehicle_util import LAND, TAKEOFF, WAYPOINT, local, mission, nav

ALT = 10.0
OFF_TRACK_M = 1.0  # farthest from the planned legs (a 2 m corner arc cuts 0.59 m inside)
SLOWEST_M_S = 0.5  # bounded time: no slower on average than this over the planned path


def zigzag(
    lane: float, spacing: float, lanes: int, approach: float, bend: float = 0.0
) -> list[tuple[float, float]]:
    """Out `approach` metres and back (a 180 degree turn) at full speed through a waypoint
    `spacing` metres before the first lane (`bend` metres aside: a slight corner), then `lanes`
    lanes `lane` metres long, `spacing` apart, as transects of a narrow cell are."""
    points = [(approach, 0.0), (spacing, bend)]
    for k in range(lanes):
        ends = (0.0, lane) if k % 2 == 0 else (lane, 0.0)
        points += [(-spacing * k, ends[0]), (-spacing * k, ends[1])]
    return points


CASES = {
    "mumbai: 4.7 m lanes 5 m apart after a bend": zigzag(4.7, 5.0, 6, 60.0, bend=-0.2),
    "4.7 m lanes 5 m apart": zigzag(4.7, 5.0, 6, 60.0),
    "4 m lanes 5 m apart after a bend": zigzag(4.0, 5.0, 6, 60.0, bend=0.3),
    "5 m lanes 2 m apart after a bend": zigzag(5.0, 2.0, 6, 60.0, bend=0.1),
    "hairpins: 10 m lanes 1 m apart": zigzag(10.0, 1.0, 6, 60.0),
    "lawnmower: 100 m lanes 5 m apart": zigzag(100.0, 5.0, 4, 60.0),
    "comb of 157 degree turns": [(60.0, 0.0), (5.0, -0.2)]
    + [(-1.0 * k, 5.0 if k % 2 else 0.0) for k in range(9)],
}


@pytest.mark.parametrize("wind, noise", [((0.0, 0.0), 0.0), ((3.0, -2.0), 0.3)])
@pytest.mark.parametrize("name", sorted(CASES))
def test_short_lanes_are_flown_to_the_end_close_to_their_legs(
    name: str, wind: tuple[float, float], noise: float
) -> None:
    points = CASES[name]
    items = [nav(TAKEOFF, alt=ALT)] + [nav(WAYPOINT, x, y, ALT) for x, y in points]
    m = mission(*items, nav(LAND, here=True))
    planned = LineString([(0.0, 0.0), *points])
    bound = planned.length / SLOWEST_M_S + 60.0  # plus takeoff and landing
    f = fly(m, wind=wind, gps_noise_m=noise, seed=1, max_time_s=bound)
    r = report(f)
    assert r["ended"] == "landed" and r["items_not_reached"] == []  # all of it within `bound`
    xy = local(f.lat, f.lon)
    cruising = xy[f.alt_rel > ALT - 0.5]
    worst = max(planned.distance(p) for p in MultiPoint(cruising).geoms)
    assert worst <= OFF_TRACK_M + 3.0 * noise  # the GPS error is flown too: 3 sigma of it

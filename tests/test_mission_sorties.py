"""Flight time, obstacle-free transits and the split into sorties, on a synthetic scene."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import BeaconSettings
from mission.build.items import FlightSettings
from mission.build.sorties import Limits, SortieContext, build_sorties, path_time, stop_flags
from planning.pipeline import PlanOptions, plan
from planning.transits import Transits
from planning.workspace import Workspace

FRAME = LocalFrame(36.0, 120.12)
AREA = shapely.box(-150, -100, 150, 100)
# A wall with a gap in the north, and a block: transits must go around.
OBSTACLES = [shapely.box(-45, -100, -35, 55), shapely.box(60, -30, 90, 10)]
HOME = (-120.0, -80.0)


@pytest.fixture(scope="module")
def scene():
    ws = Workspace(AREA, np.array(OBSTACLES, dtype=object), source="synthetic")
    result = plan(ws, PlanOptions(cell_size=20.0, resolution=10.0))
    return ws, result


def sorties(
    scene,
    limits: Limits,
    flight: FlightSettings | None = None,
    fence: bool = True,
    beacon: BeaconSettings | None = None,
):
    """build_sorties on the synthetic scene, beacon every 10 m unless given, ArduPilot."""
    ws, result = scene
    return build_sorties(
        SortieContext(
            result.trajectory,
            ws,
            result.graph,
            FRAME,
            HOME,
            flight or FlightSettings(),
            beacon or BeaconSettings(every=10.0),
            limits,
            "ardupilot",
            fence,
        )
    )


def test_path_time_trapezoid_and_stops() -> None:
    assert path_time(np.array([[0, 0], [100, 0]]), np.zeros(2), 5.0, 2.0) == pytest.approx(
        100 / 5 + 5 / 2
    )
    assert path_time(np.array([[0, 0], [4, 0]]), np.zeros(2), 5.0, 2.0) == pytest.approx(
        2 * math.sqrt(2)
    )
    square = np.array([[0, 0], [100, 0], [100, 100]])
    assert path_time(square, np.zeros(3), 5.0, 2.0) == pytest.approx(2 * (20 + 2.5))
    gentle = np.array([[0, 0], [100, 0], [100 + 100 * math.cos(0.1), 100 * math.sin(0.1)]])
    assert path_time(gentle, np.zeros(3), 5.0, 2.0) == pytest.approx(40 + 2.5)
    assert path_time(gentle, np.array([0, 3.0, 0]), 5.0, 2.0) == pytest.approx(2 * 22.5 + 3)
    assert stop_flags(gentle, np.zeros(3)).tolist() == [True, False, True]
    sharp = np.array([[0, 0], [10, 0], [10 + 10 * math.cos(0.6), 10 * math.sin(0.6)]])  # 34 degrees
    assert stop_flags(sharp, np.zeros(3)).tolist() == [True, True, True]


def test_transit_goes_around_the_wall(scene) -> None:
    ws, result = scene
    transits = Transits(result.graph, ws, HOME)
    target = np.array([-10.0, -90.0])  # behind the wall, near its foot
    cell = int(result.grid.cell_of(target[None, :])[0])
    path = transits.path_from_home(target, cell)
    np.testing.assert_allclose(path[[0, -1]], [HOME, target])
    legs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
    assert shapely.covers(ws.free, legs).all()
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert np.max(path[:, 1]) >= 55  # over the top of the wall
    assert 2 * (55 + 80) < length < 2 * (55 + 100) + 110  # around the wall, not through it
    assert len(path) <= 5  # pulled taut: home, two corners of the gap, target


def test_home_outside_the_area(scene) -> None:
    """Home beside the area: the way in avoids obstacles, the fence corridor covers it."""
    ws, result = scene
    transits = Transits(result.graph, ws, (-200.0, 0.0))
    path = transits.path_from_home(
        np.array([100.0, 50.0]), int(result.grid.cell_of(np.array([[100.0, 50.0]]))[0])
    )
    legs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
    assert not shapely.intersects(shapely.union_all(OBSTACLES).buffer(-1e-6), legs).any()
    assert shapely.covers(ws.free, legs[1:]).all()
    assert shapely.covers(shapely.union(ws.area, transits.corridor), legs).all()


def _flown(mission) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Local positions the vehicle flies through and the (on, off) indices of broadcasting."""
    pos, spans, on = [], [], None
    home = mission.home
    for it in mission.items:
        if it.command in (16, 22, 21, 17):
            pos.append((it.lat, it.lon))
        elif it.command == 20:
            pos.append(home[:2])
        elif it.command == 206:
            if it.params[0] > 0:
                on = len(pos) - 1
            else:
                spans.append((on, len(pos) - 1))
    lat, lon = np.array(pos).T
    return np.column_stack(FRAME.to_local(lon, lat)), spans


def _check_sorties(ws, result, sorties, limits: Limits) -> None:
    """Each sortie within the limits, every leg in C_free, and every local trajectory flown broadcasting."""
    broadcast = []
    for s in sorties:
        assert len(s.mission.items) + 1 <= limits.max_items
        assert s.time_s <= limits.endurance_s
        assert s.mission.items[0].command == 22 and s.mission.items[-1].command == 20
        xy, spans = _flown(s.mission)
        np.testing.assert_allclose(xy[[0, -1]], [HOME, HOME], atol=1e-6)
        legs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        assert shapely.covers(ws.free.buffer(1e-6), legs).all()
        assert s.time_s > float(np.hypot(*np.diff(xy, axis=0).T).sum()) / 5.0
        broadcast += [legs[a:b] for a, b in spans]
    flown = shapely.union_all(np.concatenate(broadcast)).buffer(1e-3)
    t = result.trajectory
    wanted = shapely.linestrings(np.stack([t.points[:-1], t.points[1:]], axis=1))[t.broadcast]
    assert shapely.covers(flown, wanted).all()


def test_split_by_items_covers_every_local_trajectory(scene) -> None:
    ws, result = scene
    limits = Limits(max_items=60)
    split = sorties(scene, limits)
    assert len(split) >= 3
    _check_sorties(ws, result, split, limits)


def test_split_by_endurance_counts_transits(scene) -> None:
    ws, result = scene
    limits = Limits(max_items=2000, endurance_min=8.0)
    flight = FlightSettings(speed=8.0)
    split = sorties(scene, limits, flight)
    assert len(split) >= 2 and all(s.transit_m > 0 for s in split[1:])
    _check_sorties(ws, result, split, limits)
    single = sorties(scene, Limits(max_items=2000), flight)
    assert len(single) == 1 and single[0].time_s > limits.endurance_s == 8 * 60.0


def test_limits_too_small_for_one_leg(scene) -> None:
    with pytest.raises(
        InputError, match="limits.max_items 650 / limits.endurance_min 0.5: no sortie can fly"
    ):
        sorties(scene, Limits(max_items=650, endurance_min=0.5))
    with pytest.raises(InputError, match=r"^limits.max_items 5: a sortie needs at least 8 items$"):
        Limits(max_items=5).check()
    with pytest.raises(InputError, match=r"^limits.endurance_min 0: must be > 0"):
        Limits(endurance_min=0.0).check()


def test_unresolved_defaults_are_refused(scene) -> None:
    """build_sorties applies no default: plan_mission does (tests/test_library.py)."""
    ws, result = scene
    args = (result.trajectory, ws, result.graph, FRAME, HOME, FlightSettings())
    with pytest.raises(ValueError, match="limits.max_items"):
        build_sorties(SortieContext(*args, BeaconSettings(every=10.0), Limits(), "ardupilot"))
    with pytest.raises(ValueError, match="beacon.every"):
        build_sorties(SortieContext(*args, BeaconSettings(), Limits(650), "ardupilot"))


def test_no_fence_and_fence_polygons(scene) -> None:
    fenced = sorties(scene, Limits(2000))[0].mission
    assert [p.inclusion for p in fenced.fence] == [True, False, False]
    assert len(fenced.fence[0].vertices) == 4  # the ring is written open, as QGC does
    assert sorties(scene, Limits(2000), fence=False)[0].mission.fence == ()


def test_split_works_however_many_cells_lie_on_the_way_home() -> None:
    """A 600 m corridor at 2 m cells: the far end is 290 cells from home, far more than a sortie's
    30 items, yet the straight way home is one leg; every sortie fits and the route is covered."""
    area, home = shapely.box(-300, -10, 300, 10), (-298.0, 0.0)
    ws = Workspace(area, np.array([], dtype=object), home=home, source="corridor")
    result = plan(ws, PlanOptions(cell_size=2.0, resolution=2.0))
    limits = Limits(max_items=30)
    ctx = SortieContext(
        result.trajectory,
        ws,
        result.graph,
        FRAME,
        home,
        FlightSettings(),
        BeaconSettings(mode="none"),
        limits,
        "ardupilot",
        False,
    )
    hops = Transits(result.graph, ws, home).bounds(
        result.trajectory.cells, result.trajectory.points
    )[1]
    assert hops.max() > 5 * limits.max_items  # the graph's bound alone could split nothing
    split = build_sorties(ctx)
    assert len(split) > 1
    for s in split:
        assert len(s.mission.items) + 1 <= limits.max_items  # ArduPilot stores home as item 0
    reached = np.vstack([s.path for s in split])
    assert reached[:, 0].max() > 290  # the far end is flown


@pytest.mark.parametrize("pooled", [False, True])
@pytest.mark.parametrize("mode", ["distance", "points"])
def test_sorties_drafted_in_batches_are_the_same(scene, monkeypatch, mode, pooled) -> None:
    """Drafting a few sorties at a time (memory), here or in worker processes, changes nothing:
    items, paths, beacons, and the virtual beacons' numbers carried from one batch to the next."""
    import mission.build.sorties as built
    import mission.pool

    # "script" carries each virtual beacon's number (p2): it must run on across batches
    beacon = BeaconSettings(mode=mode, every=10.0, command="script")
    whole = sorties(scene, Limits(max_items=60), fence=False, beacon=beacon)
    monkeypatch.setattr(built, "_DRAFT_BATCH", 2)
    if pooled:
        monkeypatch.setattr(mission.pool, "MIN_BATCHES", 1)
        monkeypatch.setattr(mission.pool, "cores", lambda: 2)
        monkeypatch.setattr(mission.pool, "can_fork", lambda: True)  # pytest-xdist runs threads
    batched = sorties(scene, Limits(max_items=60), fence=False, beacon=beacon)
    assert len(whole) > 4  # several batches of 2
    for a, b in zip(whole, batched, strict=True):
        assert a.mission == b.mission
        assert np.array_equal(a.path, b.path) and np.array_equal(a.beacons, b.beacons)

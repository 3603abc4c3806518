"""Transits, flight time and sorties: a Route cut into missions that one battery and one mission
store can fly.

Every sortie takes off from home, flies the shortest obstacle-free way to where the previous one
stopped (the connectivity graph's shortest path between empty cells, then pulled taut inside
C_free), continues the route, and flies the same kind of path back before RTL. Limits are
checked with upper bounds (graph distances, one stop per transit vertex) and, where a bound is
over, with the string-pulled way home the sortie will fly, so a sortie accepted by the split is
always within them once its real transits are built, however many cells lie on its way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import (
    BeaconSettings,
    batch_run_trigger_positions,
    beacon_item,
    check_beacon,
    trigger_distance,
    trigger_legs,
)
from mission.build.fence import (
    Fence,
    fence_polygons,
    fits,
    sortie_fence,
    sortie_fences,
    sortie_room,
    whole_fence,
)
from mission.build.items import FlightSettings, Route, Stops, build_route, mission_items
from mission.firmware import FIRMWARES
from mission.fly.dynamics import VehicleParams
from mission.model import FencePolygon, Mission
from mission.pool import batches, map_batches
from planning.clearance import cut_turns
from planning.graph import ConnectivityGraph
from planning.trajectory import Trajectory, true_runs
from planning.transits import Transits
from planning.workspace import Workspace

TURN_STOP_DEG = 30.0  # the vehicle stops at every turn sharper than this
CLIMB_M_S = 2.5  # ArduPilot WPNAV_SPEED_UP default
DESCENT_M_S = 1.5  # ArduPilot WPNAV_SPEED_DN default
DEFAULT_MAX_ITEMS = {name: fw.mission_capacity for name, fw in FIRMWARES.items()}
# A waypoint without hold time is passed on an arc from WPNAV_RADIUS before the corner to
# WPNAV_RADIUS after it (mission/fly/vehicle.py); where that arc would leave C_free the waypoint
# gets a hold, and the vehicle stops on it. ArduPilot keeps NAV_WAYPOINT's hold in whole seconds
# (AP_Mission.h: Mission_Command.p1 is a uint16_t, "delay at waypoint in seconds"): 1 s.
CORNER_RADIUS_M = 2.0
CORNER_HOLD_S = 1.0


@dataclass(frozen=True)
class Limits:
    """What one sortie may use: mission items (home included on ArduPilot) and flight time.

    max_items None is the firmware's mission store (DEFAULT_MAX_ITEMS), which
    mission.plan.plan_mission fills in. Errors name the field as `limits.<field>`.
    """

    max_items: int | None = None
    endurance_min: float = math.inf  # flight time per battery
    acceleration: float = 2.0  # m/s^2, for the flight-time estimate

    @property
    def endurance_s(self) -> float:
        return self.endurance_min * 60.0

    def check(self) -> None:
        if self.max_items is not None and self.max_items < 8:
            raise InputError(f"limits.max_items {self.max_items}: a sortie needs at least 8 items")
        if not self.endurance_min > 0:
            raise InputError(f"limits.endurance_min {self.endurance_min:g}: must be > 0 minutes")
        if not self.acceleration > 0:
            raise InputError(f"limits.acceleration {self.acceleration:g}: must be > 0 m/s^2")


@dataclass(frozen=True)
class SortieContext:
    """One plan's geometry and mission settings, every default applied (mission.plan does it).

    The only input of build_sorties: a trajectory planned on `workspace` / `graph`, flown from
    `home` (local metres) under `flight`, `beacon` and `limits`, written for `firmware`.
    """

    trajectory: Trajectory
    workspace: Workspace
    graph: ConnectivityGraph
    frame: LocalFrame
    home: tuple[float, float]
    flight: FlightSettings
    beacon: BeaconSettings  # distance mode: `every` set (plan_mission: the resolution)
    limits: Limits  # `max_items` set (plan_mission: the firmware's mission store)
    firmware: str
    fence: bool = True
    route: Route | None = None  # already built (planned beacon points): flown instead of trajectory

    @property
    def max_items(self) -> int:
        if self.limits.max_items is None:
            raise ValueError("limits.max_items unset: plan_mission sets the firmware's store")
        return self.limits.max_items

    def uploaded_count(self, items: int) -> int:
        """Items the vehicle stores for `items` mission items (the firmware decides home's slot)."""
        return FIRMWARES[self.firmware].uploaded_count(items)


def _leg_time(length: np.ndarray, speed: float, accel: float) -> np.ndarray:
    """Stop-to-stop time of a trapezoidal (or, if too short, triangular) speed profile."""
    length = np.asarray(length, dtype=float)
    cruise = length >= speed * speed / accel
    triangle = 2.0 * np.sqrt(np.maximum(length, 0.0) / accel)
    return np.where(cruise, length / speed + speed / accel, triangle)


def stop_flags(points: np.ndarray, holds: np.ndarray) -> np.ndarray:
    """Where the vehicle comes to rest: both ends, turns sharper than 30 degrees, holds."""
    stops = np.asarray(holds, dtype=float) > 0
    stops[[0, -1]] = True
    if len(points) > 2:
        d = np.diff(points, axis=0)
        cos = np.einsum("ij,ij->i", d[:-1], d[1:]) / np.maximum(
            np.hypot(*d[:-1].T) * np.hypot(*d[1:].T), 1e-12
        )
        stops[1:-1] |= cos < math.cos(math.radians(TURN_STOP_DEG))
    return stops


def path_time(points: np.ndarray, holds: np.ndarray, speed: float, accel: float) -> float:
    """Horizontal flight time along a polyline, holds included."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return float(np.sum(holds))
    stops = np.flatnonzero(stop_flags(points, holds))
    cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(points, axis=0).T))]
    return float(_leg_time(np.diff(cum[stops]), speed, accel).sum() + np.sum(holds))


def corner_holds(
    points: np.ndarray, free: shapely.Geometry, cut: np.ndarray | None = None
) -> np.ndarray:
    """Per point: the hold that stops the vehicle where a rounded turn would cut into the
    clearance (`cut`, if already tested: planning.clearance.cut_turns), else 0.

    Short legs into sharp turns need no stop of their own: ArduPilot plans every leg's S-curve to
    end at rest on its waypoint and starts the next leg only inside that braking, with the turn's
    middle within WPNAV_RADIUS of the corner (libraries/AP_Math/SCurve.cpp, add_segments and
    advance_target_along_track), and PX4 caps the speed towards a waypoint by what brakes to the
    turn speed there (src/lib/mathlib/math/TrajMath.hpp, computeXYSpeedFromWaypoints); the
    kinematic vehicle does the same (mission.fly.dynamics corner)."""
    cut = cut_turns(points, free, CORNER_RADIUS_M) if cut is None else cut
    return np.where(cut, CORNER_HOLD_S, 0.0)


def vertical_time(altitude: float, lands: bool) -> float:
    """Takeoff climb, plus the descent when the sortie ends on the ground."""
    return altitude / CLIMB_M_S + (altitude / DESCENT_M_S if lands else 0.0)


@dataclass(frozen=True)
class Slice:
    """Route points first..last flown by one sortie."""

    first: int
    last: int
    final: bool


def split(
    route: Route,
    transits: Transits,
    ctx: SortieContext,
    point_items: np.ndarray,
    holds: np.ndarray,
    fixed_items: int,
    broadcast_items: int,
) -> list[Slice]:
    """Cut the route greedily into slices whose sorties stay within the limits.

    fixed_items: items every sortie has (takeoff, speed, end, home on ArduPilot);
    broadcast_items: items a sortie adds if it broadcasts (trigger on / off).

    Each sortie ends at the farthest route point from which it still gets home within the limits.
    The forward figures of every candidate end are numpy arrays over at most max_items points
    (every point costs an item); the way home is bounded first by the graph's bound and only
    where that is over by the string-pulled way the sortie will fly (Transits.path_from_home),
    which does not grow with the number of cells on the way: so any area size splits.
    """
    f = _Forward(route, ctx, point_items, holds)
    out_len, out_hops = transits.bounds(route.cells, route.points)
    m, max_items, endurance_s = len(route), ctx.max_items, ctx.limits.endurance_s
    slices: list[Slice] = []

    def fits(items: np.ndarray, time_s: np.ndarray) -> np.ndarray:
        return (items <= max_items) & (time_s <= endurance_s)

    s = 0
    while s < m - 1:
        way_in = transits.path_from_home(route.points[s], int(route.cells[s]))
        # A resumed sortie re-flies point s, whose beacon the previous sortie already fired.
        items0 = fixed_items + max(len(way_in) - 2, 0) + (int(point_items[0]) if s == 0 else 1)
        time0 = path_time(way_in, corner_holds(way_in, transits.free), f.v, f.a)
        time0 += holds[0] if s == 0 else CORNER_HOLD_S  # a resumed sortie may stop at s
        e = np.arange(s + 1, min(m, s + 1 + max_items))
        items, time_s = f.ahead(s, e, items0, time0, broadcast_items)
        home = f.homes(e)  # the end needs a way home
        bound_ok = fits(items + out_hops[e], time_s + f.home_time(out_len[e], out_hops[e]))
        bound_ok |= ~home & fits(items, time_s)
        ok_ahead = fits(items, time_s + np.where(home, f.home_time(0.0, 0), 0.0))
        best, why = -1, _over(items[0], max_items)
        k = int(np.flatnonzero(ok_ahead)[-1]) if ok_ahead.any() else -1
        while k >= 0 and best < 0:  # ok_ahead only falls along e: try the farthest first
            if bound_ok[k]:
                best = int(e[k])
                break
            way = transits.path_from_home(route.points[e[k]], int(route.cells[e[k]]))
            hops, length = _hops_length(way)
            need = items[k] + hops
            if fits(need, time_s[k] + f.home_time(length, hops)):
                best = int(e[k])
                break
            why = _over(need, max_items) if k == 0 else why
            # Each point dropped saves an item; a bound that fits below is as good an end.
            below = np.flatnonzero(bound_ok[:k])
            k_next = k - max(1, int(need - max_items))
            k = max(k_next, int(below[-1])) if len(below) else k_next
        if best < 0:
            raise InputError(
                f"limits.max_items {max_items} / limits.endurance_min "
                f"{ctx.limits.endurance_min:g}: no sortie can fly from home to route point {s}, "
                f"one more leg and back ({why} over)"
            )
        slices.append(Slice(s, best, best == m - 1))
        s = best
    return slices


def _over(items: float, max_items: int) -> str:
    return "items" if items > max_items else "flight time"


def _hops_length(path: np.ndarray) -> tuple[int, float]:
    """Waypoints and length of a way home (its ends are home and the route point)."""
    return max(len(path) - 2, 0), _length(path)


class _Forward:
    """A sortie's figures from its first route point s to each candidate end e, as arrays:
    items so far, and flight time with a stop-to-stop speed profile (holds included)."""

    def __init__(
        self, route: Route, ctx: SortieContext, point_items: np.ndarray, holds: np.ndarray
    ) -> None:
        flight = ctx.flight
        self.v, self.a, self.flight, self.holds = (
            flight.speed,
            ctx.limits.acceleration,
            flight,
            holds,
        )
        self.m = len(route)
        self.cum = np.r_[0.0, np.cumsum(route.leg_lengths)]
        self.items = np.cumsum(point_items)
        self.broadcast = np.r_[0, np.cumsum(route.broadcast)]
        self.stop_ids = np.flatnonzero(stop_flags(route.points, holds))
        seg = _leg_time(np.diff(self.cum[self.stop_ids]), self.v, self.a)
        self.stop_time = np.r_[0.0, np.cumsum(seg + holds[self.stop_ids[1:]])]
        self.lands = flight.end in ("rtl", "land")

    def homes(self, e: np.ndarray) -> np.ndarray:
        """Which ends fly home (all but the last point when the mission ends otherwise)."""
        return (e != self.m - 1) | (self.flight.end == "rtl")

    def home_time(self, length: np.ndarray | float, hops: np.ndarray | int) -> np.ndarray:
        """The way home: `hops` waypoints, each leg at most L/v + v/a + a corner hold."""
        return np.asarray(length) / self.v + (np.asarray(hops) + 1) * (
            self.v / self.a + CORNER_HOLD_S
        )

    def ahead(
        self, s: int, e: np.ndarray, items0: int, time0: float, broadcast_items: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Items and time of the sortie s..e for each e, without the way home."""
        ids, cum, v, a = self.stop_ids, self.cum, self.v, self.a
        first = int(ids[np.searchsorted(ids, s, side="right")])  # the first stop after s
        k = np.searchsorted(ids, e, side="left") - 1  # the last stop before e
        q = np.where(ids[k] > s, ids[k], s)
        to_first = float(_leg_time(cum[first] - cum[s], v, a)) + self.holds[first]
        kf = np.searchsorted(ids, first)
        done = np.where(q > s, to_first + self.stop_time[k] - self.stop_time[kf], 0.0)
        time_s = time0 + done + _leg_time(cum[e] - cum[q], v, a) + self.holds[e]
        lands = np.where(self.homes(e), self.lands, self.flight.end == "land")
        alt = self.flight.altitude
        time_s = time_s + np.where(lands, vertical_time(alt, True), vertical_time(alt, False))
        items = items0 + self.items[e] - self.items[s]
        items = items + broadcast_items * (self.broadcast[e] - self.broadcast[s] > 0)
        return items, time_s


# --- sorties as missions ---------------------------------------------------------------------


@dataclass(frozen=True)
class Sortie:
    """One mission of a split plan and the figures the report gives for it."""

    mission: Mission
    path: np.ndarray  # local metres, home -> ... (-> home for RTL): the whole horizontal path
    transit_m: float
    time_s: float
    beacons: np.ndarray  # (k, 2) local metres where the beacon fires

    @property
    def length_m(self) -> float:
        return _length(self.path)


@dataclass(frozen=True)
class _Draft:
    """A sortie before its distance-mode broadcasts are placed (they are placed for all
    sorties at once: beacon.batch_run_trigger_positions)."""

    stops: Stops
    flown: np.ndarray  # home, then the stops
    runs: np.ndarray  # (k, 2) first, last stop of each run flown with the trigger on
    end: str
    transit_m: float
    beacons: np.ndarray  # points mode: the virtual beacons fired


# Sorties drafted at once: the trigger walk's lockstep pays off from a few dozen polylines, and
# batches are what mission.pool hands its workers (the 4 km plan's 949 sorties make 15).
_DRAFT_BATCH = 64


@dataclass(frozen=True)
class _Builder:
    """What every sortie of one plan shares, and how slices of the route become sorties."""

    ctx: SortieContext
    route: Route
    transits: Transits
    fires: np.ndarray  # route points where a virtual beacon fires (beacon mode `points`)
    trigger_on: np.ndarray  # route legs flown with the distance trigger on (beacon mode `distance`)
    fence: tuple[FencePolygon, ...]
    cut: np.ndarray  # route points whose rounded turn would leave C_free (cut_turns)

    def _way_home(self, i: int) -> np.ndarray:
        return self.transits.path_from_home(self.route.points[i], int(self.route.cells[i]))

    def _cut(self, flown: np.ndarray, way_in: int, sl: Slice) -> np.ndarray:
        """cut_turns of a sortie's flown points (home, `way_in` transit points, the slice, the
        way out): the inner points of the slice turn as on the route (tested once for all
        sorties), so only home, the transits and the slice's two ends are tested here."""
        lo, hi = 1 + way_in, 1 + way_in + sl.last - sl.first  # the slice's ends in `flown`
        inner = np.arange(1, len(flown) - 1)
        todo = inner[(inner <= lo) | (inner >= hi)]
        cut = cut_turns(flown, self.transits.free, CORNER_RADIUS_M, todo)
        cut[lo + 1 : hi] = self.cut[sl.first + 1 : sl.last]
        return cut

    def sortie(self, sl: Slice, fired_before: int) -> Sortie:
        """One slice's sortie (a half of a sortie whose own fence does not fit)."""
        return self.sorties([sl], fired_before)[0]

    def sorties(self, slices: list[Slice], fired_before: int) -> list[Sortie]:
        """The sorties of consecutive slices, the first after `fired_before` virtual beacons:
        _DRAFT_BATCH at a time, as the drafts and their trigger walk hold several arrays per
        route point (3.3 GB at 10^6 cells when all 5,998 sorties were drafted at once), each
        batch on its own (mission.pool: in worker processes when there are many)."""
        fired = np.array([int(self._fires(sl).sum()) for sl in slices], dtype=np.int64)
        before = (fired_before + np.cumsum(fired) - fired).tolist()
        work = batches(list(zip(slices, before)), _DRAFT_BATCH)
        return [s for done in map_batches(_draft_batch, work, (self,)) for s in done]

    def _fires(self, sl: Slice) -> np.ndarray:
        """Which points of the slice fire a virtual beacon: a resumed sortie re-flies its first
        point, whose beacon the previous one fired."""
        fire = self.fires[sl.first : sl.last + 1].copy()
        fire[0] &= sl.first == 0
        return fire

    def _finish_all(self, drafts: list[_Draft]) -> list[Sortie]:
        """The sorties of drafts, their distance-mode broadcasts placed in one lockstep walk."""
        beacons = [d.beacons for d in drafts]
        if self.ctx.beacon.mode == "distance":
            # As flown from takeoff over home; the end item (RTL, land, loiter) is not flown through.
            radius = VehicleParams().acceptance_radius
            paths = [(d.flown, d.runs + 1) for d in drafts]
            beacons = batch_run_trigger_positions(paths, self.ctx.beacon.every, radius)
        return [self._finish(d, b) for d, b in zip(drafts, beacons)]

    def _draft(self, sl: Slice, fired_before: int) -> _Draft:
        """A slice's stops: way in, the slice (virtual beacons or trigger on / off), way out."""
        beacon, end = self.ctx.beacon, self.ctx.flight.end if sl.final else "rtl"
        way_in = self._way_home(sl.first)
        way_out = self._way_home(sl.last)[::-1] if end == "rtl" else np.zeros((0, 2))
        points = self.route.points[sl.first : sl.last + 1]
        offset = len(way_in[1:-1])  # stops[offset] is route point sl.first
        xy = np.vstack([way_in[1:-1], points, way_out[1:-1]])
        fire = self._fires(sl)
        at = np.flatnonzero(fire) + offset
        then = {int(k): (beacon_item(beacon, fired_before + n),) for n, k in enumerate(at)}
        runs = np.zeros((0, 2), dtype=np.int64)
        if beacon.mode == "distance":
            # On at the start of each run of the slice, off at its end: never on a transit.
            runs = true_runs(self.trigger_on[sl.first : sl.last]) + offset  # stop indices
            on, off = trigger_distance(beacon.every, True), trigger_distance(0.0)
            then |= {int(k): (on,) for k in runs[:, 0]} | {int(k) + 1: (off,) for k in runs[:, 1]}
        flown = np.vstack([self.transits.home, xy])
        cut = corner_holds(flown, self.transits.free, self._cut(flown, offset, sl))[1:]
        holds = np.zeros(len(xy))
        holds[offset : offset + len(points)] = beacon.hold * fire
        stops = Stops(xy, np.maximum(holds, cut), then)
        return _Draft(stops, flown, runs, end, _length(way_in) + _length(way_out), points[fire])

    def _finish(self, draft: _Draft, beacons: np.ndarray) -> Sortie:
        """The mission of a draft, its whole path and flight time."""
        flight, ctx, home, end = self.ctx.flight, self.ctx, self.transits.home, draft.end
        path = np.vstack([draft.flown, home]) if end == "rtl" else draft.flown
        holds = np.r_[0.0, draft.stops.hold, [0.0] * (end == "rtl")]
        time_s = path_time(path, holds, flight.speed, ctx.limits.acceleration)
        time_s += vertical_time(flight.altitude, end in ("rtl", "land"))
        lon, lat = ctx.frame.to_wgs84(home[:1], home[1:])
        mission = Mission(
            items=mission_items(
                draft.stops, tuple(home.tolist()), ctx.frame, flight, end, ctx.firmware
            ),
            home=(float(lat[0]), float(lon[0]), 0.0),
            firmware=ctx.firmware,
            cruise_speed=flight.speed,
            hover_speed=flight.speed,
            fence=self.fence,
            source=ctx.workspace.source,
        )
        return Sortie(mission, path, draft.transit_m, time_s, beacons)


def _draft_batch(builder: _Builder, batch: list[tuple[Slice, int]]) -> list[Sortie]:
    """The sorties of a batch of (slice, virtual beacons fired before it)."""
    return builder._finish_all([builder._draft(sl, fired) for sl, fired in batch])


def check_settings(
    flight: FlightSettings, beacon: BeaconSettings, limits: Limits, firmware: str
) -> None:
    """Refuse settings no mission can be built with, naming the field (before any planning)."""
    if firmware not in FIRMWARES:
        raise InputError(f"firmware {firmware!r}: expected one of {', '.join(FIRMWARES)}")
    flight.check()
    limits.check()
    check_beacon(beacon, firmware)


def build_sorties(ctx: SortieContext) -> list[Sortie]:
    """The whole chain after planning: route, split, transits, items, fence, figures."""
    beacon, ws = ctx.beacon, ctx.workspace
    check_settings(ctx.flight, beacon, ctx.limits, ctx.firmware)
    if beacon.mode == "distance" and beacon.every is None:
        raise ValueError("beacon.every unset: distance mode needs the trigger spacing")
    route = ctx.route
    if route is None:
        route = build_route(ctx.trajectory, beacon, ctx.flight.simplify_tolerance, ws.free)
    transits = Transits(ctx.graph, ws, ctx.home)
    fires = route.beacon & (beacon.mode == "points")
    cut = cut_turns(route.points, ws.free, CORNER_RADIUS_M)
    holds = np.maximum(np.where(fires, beacon.hold, 0.0), corner_holds(route.points, ws.free, cut))
    on = np.zeros(len(route) - 1, dtype=bool)
    if beacon.mode == "distance":
        on = trigger_legs(route.broadcast, route.leg_lengths, beacon.every)
    switches = np.diff(np.r_[0, on.astype(np.int8), 0]) != 0  # a trigger on / off item here
    slices = split(  # a slice cut inside a run needs its own on / off: count the trigger's legs
        replace(route, broadcast=on),
        transits,
        ctx,
        point_items=1 + fires.astype(int) + switches,
        holds=holds,
        fixed_items=ctx.uploaded_count(3),
        broadcast_items=2 if beacon.mode == "distance" else 0,  # on / off where a cut ends a run
    )
    builder = _Builder(ctx, route, transits, fires, on, (), cut)
    sorties = builder.sorties(slices, 0)
    if not ctx.fence:
        return sorties
    try:
        fence = whole_fence(ws, ctx.firmware, [s.path for s in sorties], transits.corridor)
    except InputError:
        if ws.clearance <= 0:  # no margin for a fence of its own round each sortie's path
            raise
        return _fenced_apart(builder, dict(zip(slices, sorties)))
    polygons = fence_polygons(fence, ctx.frame)
    return [replace(s, mission=replace(s.mission, fence=polygons)) for s in sorties]


def _fenced_apart(builder: _Builder, built: dict[Slice, Sortie]) -> list[Sortie]:
    """Every sortie with a fence of its own (mission.build.fence.sortie_fences, all built sorties
    at once), where one fence for the whole area cannot fit the storage. A sortie whose fence
    still does not fit is flown as two, split at its middle route point: a shorter sortie flies
    round fewer blocks."""
    ctx, ws = builder.ctx, builder.ctx.workspace
    room = sortie_room(ws, builder.transits.corridor)
    paths = [s.path for s in built.values()]
    first = dict(zip(built, sortie_fences(paths, room, ws.obstacles, ws.clearance)))
    queue, done, fired = list(built), [], 0
    while queue:
        sl = queue.pop(0)
        sortie = built.get(sl) or builder.sortie(sl, fired)
        fence = (
            first.pop(sl)
            if sl in first
            else sortie_fence(sortie.path, room, ws.obstacles, ws.clearance)
        )
        if fence is None or not fits(fence, ctx.firmware):
            if sl.last - sl.first < 2:
                raise InputError(_unfit(ws.source, len(done) + 1, fence, ctx.firmware))
            mid = (sl.first + sl.last) // 2
            queue[:0] = [Slice(sl.first, mid, False), Slice(mid, sl.last, sl.final)]
            continue
        polygons = fence_polygons(fence, ctx.frame)
        done.append(replace(sortie, mission=replace(sortie.mission, fence=polygons)))
        fired += len(sortie.beacons) if ctx.beacon.mode == "points" else 0
    return done


def _unfit(source: str, k: int, fence: Fence | None, firmware: str) -> str:
    """One line: why sortie k has no fence that fits."""
    if fence is None:
        return (
            f"{source}: sortie {k} flies within the clearance of an obstacle or the area "
            f"boundary, so no geofence keeps a margin from it; use --no-fence"
        )
    capacity = FIRMWARES[firmware].fence_storage
    polygons = len(fence.inclusion) + len(fence.exclusion)
    return (
        f"{source}: the geofence of sortie {k} needs {fence.vertices} vertices in {polygons} "
        f"polygons (storage for {fence.cost(capacity):g}) but the autopilot stores "
        f"{capacity.vertices:g}; use --no-fence"
    )


def _length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0

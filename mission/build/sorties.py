"""Transits, flight time and sorties: a Route cut into missions that one battery and one mission
store can fly.

Every sortie takes off from home, flies the shortest obstacle-free way to where the previous one
stopped (the connectivity graph's shortest path between empty cells, then pulled taut inside
C_free), continues the route, and flies the same kind of path back before RTL. Limits are
checked with upper bounds (graph distances, one stop per transit vertex), so a sortie accepted
by the split is always within them once its real transits are built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import (
    BeaconSettings,
    beacon_item,
    check_beacon,
    trigger_distance,
    trigger_positions,
)
from mission.build.items import FlightSettings, Route, Stop, build_route, mission_items
from mission.model import FencePolygon, Mission
from planning.graph import ConnectivityGraph
from planning.transits import Transits
from planning.trajectory import Trajectory
from planning.workspace import Workspace

TURN_STOP_DEG = 30.0  # the vehicle stops at every turn sharper than this
CLIMB_M_S = 2.5  # ArduPilot WPNAV_SPEED_UP default
DESCENT_M_S = 1.5  # ArduPilot WPNAV_SPEED_DN default
DEFAULT_MAX_ITEMS = {"ardupilot": 650, "px4": 2000}


@dataclass(frozen=True)
class Limits:
    """What one sortie may use: mission items (home included on ArduPilot) and flight time."""

    max_items: int
    endurance_s: float = math.inf
    acceleration: float = 2.0  # m/s^2

    def check(self) -> None:
        if self.max_items < 8:
            raise InputError(f"--max-items {self.max_items}: a sortie needs at least 8 items")
        if not self.endurance_s > 0:
            raise InputError("--endurance: must be > 0 minutes")
        if not self.acceleration > 0:
            raise InputError(f"--acceleration {self.acceleration:g}: must be > 0 m/s^2")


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
    flight: FlightSettings,
    limits: Limits,
    point_items: np.ndarray,
    holds: np.ndarray,
    fixed_items: int,
    broadcast_items: int,
) -> list[Slice]:
    """Cut the route greedily into slices whose sorties stay within the limits.

    fixed_items: items every sortie has (takeoff, speed, end, home on ArduPilot);
    broadcast_items: items a sortie adds if it broadcasts (trigger on / off).
    """
    v, a = flight.speed, limits.acceleration
    stops = stop_flags(route.points, holds)
    legs = route.leg_lengths
    out_len, out_hops = transits.bounds(route.cells, route.points)
    m = len(route)
    lands = flight.end in ("rtl", "land")
    slices: list[Slice] = []
    s = 0
    while s < m - 1:
        way_in = transits.path_from_home(route.points[s], int(route.cells[s]))
        # A resumed sortie re-flies point s, whose beacon the previous sortie already fired.
        items = fixed_items + max(len(way_in) - 2, 0) + (int(point_items[0]) if s == 0 else 1)
        done_time = path_time(way_in, np.zeros(len(way_in)), v, a) + (holds[0] if s == 0 else 0.0)
        open_len, broadcasts, best, why = 0.0, False, -1, ""
        for e in range(s + 1, m):
            open_len += legs[e - 1]
            items += int(point_items[e])
            broadcasts = broadcasts or bool(route.broadcast[e - 1])
            route_time = done_time + float(_leg_time(open_len, v, a)) + float(holds[e])
            total_items = items + (broadcast_items if broadcasts else 0)
            if e == m - 1 and flight.end != "rtl":
                total_time = route_time + vertical_time(flight.altitude, flight.end == "land")
            else:  # the way home: at most out_hops waypoints, each leg at most L/v + v/a
                total_items += int(out_hops[e])
                total_time = route_time + out_len[e] / v + (out_hops[e] + 1) * v / a
                total_time += vertical_time(flight.altitude, lands)
            if total_items > limits.max_items or total_time > limits.endurance_s:
                why = "items" if total_items > limits.max_items else "flight time"
                break
            best = e
            if stops[e]:
                done_time, open_len = route_time, 0.0
        if best < 0:
            raise InputError(
                f"--max-items {limits.max_items} / --endurance {limits.endurance_s / 60:g} min: no "
                f"sortie can fly from home to route point {s}, one more leg and back ({why} over)"
            )
        slices.append(Slice(s, best, best == m - 1))
        s = best
    return slices


# --- sorties as missions ---------------------------------------------------------------------


def fence_polygons(
    ws: Workspace, frame: LocalFrame, corridor: shapely.Geometry | None = None
) -> tuple[FencePolygon, ...]:
    """The area as inclusion polygon(s), every obstacle that touches it as an exclusion polygon.

    An outside home's corridor is merged into the area's polygon: ArduPilot breaches outside any
    one inclusion polygon (AC_PolyFence_loader::breached, intersection unless FENCE_OPTIONS bit 1).
    """

    def ring(polygon: shapely.Geometry, inclusion: bool) -> FencePolygon:
        lon, lat = frame.to_wgs84(*np.asarray(polygon.exterior.coords)[:-1].T)  # QGC rings are open
        return FencePolygon(tuple(zip(lat.tolist(), lon.tolist())), inclusion)

    inside = ws.area if corridor is None else shapely.union(ws.area, corridor)
    areas = getattr(inside, "geoms", [inside])
    near = [o for o in ws.obstacles if shapely.intersects(o, inside)]
    return tuple([ring(a, True) for a in areas] + [ring(o, False) for o in near])


@dataclass(frozen=True)
class Sortie:
    """One mission of a split plan and the figures the report gives for it."""

    mission: Mission
    path: np.ndarray  # local metres, home -> ... (-> home for RTL): the whole horizontal path
    transit_m: float
    time_s: float
    beacons: np.ndarray  # (k, 2) local metres where the beacon fires


def _stops(points: np.ndarray) -> list[Stop]:
    return [Stop((float(x), float(y))) for x, y in points]


@dataclass(frozen=True)
class _Builder:
    """What every sortie of one plan shares, and how one slice of the route becomes a sortie."""

    route: Route
    transits: Transits
    fires: np.ndarray  # route points where a virtual beacon fires (--beacon points)
    frame: LocalFrame
    flight: FlightSettings
    beacon: BeaconSettings
    limits: Limits
    fence: tuple[FencePolygon, ...]
    source: str

    def _way_home(self, i: int) -> np.ndarray:
        return self.transits.path_from_home(self.route.points[i], int(self.route.cells[i]))

    def sortie(self, sl: Slice, fired_before: int) -> Sortie:
        route, beacon = self.route, self.beacon
        way_in = self._way_home(sl.first)
        stops = _stops(way_in[1:-1])
        offset = len(stops) - sl.first  # stops[offset + i] is route point i
        for i in range(sl.first, sl.last + 1):
            # A resumed sortie re-flies its first point, whose beacon the previous one fired.
            fire = bool(self.fires[i]) and (i > sl.first or sl.first == 0)
            then = (beacon_item(beacon, fired_before),) if fire else ()
            fired_before += fire
            x, y = route.points[i]
            stops.append(Stop((float(x), float(y)), beacon.hold * fire, then))
        beacons = np.array([s.xy for s in stops if s.then]).reshape(-1, 2)
        legs = np.flatnonzero(route.broadcast[sl.first : sl.last]) + sl.first
        if beacon.mode == "distance" and len(legs):
            on, off = offset + legs[0], offset + legs[-1] + 1
            stops[on] = Stop(stops[on].xy, 0.0, (trigger_distance(beacon.every, now=True),))
            stops[off] = Stop(stops[off].xy, 0.0, (trigger_distance(0.0),))
            beacons = trigger_positions(route.points[legs[0] : legs[-1] + 2], beacon.every)
        end = self.flight.end if sl.final else "rtl"
        way_out = self._way_home(sl.last)[::-1] if end == "rtl" else np.zeros((0, 2))
        stops += _stops(way_out[1:-1])
        home = self.transits.home
        path = np.vstack([home, *(s.xy for s in stops), *([home] if end == "rtl" else [])])
        holds = np.r_[0.0, [s.hold for s in stops], [0.0] * (end == "rtl")]
        time_s = path_time(path, holds, self.flight.speed, self.limits.acceleration)
        time_s += vertical_time(self.flight.altitude, end in ("rtl", "land"))
        lon, lat = self.frame.to_wgs84(home[:1], home[1:])
        mission = Mission(
            items=mission_items(stops, tuple(home.tolist()), self.frame, self.flight, end),
            home=(float(lat[0]), float(lon[0]), 0.0),
            firmware=self.flight.firmware,
            cruise_speed=self.flight.speed,
            hover_speed=self.flight.speed,
            fence=self.fence,
            source=self.source,
        )
        return Sortie(mission, path, _length(way_in) + _length(way_out), time_s, beacons)


def build_sorties(
    traj: Trajectory,
    ws: Workspace,
    graph: ConnectivityGraph,
    frame: LocalFrame,
    home: tuple[float, float],
    flight: FlightSettings,
    beacon: BeaconSettings,
    limits: Limits,
    fence: bool = True,
) -> list[Sortie]:
    """The whole chain after planning: route, split, transits, items, fence, figures."""
    flight.check()
    limits.check()
    check_beacon(beacon, flight.firmware)
    if beacon.mode == "distance" and beacon.every is None:
        raise ValueError("distance mode needs the trigger spacing (default: the resolution)")
    route = build_route(traj, beacon, flight.simplify_tolerance, ws.free)
    transits = Transits(graph, ws, home)
    fires = route.beacon & (beacon.mode == "points")
    holds = np.where(fires, beacon.hold, 0.0)
    home_item = flight.firmware == "ardupilot"  # MAVSDK uploads home as item 0 to ArduPilot
    slices = split(
        route, transits, flight, limits, point_items=1 + fires.astype(int), holds=holds,
        fixed_items=3 + home_item, broadcast_items=2 if beacon.mode == "distance" else 0,
    )
    fence_t = fence_polygons(ws, frame, transits.corridor) if fence else ()
    builder = _Builder(route, transits, fires, frame, flight, beacon, limits, fence_t, ws.source)
    sorties: list[Sortie] = []
    for sl in slices:
        fired = sum(len(s.beacons) for s in sorties) if beacon.mode == "points" else 0
        sorties.append(builder.sortie(sl, fired))
    return sorties


def _length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def locate_pockets(pockets: list[dict[str, Any]], frame: LocalFrame) -> None:
    """Give each pocket of the planning report its position as lat/lon."""
    for p in pockets:
        lon, lat = frame.to_wgs84(*np.array([p["centroid_local_m"]]).T)
        p["lat_lon"] = [float(lat[0]), float(lon[0])]


def sorties_report(
    sorties: list[Sortie],
    frame: LocalFrame,
    flight: FlightSettings,
    beacon: BeaconSettings,
    limits: Limits,
) -> dict[str, Any]:
    """The `mission` section of the report: settings, and every sortie's items, length and time."""
    per = []
    for s in sorties:
        lon, lat = frame.to_wgs84(s.beacons[:, 0], s.beacons[:, 1])
        per.append({
            "items": len(s.mission.items),
            "uploaded_items": len(s.mission.items) + (flight.firmware == "ardupilot"),
            "length_m": _length(s.path),
            "transit_m": s.transit_m,
            "time_s": s.time_s,
            "beacons": len(s.beacons),
            "beacon_positions": np.column_stack([lat, lon]).tolist(),
        })
    fence = sorties[0].mission.fence
    command = {"points": beacon.command, "distance": "DO_SET_CAM_TRIGG_DIST"}.get(beacon.mode)
    return {
        "firmware": flight.firmware,
        "home": list(sorties[0].mission.home[:2]),
        "altitude_m": flight.altitude,
        "speed_m_s": flight.speed,
        "acceleration_m_s2": limits.acceleration,
        "end": flight.end,
        "simplify_tolerance_m": flight.simplify_tolerance,
        "beacon": {
            "mode": beacon.mode,
            "command": command,
            "every_m": beacon.every,
            "hold_s": beacon.hold if beacon.mode == "points" else 0.0,
            "count": sum(p["beacons"] for p in per),
        },
        "fence": {"polygons": len(fence), "vertices": sum(len(p.vertices) for p in fence)},
        "limits": {
            "max_items": limits.max_items,
            "endurance_min": None if math.isinf(limits.endurance_s) else limits.endurance_s / 60.0,
        },
        "items": sum(p["items"] for p in per),
        "length_m": sum(p["length_m"] for p in per),
        "time_s": sum(p["time_s"] for p in per),
        "sorties": per,
    }

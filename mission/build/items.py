"""Complete trajectory -> MAVLink mission items.

Two steps. `build_route` turns the planner's Trajectory into a Route: the points the vehicle
must fly through, with the virtual beacons of beacon mode `points` placed on the local
trajectories, and collinear / near-collinear points merged (never a virtual beacon, never a point
where broadcasting starts or stops, never a merge that would cut through an obstacle).
`mission_items` then writes a list of stops (one Route slice plus its transits, see sorties.py)
as NAV_TAKEOFF, DO_CHANGE_SPEED, NAV_WAYPOINTs with their DO items, and the end action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

import mission.commands as cmd
from geo.errors import InputError
from geo.frame import LocalFrame
from mission.build.beacon import BeaconSettings
from mission.commands import FRAME_GLOBAL_RELATIVE_ALT, FRAME_MISSION
from mission.firmware import FIRMWARES, Firmware
from mission.model import ItemTable, MissionItem
from planning.trajectory import Trajectory, true_runs

END_ACTIONS = ("rtl", "land", "loiter", "none")


@dataclass(frozen=True)
class FlightSettings:
    """How the vehicle flies the mission. Errors name the field as `flight.<field>`."""

    altitude: float = 30.0  # m above home
    speed: float = 5.0  # m/s cruise
    simplify_tolerance: float = 0.5  # m
    end: str = "rtl"  # one of END_ACTIONS

    def check(self) -> None:
        if not self.altitude > 0:
            raise InputError(f"flight.altitude {self.altitude:g}: must be > 0 m above home")
        if not self.speed > 0:
            raise InputError(f"flight.speed {self.speed:g}: must be > 0 m/s")
        if not self.simplify_tolerance >= 0:
            raise InputError(
                f"flight.simplify_tolerance {self.simplify_tolerance:g}: must be >= 0 m"
            )
        if self.end not in END_ACTIONS:
            raise InputError(f"flight.end {self.end!r}: expected one of {', '.join(END_ACTIONS)}")


@dataclass(frozen=True)
class Route:
    """The points to fly, in local metres, and what happens at each.

    points:    (M, 2) in flying order, no two consecutive points equal.
    cells:     (M,) the cell each point serves (as in Trajectory.cells).
    broadcast: (M-1,) leg i belongs to a local trajectory.
    beacon:    (M,) a virtual beacon fires at this point (beacon mode `points`).
    """

    points: np.ndarray
    cells: np.ndarray
    broadcast: np.ndarray
    beacon: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    @property
    def leg_lengths(self) -> np.ndarray:
        return np.hypot(*np.diff(self.points, axis=0).T)


@dataclass(frozen=True)
class Stops:
    """A sortie's NAV_WAYPOINTs as arrays (built and written without an object per waypoint):
    where (n, 2), how long to hold (n,), and the DO items that follow some of them, by index."""

    xy: np.ndarray
    hold: np.ndarray
    then: dict[int, tuple[MissionItem, ...]] = field(default_factory=dict)


def _dedupe(traj: Trajectory) -> Route:
    """Drop zero-length legs: an autopilot treats them as instant arrivals, QGC shows clutter."""
    pts = np.asarray(traj.points, dtype=float)
    if len(pts) == 0:
        raise InputError("the complete trajectory has no points")
    moved = np.r_[True, np.any(np.diff(pts, axis=0) != 0.0, axis=1)]
    keep = np.flatnonzero(moved)
    broadcast = _merged_broadcast(np.asarray(traj.broadcast, dtype=bool), keep)
    return Route(pts[keep], np.asarray(traj.cells)[keep], broadcast, np.zeros(len(keep), bool))


def _merged_broadcast(broadcast: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Leg between kept points k and k+1 broadcasts if any original leg between them does."""
    cum = np.r_[0, np.cumsum(broadcast)]
    return cum[keep[1:]] - cum[keep[:-1]] > 0


def _beacons_every(route: Route, every: float) -> Route:
    """Insert a virtual beacon every `every` metres along each local trajectory (broadcast run)."""
    legs = route.leg_lengths
    marks = np.zeros(len(route), dtype=bool)
    ins_leg, ins_t = [np.zeros(0, np.int64)], [np.zeros(0)]
    for first, last in true_runs(route.broadcast):
        cum = np.r_[0.0, np.cumsum(legs[first : last + 1])]
        targets = np.arange(0.0, cum[-1] + 1e-9, every)
        leg = np.clip(np.searchsorted(cum, targets, side="right") - 1, 0, last - first)
        t = (targets - cum[leg]) / legs[first + leg]
        at_start, at_end = t < 1e-9, t > 1.0 - 1e-9
        marks[first + leg[at_start]] = True
        marks[first + leg[at_end] + 1] = True
        inner = ~(at_start | at_end)
        ins_leg.append(first + leg[inner])
        ins_t.append(t[inner])
    leg, t = np.concatenate(ins_leg), np.concatenate(ins_t)
    # Merge the inserted points into the sequence by their position along the polyline.
    order = np.argsort(np.r_[np.arange(len(route), dtype=float), leg + t], kind="stable")
    p = route.points
    points = np.r_[p, p[leg] + t[:, None] * (p[leg + 1] - p[leg])][order]
    starts_leg = np.r_[np.arange(len(route)), leg][order]  # the original leg each point starts
    return Route(
        points,
        np.r_[route.cells, route.cells[leg]][order],
        route.broadcast[starts_leg[:-1]],
        np.r_[marks, np.ones(len(leg), dtype=bool)][order],
    )


def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point to the segment a-b."""
    ab = b - a
    denom = float(ab @ ab)
    t = np.clip(((points - a) @ ab) / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(points))
    return np.hypot(*(points - (a + t[:, None] * ab)).T)


def _point_distance(xs: list[float], ys: list[float], i: int, a: int, b: int) -> float:
    """Distance of point i to the segment a-b (as _segment_distances, for one point)."""
    ax, ay = xs[a], ys[a]
    abx, aby, px, py = xs[b] - ax, ys[b] - ay, xs[i] - ax, ys[i] - ay
    denom = abx * abx + aby * aby
    t = min(max((px * abx + py * aby) / denom, 0.0), 1.0) if denom > 0 else 0.0
    return math.hypot(px - t * abx, py - t * aby)


def _far_between_neighbours(points: np.ndarray, pinned: np.ndarray, tolerance: float) -> np.ndarray:
    """(M,) bool, inner points: pinned, or farther than `tolerance` from the segment of their two
    neighbours, decided as _point_distance decides (numpy where the margin is clear, that very
    function where hypot's last bit could matter). Why: at a thousand sorties most points are
    kept by this test alone, and one numpy pass replaces a Python call per point."""
    a, p, b = points[:-2], points[1:-1], points[2:]
    ab, ap = b - a, p - a
    denom = ab[:, 0] * ab[:, 0] + ab[:, 1] * ab[:, 1]
    dot = ap[:, 0] * ab[:, 0] + ap[:, 1] * ab[:, 1]
    t = np.clip(np.divide(dot, denom, out=np.zeros_like(dot), where=denom > 0), 0.0, 1.0)
    d = np.hypot(ap[:, 0] - t * ab[:, 0], ap[:, 1] - t * ab[:, 1])
    far = d > tolerance
    close = np.flatnonzero(np.abs(d - tolerance) <= 1e-9 * max(tolerance, 1.0))
    if len(close):
        xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
        for i in close.tolist():
            far[i] = _point_distance(xs, ys, i + 1, i, i + 2) > tolerance
    out = np.ones(len(points), dtype=bool)
    out[1:-1] = far | pinned[1:-1]
    return out


def _greedy_keep(points: np.ndarray, pinned: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices kept by the greedy merge: from the last kept point (the anchor), a point goes if
    it and every point dropped since stay within `tolerance` of the leg from the anchor to the
    next point; pinned points stay. Runs of points kept by their neighbours alone are taken in one
    step (_far_between_neighbours); only the points after a drop are tested one by one."""
    m = len(points)
    near = np.flatnonzero(~_far_between_neighbours(points, pinned, tolerance))
    pieces = [np.zeros(1, dtype=np.int64)]
    anchor, j = 0, 1
    while j < m - 1:
        if j == anchor + 1:  # a run kept by its neighbours, up to the next near point (dropped)
            nxt = int(near[np.searchsorted(near, j)]) if near.size and near[-1] >= j else m - 1
            if nxt > j:
                pieces.append(np.arange(j, nxt))
                anchor = nxt - 1
            j = nxt + 1
            continue
        dropped = points[anchor + 1 : j + 1]
        if (
            pinned[j]
            or _segment_distances(dropped, points[anchor], points[j + 1]).max() > tolerance
        ):
            pieces.append(np.array([j]))
            anchor = j
        j += 1
    pieces.append(np.array([m - 1]))
    return np.concatenate(pieces)


def simplify(route: Route, tolerance: float, free: shapely.Geometry | None) -> Route:
    """Merge near-collinear points: a point goes if every dropped point stays within `tolerance`
    of the merged leg. Virtual beacons and broadcast on/off points stay. A merged leg that would
    leave C_free (`free`, local metres) gets its original points back."""
    m = len(route)
    if m <= 2 or tolerance <= 0:
        return route
    fixed = route.beacon.copy()
    fixed[[0, -1]] = True
    fixed[1:-1] |= route.broadcast[1:] != route.broadcast[:-1]
    kept = _greedy_keep(route.points, fixed, tolerance)
    pts = route.points
    if free is not None:
        merged = np.flatnonzero(np.diff(kept) > 1)
        if len(merged):
            ends = np.stack([pts[kept[merged]], pts[kept[merged + 1]]], axis=1)
            lines = shapely.linestrings(ends)
            bad = merged[~shapely.covers(free, lines)]
            if len(bad):  # every point strictly inside a bad merged leg, by a difference array
                inside = np.zeros(m + 1, dtype=np.int64)
                np.add.at(inside, kept[bad] + 1, 1)
                np.add.at(inside, kept[bad + 1], -1)
                keep = np.cumsum(inside[:m]) > 0
                keep[kept] = True
                kept = np.flatnonzero(keep)
    broadcast = _merged_broadcast(route.broadcast, kept)
    return Route(pts[kept], route.cells[kept], broadcast, route.beacon[kept])


def build_route(
    traj: Trajectory, beacon: BeaconSettings, tolerance: float, free: shapely.Geometry | None
) -> Route:
    """The Route of a complete trajectory: virtual beacons placed, then simplified."""
    route = _dedupe(traj)
    if beacon.mode == "points":
        if beacon.every is None:
            marks = np.zeros(len(route), dtype=bool)
            marks[:-1] |= route.broadcast
            marks[1:] |= route.broadcast
            route = Route(route.points, route.cells, route.broadcast, marks)
        else:
            route = _beacons_every(route, beacon.every)
    return simplify(route, tolerance, free)


# --- items ---------------------------------------------------------------------------------


def _nav(
    command: int, lat: float, lon: float, alt: float, fw: Firmware, p1: float = 0.0
) -> MissionItem:
    """A NAV item at a position, altitude above home, yaw left to the autopilot where it can be."""
    params = (float(p1), 0.0, 0.0, fw.yaw(command), float(lat), float(lon), float(alt))
    return MissionItem(command, FRAME_GLOBAL_RELATIVE_ALT, params)


def end_items(
    end: str, lat: float, lon: float, altitude: float, fw: Firmware
) -> tuple[MissionItem, ...]:
    """The mission's last item: RTL, land or loiter at the last point, or nothing.

    RTL has no position, so it goes in MAV_FRAME_MISSION: PX4's parse_mavlink_mission_item
    (src/modules/mavlink/mavlink_mission.cpp) accepts NAV_RETURN_TO_LAUNCH only there and answers
    MAV_MISSION_UNSUPPORTED in a global frame; QGroundControl writes every command without a
    coordinate in frame 2 (SimpleMissionItem::_setDefaultsForCommand), and ArduPilot's
    AP_Mission::mavlink_int_to_mission_cmd takes MAV_FRAME_MISSION beside the global frames.
    """
    if end == "rtl":
        return (MissionItem(cmd.NAV_RETURN_TO_LAUNCH, FRAME_MISSION, (0.0,) * 7),)
    if end == "land":
        return (_nav(cmd.NAV_LAND, lat, lon, 0.0, fw),)
    if end == "loiter":
        return (_nav(cmd.NAV_LOITER_UNLIM, lat, lon, altitude, fw),)
    return ()


def mission_items(
    stops: Stops,
    home_xy: tuple[float, float],
    frame: LocalFrame,
    flight: FlightSettings,
    end: str,
    firmware: str = "ardupilot",
) -> ItemTable:
    """Takeoff over home, set the cruise speed, fly the stops, end. Lat/lon through `frame`;
    the yaw of each NAV item as `firmware` takes it (mission.firmware.Firmware.yaw). Columns
    built whole: the waypoints (nearly every item) are never objects."""
    fw = FIRMWARES[firmware]
    xy = np.vstack(
        [np.asarray(home_xy, dtype=float), np.asarray(stops.xy, dtype=float).reshape(-1, 2)]
    )
    lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    alt = flight.altitude
    head = (
        _nav(cmd.NAV_TAKEOFF, lat[0], lon[0], alt, fw),
        # p1 1 = ground speed, p3 -1 = throttle unchanged
        MissionItem(
            cmd.DO_CHANGE_SPEED,
            FRAME_MISSION,
            (1.0, float(flight.speed), -1.0, 0.0, 0.0, 0.0, 0.0),
        ),
    )
    after = sorted(stops.then)  # the DO items follow their waypoint, in waypoint order
    extra = [it for k in after for it in stops.then[k]]
    anchor = np.repeat(np.array(after, dtype=np.int64), [len(stops.then[k]) for k in after])
    last = end_items(end, lat[-1], lon[-1], alt, fw)
    fixed = ItemTable.of([*head, *extra, *last])
    n = len(lat) - 1
    total = n + len(fixed)
    wp = np.empty((n, 7))
    wp[:, 0] = np.asarray(stops.hold, dtype=float)
    wp[:, 1:3] = 0.0
    wp[:, 3] = fw.yaw(cmd.NAV_WAYPOINT)
    wp[:, 4], wp[:, 5], wp[:, 6] = lat[1:], lon[1:], float(alt)
    # Where each row lands: waypoint j after the head and the DO items of waypoints before j;
    # DO item i (of waypoint anchor[i]) after its waypoint and the DO items before it.
    at_wp = 2 + np.arange(n) + np.searchsorted(anchor, np.arange(n), side="left")
    at_fixed = np.r_[0, 1, 2 + anchor + 1 + np.arange(len(anchor)), total - len(last) : total]
    columns = []
    for wp_column, fixed_column in (
        (np.full(n, cmd.NAV_WAYPOINT), fixed.command),
        (np.full(n, FRAME_GLOBAL_RELATIVE_ALT), fixed.frame),
        (wp, fixed.params),
        (np.ones(n, dtype=bool), fixed.autocontinue),
    ):
        out = np.empty((total, *wp_column.shape[1:]), dtype=wp_column.dtype)
        out[at_wp], out[at_fixed] = wp_column, fixed_column
        columns.append(out)
    return ItemTable(*columns)

"""Audit a flight log (.tlog, ours or any autopilot's) against the area and the plan.

Why: after a flight the user wants to know whether the beacon went where it was planned, whether
it ever entered an obstacle or left the area, and where every broadcast happened. The log is read
by mission.logs.tlog (one vehicle's fixed positions and its mission and beacon messages).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from geo.frame import LocalFrame
from mission import commands as cmd
from mission.firmware import FIRMWARES
from mission.fly.dynamics import VehicleParams
from mission.fly.vehicle import MISSION_STATE_COMPLETE
from mission.logs.tlog import FlightLog, place_beacons
from mission.model import Mission
from planning.trajectory import true_runs

TOLERANCE_M = 0.5  # default: positions this close to the area or a fence line count as on it (GPS)
# GLOBAL_POSITION_INT carries 1e-7 degrees: 1.1 cm of latitude. A position that deep inside an
# obstacle may be one flown along its wall; deeper is inside.
_POSITION_QUANTUM_M = 0.012
FAR_FROM_AREA_M = 1000.0  # a log whose every position is farther from the area was flown elsewhere
# An autopilot that streams SERVO_OUTPUT_RAW sends its first one within seconds of the log start; a
# first sample later than this came with a change (the event-driven telemetry of sim-vehicle and our .tlog).
_STREAM_GRACE_S = 5.0
_LOITER_REACH = 2.0  # a final LOITER_UNLIM counts as reached within this many acceptance radii


def servo_broadcasts(log: FlightLog, mission: Mission) -> tuple[list[dict[str, Any]], list[str]]:
    """Broadcasts of the plan's servo items seen in the log, and notes on what the log cannot show.

    Why edges and not messages: autopilots stream SERVO_OUTPUT_RAW periodically, so a broadcast is
    a sample where an output the plan's DO_SET_SERVO / DO_REPEAT_SERVO items drive changes to the
    PWM they set (p1 output, p2 PWM). A first sample at the start of the log has no known
    predecessor and is not counted.
    """
    items = [
        it
        for it in mission.items
        if it.command in (cmd.DO_SET_SERVO, cmd.DO_REPEAT_SERVO)
        and np.isfinite(it.params[:2]).all()
    ]
    pairs = sorted({(int(it.params[0]), int(it.params[1])) for it in items})
    notes = []
    last: dict[int, int] = {}
    repeats = 0
    for it in items:
        if it.command == cmd.DO_SET_SERVO:
            repeats += last.get(int(it.params[0])) == int(it.params[1])
            last[int(it.params[0])] = int(it.params[1])
    if repeats:
        notes.append(
            f"{repeats} of the plan's DO_SET_SERVO items set the PWM their output already has: "
            "they do not change it, so no log can show them"
        )
    found = []
    for servo, pwm in pairs:
        if not 1 <= servo <= log.servo_pwm.shape[1]:
            notes.append(
                f"servo {servo}: not in any SERVO_OUTPUT_RAW of the log: its broadcasts cannot be counted"
            )
            continue
        column = log.servo_pwm[:, servo - 1]
        sent = ~np.isnan(column)
        t, at = log.servo_t[sent], column[sent] == pwm
        if not t.size:
            notes.append(
                f"servo {servo}: not in any SERVO_OUTPUT_RAW of the log: its broadcasts cannot be counted"
            )
            continue
        before = np.concatenate([[t[0] - log.start <= _STREAM_GRACE_S], at[:-1]])
        if at[0] and before[0]:
            notes.append(
                f"servo {servo}: already at {pwm} us in the first sample: a change before it cannot be seen"
            )
        found += [
            {"t": float(x), "source": "SERVO_OUTPUT_RAW", "index": servo, "pwm": pwm}
            for x in t[at & ~before]
        ]
    place_beacons(log, found)
    return found, notes


def beacon_notes(log: FlightLog, mission: Mission | None) -> list[str]:
    """What the broadcast count leaves out, so a 0 is never silent."""
    if mission is None:
        return (
            [
                "servo broadcasts not counted without --plan (its DO_SET_SERVO items name the output and PWM)"
            ]
            if log.servo_t.size
            else []
        )
    scripts = sum(it.command == cmd.DO_SEND_SCRIPT_MESSAGE for it in mission.items)
    if not scripts:
        return []
    return [
        f"{scripts} DO_SEND_SCRIPT_MESSAGE item(s) in the plan: script broadcasts leave no trace in "
        "telemetry and cannot be audited from the log"
    ]


def planned_path(mission: Mission, frame: LocalFrame) -> np.ndarray:
    """The planned track in local metres: home, then every NAV position in item order."""
    lat, lon = [mission.home[0]], [mission.home[1]]
    for it in mission.items:
        if it.command == cmd.NAV_RETURN_TO_LAUNCH:
            lat.append(mission.home[0])
            lon.append(mission.home[1])
        elif (
            cmd.is_nav(it.command)
            and it.command != cmd.NAV_TAKEOFF
            and not (it.lat == 0.0 and it.lon == 0.0)
        ):
            lat.append(
                it.lat
            )  # takeoff climbs where the vehicle stands, whatever its position says
            lon.append(it.lon)
    x, y = frame.to_local(np.array(lon), np.array(lat))
    return np.column_stack([x, y])


def _segments(xy: np.ndarray) -> np.ndarray:
    return shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))


def _inside_share(
    segs: np.ndarray, lengths: np.ndarray, region: BaseGeometry, outside: bool = False
) -> np.ndarray:
    """Fraction of each segment inside a region, or outside it (zero-length: 1 if the point is)."""
    share = np.zeros(len(segs))
    if outside:
        share = 1.0 - _inside_share(segs, lengths, region)
        return np.where(share > 1e-9, share, 0.0)
    hit = np.flatnonzero(shapely.intersects(segs, region))
    if hit.size:
        inner = shapely.length(shapely.intersection(segs[hit], region))
        moving = lengths[hit] > 1e-9
        share[hit] = np.where(moving, inner / np.where(moving, lengths[hit], 1.0), 1.0)
    return share


def _obstacle_part(
    log: FlightLog,
    union: BaseGeometry,
    segs: np.ndarray,
    steps: np.ndarray,
    dt: np.ndarray,
    t0: float,
    clearance: float | None,
) -> dict[str, Any]:
    """Entries into obstacles (any sample or stretch strictly inside one, however thin the
    obstacle: no tolerance beyond the log's own resolution), and with `clearance` the time spent
    closer than it."""
    distance = shapely.distance(segs, union)
    core = union.buffer(-_POSITION_QUANTUM_M)
    part: dict[str, Any] = {
        "min_obstacle_distance_m": round(float(distance.min()), 2),
        "inside_obstacles": _episodes(
            log, _inside_share(segs, steps, core), dt, "inside an obstacle", t0
        ),
    }
    if clearance is not None:
        near = (
            _inside_share(segs, steps, union.buffer(clearance))
            if clearance > 0
            else np.zeros(len(segs))
        )
        part["closer_than_clearance"] = {
            "clearance_m": clearance,
            "min_distance_m": part["min_obstacle_distance_m"],
            **_episodes(log, near, dt, f"closer than {clearance:g} m to an obstacle", t0),
        }
    return part


def _episodes(
    log: FlightLog, share: np.ndarray, dt: np.ndarray, label: str, t0: float
) -> dict[str, Any]:
    runs = true_runs(share > 0)
    return {
        "time_s": round(float(np.sum(share * dt)), 2),
        "episodes": len(runs),
        "first": [
            {
                "time_s": round(log.t[a] - t0, 2),
                "duration_s": round(float(np.sum((share * dt)[a : b + 1])), 2),
                "lat": round(float(log.lat[a]), 8),
                "lon": round(float(log.lon[a]), 8),
                "what": label,
            }
            for a, b in runs[:10]
        ],
    }


def audit(
    log: FlightLog,
    scene: Any = None,
    mission: Mission | None = None,
    tolerance: float = TOLERANCE_M,
    clearance: float | None = None,
) -> dict[str, Any]:
    """The replay report; report['violations'] lists every broken rule (empty: a clean flight).

    Rules: never strictly inside an obstacle (no tolerance beyond the 1.2 cm the log's 1e-7 degree
    positions can show: a 0.6 m mast flown through is an entry, flying along its wall is not), never farther than `tolerance` outside the area or an
    inclusion fence, never deeper than `tolerance` inside an exclusion fence (the tolerance is GPS
    accuracy on lines the vehicle may legitimately fly along), never every position farther than
    FAR_FROM_AREA_M from the area (the wrong area file). With `clearance`, the time closer than
    it to an obstacle is a figure, not a rule (a vehicle cuts corners; the plan says how much).
    """
    eps = max(tolerance, 1e-3)
    from planning.workspace import Workspace

    t0 = float(log.t[0])
    if scene is not None:
        frame = scene.frame()
    else:
        frame = LocalFrame(float(log.lat[0]), float(log.lon[0]))
    x, y = frame.to_local(log.lon, log.lat)
    xy = np.column_stack([x, y])
    steps = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    # Distance in a frame on the log's own positions: an area far away distorts the scene's.
    own = LocalFrame(float(log.lat[0]), float(log.lon[0]))
    own_xy = np.column_stack(own.to_local(log.lon, log.lat))
    distance = float(np.hypot(*np.diff(own_xy, axis=0).T).sum()) if len(own_xy) > 1 else 0.0
    dt = np.diff(log.t)
    reached = sorted({s for _, s in log.reached})
    beacons, notes = list(log.beacons), beacon_notes(log, mission)
    if mission is not None:
        servo, servo_notes = servo_broadcasts(log, mission)
        beacons = sorted(beacons + servo, key=lambda b: b["t"])
        notes += servo_notes
    report: dict[str, Any] = {
        "log": log.path,
        "bytes": log.size,
        "messages": log.messages,
        "bad_data": log.bad_data,
        "truncated": log.trailing_bytes > 0,
        "vehicle": {
            "sysid": log.sysid,
            "compid": log.compid,
            "autopilot": log.autopilot,
            "mav_type": log.mav_type,
        },
        "systems": log.systems,
        "start_epoch_s": round(t0, 3),
        "duration_s": round(float(log.t[-1] - t0), 2),
        "distance_m": round(distance, 2),
        "samples": {
            "used": int(log.t.size),
            "ignored_no_fix": log.no_fix,
            "ignored_bad_position": log.bad_position,
            "ignored_bad_time": log.bad_time,
        },
        "skipped_bytes": log.skipped_bytes,
        "altitude_m": {
            "rel_min": round(float(log.alt_rel.min()), 2),
            "rel_max": round(float(log.alt_rel.max()), 2),
            "amsl_min": round(float(log.alt_amsl.min()), 2),
            "amsl_max": round(float(log.alt_amsl.max()), 2),
        },
        "mission": {
            "items_reached": reached,
            "reached_messages": len(log.reached),
            "current_seqs": sorted({s for _, s, _ in log.current}),
            "completed": any(state == MISSION_STATE_COMPLETE for _, _, state in log.current),
        },
        "beacons": {
            "count": len(beacons),
            "by_message": {
                k: sum(b["source"] == k for b in beacons)
                for k in sorted({b["source"] for b in beacons})
            },
            "broadcasts": [
                {
                    "time_s": round(b["t"] - t0, 2),
                    "lat": round(b["lat"], 8),
                    "lon": round(b["lon"], 8),
                    "alt_rel": round(b["alt_rel"], 2),
                    "message": b["source"],
                    "index": b["index"],
                }
                for b in beacons
            ],
            "notes": notes,
        },
    }
    violations: list[str] = []
    segs = _segments(xy) if len(xy) > 1 else np.zeros(0, dtype=object)  # segment i: sample i -> i+1
    if scene is not None:
        ws = Workspace.from_scene(scene, frame)
        area_part: dict[str, Any] = {"area": scene.source}
        far = float(shapely.distance(shapely.points(xy), ws.area).min())
        area_part["distance_to_area_m"] = round(far, 2)
        if far > FAR_FROM_AREA_M:
            violations.append(
                f"every position is {far / 1000:.1f} km or more from the area of {scene.source}: "
                "wrong area file?"
            )
        if len(ws.obstacles) and len(segs):
            area_part.update(_obstacle_part(log, ws.obstacle_union, segs, steps, dt, t0, clearance))
            inside = area_part["inside_obstacles"]
            if inside["episodes"]:
                violations.append(
                    f"inside an obstacle {inside['episodes']} time(s), {inside['time_s']} s in all"
                )
        share = _inside_share(segs, steps, ws.area.buffer(eps), outside=True)
        outside = _episodes(log, share, dt, "outside the area", t0)
        area_part["outside_area"] = outside
        if outside["episodes"]:
            violations.append(
                f"outside the area (geofence breach) {outside['episodes']} time(s), {outside['time_s']} s"
            )
        report["area"] = area_part
    if mission is not None:
        report["plan"] = _plan_part(
            log, mission, frame, xy, segs, steps, dt, t0, reached, violations, eps
        )
    report["tolerance_m"] = tolerance
    report["violations"] = violations
    report["clean"] = not violations
    return report


def _plan_part(
    log: FlightLog,
    mission: Mission,
    frame: LocalFrame,
    xy: np.ndarray,
    segs: np.ndarray,
    steps: np.ndarray,
    dt: np.ndarray,
    t0: float,
    reached: list[int],
    violations: list[str],
    eps: float,
) -> dict[str, Any]:
    path = planned_path(mission, frame)
    line = LineString(path) if len(path) > 1 else shapely.points(path[0])
    xte = shapely.distance(shapely.points(xy), line)
    fw = FIRMWARES[mission.firmware]
    expected = fw.reported_seqs(mission.items)
    held = _loiter_held(log, mission, frame, xy, fw.first_seq)
    done = set(reached) | set(held)
    part: dict[str, Any] = {
        "plan": mission.source,
        "cross_track_m": {
            "p50": round(float(np.percentile(xte, 50)), 2),
            "p95": round(float(np.percentile(xte, 95)), 2),
            "max": round(float(xte.max()), 2),
        },
        "planned_length_m": round(float(np.hypot(*np.diff(path, axis=0).T).sum()), 2)
        if len(path) > 1
        else 0.0,
        "items": len(expected),
        "items_not_reached": [s for s in expected if s not in done],
        "reached_by_position": held,
    }
    for n, fence in enumerate(mission.fence):
        lat, lon = np.array(fence.vertices, dtype=float).T
        poly = Polygon(np.column_stack(frame.to_local(lon, lat)))
        if fence.inclusion:
            share = _inside_share(segs, steps, poly.buffer(eps), outside=True)
        else:
            share = _inside_share(segs, steps, poly.buffer(-eps))
        breach = _episodes(log, share, dt, f"fence {n} breach", t0)
        part.setdefault("fence_breaches", []).append(breach)
        if breach["episodes"]:
            kind = "outside inclusion" if fence.inclusion else "inside exclusion"
            violations.append(
                f"{kind} fence {n} {breach['episodes']} time(s), {breach['time_s']} s"
            )
    return part


def _loiter_held(
    log: FlightLog, mission: Mission, frame: LocalFrame, xy: np.ndarray, first: int
) -> list[int]:
    """The final NAV_LOITER_UNLIM, if the flight ends holding it (no autopilot reports it reached).

    Held: the last MISSION_CURRENT points at it and the last position is within _LOITER_REACH
    acceptance radii of it (lat = lon = 0: it holds wherever it is).
    """
    if not mission.items or mission.items[-1].command != cmd.NAV_LOITER_UNLIM or not log.current:
        return []
    seq, item = first + len(mission.items) - 1, mission.items[-1]
    if sorted(log.current, key=lambda c: c[0])[-1][1] != seq:
        return []
    if item.lat == 0.0 and item.lon == 0.0:
        return [seq]
    x, y = frame.to_local(np.array([item.lon]), np.array([item.lat]))
    near = (
        np.hypot(xy[-1, 0] - x[0], xy[-1, 1] - y[0])
        <= _LOITER_REACH * VehicleParams().acceptance_radius
    )
    return [seq] if near else []


def summary_lines(report: dict[str, Any]) -> list[str]:
    """The human-readable report."""
    v, s, a = report["vehicle"], report["samples"], report["altitude_m"]
    lines = [
        f"log: {report['log']} ({report['messages']} messages, {report['bad_data']} bad records"
        + (", truncated: ends inside a record" if report["truncated"] else "")
        + ")",
        f"vehicle: system {v['sysid']} component {v['compid']} (autopilot {v['autopilot']}, type {v['mav_type']})",
        f"duration: {report['duration_s']:.1f} s, distance: {report['distance_m']:.1f} m",
        f"samples: {s['used']} used, {s['ignored_no_fix']} ignored (no GPS fix)",
        f"altitude: {a['rel_min']:.1f} .. {a['rel_max']:.1f} m above home ({a['amsl_min']:.1f} .. {a['amsl_max']:.1f} m AMSL)",
        f"mission items reached: {len(report['mission']['items_reached'])}"
        + (
            f" {report['mission']['items_reached']}"
            if len(report["mission"]["items_reached"]) <= 30
            else ""
        ),
        f"beacon broadcasts: {report['beacons']['count']} {report['beacons']['by_message'] or ''}".rstrip(),
        *(f"  note: {n}" for n in report["beacons"]["notes"]),
    ]
    if "area" in report:
        ar = report["area"]
        if "min_obstacle_distance_m" in ar:
            lines.append(
                f"obstacles: min distance {ar['min_obstacle_distance_m']:.2f} m, "
                f"{ar['inside_obstacles']['time_s']:.1f} s inside"
            )
        if "closer_than_clearance" in ar:
            c = ar["closer_than_clearance"]
            lines.append(
                f"clearance {c['clearance_m']:g} m: {c['time_s']:.1f} s closer ({c['episodes']} times), "
                f"min distance {c['min_distance_m']:.2f} m"
            )
        lines.append(
            f"area: {ar['outside_area']['time_s']:.1f} s outside ({ar['outside_area']['episodes']} breaches)"
        )
    if "plan" in report:
        p = report["plan"]
        x = p["cross_track_m"]
        lines.append(
            f"cross-track error: p50 {x['p50']:.2f} m, p95 {x['p95']:.2f} m, max {x['max']:.2f} m"
        )
        missing = p["items_not_reached"]
        lines.append(
            f"plan items reached: {p['items'] - len(missing)}/{p['items']}"
            + (f", not reached: {missing[:20]}" if missing else "")
        )
    lines.append("clean" if report["clean"] else "RULES BROKEN: " + "; ".join(report["violations"]))
    return lines


__all__ = ["audit", "beacon_notes", "planned_path", "servo_broadcasts", "summary_lines"]

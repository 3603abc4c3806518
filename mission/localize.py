"""The virtual beacons of missions and flight logs, in the area's frame, for planning.localize.

Why here: planning.localize measures localization in metres from (x, y, altitude) beacons; the
beacons come from mission/: predicted from a mission file the way mission.build predicts them
(mission.build.beacon: every N metres of DO_SET_CAM_TRIGG_DIST along the path flown through the
corners, and the point of each per-point command), or read from a flight log's broadcast
messages (mission.logs.tlog). Altitudes are above home; the ground is taken to be level.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from geo.frame import LocalFrame
from mission import commands as cmd
from mission.model import Mission
from planning.localize import LocalizationReport, LocalizeSettings, localize
from planning.workspace import Workspace

# The DO commands that broadcast once where the NAV item before them completes (as
# mission.fly.do_items runs them; DO_DIGICAM_CONTROL only with p5 = 1, "shoot").
POINT_COMMANDS = frozenset({
    cmd.DO_DIGICAM_CONTROL, cmd.IMAGE_START_CAPTURE, cmd.DO_SET_RELAY, cmd.DO_REPEAT_RELAY,
    cmd.DO_SET_SERVO, cmd.DO_REPEAT_SERVO, cmd.DO_SEND_SCRIPT_MESSAGE,
})  # fmt: skip


def written_path(mission: Mission, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """The flown path (home first, then every NAV position), each point's altitude, and the
    broadcast items as (path index, command, params) in mission order."""
    lat, lon, alt = [mission.home[0]], [mission.home[1]], [0.0]
    events = []
    for it in mission.items:
        if it.command == cmd.NAV_TAKEOFF:
            alt[0] = max(alt[0], it.alt)  # it climbs over home, whatever its position says
        elif it.command == cmd.NAV_RETURN_TO_LAUNCH:
            lat.append(mission.home[0])
            lon.append(mission.home[1])
            alt.append(alt[-1])
        elif cmd.is_nav(it.command) and not (it.lat == 0.0 and it.lon == 0.0):
            lat.append(it.lat)
            lon.append(it.lon)
            alt.append(it.alt)
        elif it.command == cmd.DO_SET_CAM_TRIGG_DIST or it.command in POINT_COMMANDS:
            events.append((len(lat) - 1, it.command, it.params))
    x, y = frame.to_local(np.array(lon), np.array(lat))
    return np.column_stack([x, y]), np.array(alt), events


def mission_beacons(mission: Mission, frame: LocalFrame) -> np.ndarray:
    """(k, 3) x, y, altitude where a mission broadcasts, predicted from its items."""
    from mission.build.beacon import run_trigger_positions
    from mission.fly.dynamics import VehicleParams

    points, alt, events = written_path(mission, frame)
    radius = VehicleParams().acceptance_radius
    out = []
    trigger: tuple[int, float, bool] | None = None  # (from path index, every, fired at once)

    def stop(at: int) -> None:
        start, every, now = trigger  # type: ignore[misc]
        if at > start:
            fired = run_trigger_positions(points, np.array([[start, at - 1]]), every, radius)
            fired = fired if now else fired[1:]
        else:
            fired = points[start : start + 1] if now else np.zeros((0, 2))
        out.append(np.column_stack([fired, np.full(len(fired), alt[start])]))

    for at, command, p in events:
        if command == cmd.DO_SET_CAM_TRIGG_DIST:
            if trigger is not None:
                stop(at)
            trigger = (at, float(p[0]), p[2] == 1.0) if p[0] > 0 else None
            if trigger is None and p[2] == 1.0:
                out.append(np.array([[*points[at], alt[at]]]))
        elif command != cmd.DO_DIGICAM_CONTROL or p[4] == 1.0:
            out.append(np.array([[*points[at], alt[at]]]))
    if trigger is not None:
        stop(len(points) - 1)
    return np.vstack(out) if out else np.zeros((0, 3))


def files_beacons(paths: Sequence[str | Path], frame: LocalFrame) -> np.ndarray:
    """The beacons of several mission files (the sorties of one plan), in the frame."""
    from mission.formats import read_mission

    return _stack([mission_beacons(read_mission(p), frame) for p in paths])


def log_beacons(paths: Sequence[str | Path], frame: LocalFrame) -> tuple[np.ndarray, list[str]]:
    """The broadcasts recorded in flight logs (where the message or the vehicle was), in the
    frame, and what the count leaves out (mission.logs.replay.beacon_notes)."""
    from mission.logs.replay import beacon_notes
    from mission.logs.tlog import read_tlog

    found, notes = [], []
    for p in paths:
        log = read_tlog(p)
        notes += [f"{p}: {n}" for n in beacon_notes(log, None)]
        b = [(d["lon"], d["lat"], d["alt_rel"]) for d in log.beacons if "lat" in d]
        lon, lat, alt = np.array(b, dtype=float).reshape(-1, 3).T
        x, y = frame.to_local(lon, lat)
        found.append(np.column_stack([x, y, alt]))
    return _stack(found), notes


def _stack(parts: list[np.ndarray]) -> np.ndarray:
    return np.vstack(parts) if parts else np.zeros((0, 3))


def plan_beacons(beacons: Sequence[np.ndarray], altitude: float) -> np.ndarray:
    """The beacons of a plan's sorties ((k, 2) each, as mission.build places them), at the
    flight altitude."""
    xy = np.vstack([np.asarray(b, dtype=float).reshape(-1, 2) for b in beacons])
    return np.column_stack([xy, np.full(len(xy), float(altitude))])


def located(
    ws: Workspace,
    frame: LocalFrame,
    beacons: np.ndarray,
    settings: LocalizeSettings | None = None,
    per_node: bool = False,
) -> LocalizationReport:
    """planning.localize.localize, with each node's position and estimate in lat/lon."""
    report = localize(ws, beacons, settings, per_node)
    nodes = report.per_node
    if nodes is None:
        return report

    def wgs84(xy: np.ndarray) -> np.ndarray:
        lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
        return np.column_stack([lat, lon])

    with np.errstate(invalid="ignore"):
        where = replace(nodes, lat_lon=wgs84(nodes.xy), estimate_lat_lon=wgs84(nodes.estimate))
    return replace(report, per_node=where)

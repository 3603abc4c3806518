"""`mission-gen plan AREA.geojson` (or just `mission-gen AREA.geojson`): plan and write the mission.

Plans with the options of `compare`, turns the complete trajectory into MAVLink items with beacon
broadcast commands, geofence and sorties, and writes .plan (default), .waypoints and/or .geojson
beside the input or at -o. Every output is checked writable before planning and built in memory
before the first one is written, so a bad input leaves no file behind.
"""

from __future__ import annotations

import argparse
import glob
import math
import re
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from geo.errors import InputError
from mission.atomic import atomic_write, check_writable
from mission.build.beacon import COMMANDS, MODES, BeaconSettings
from mission.build.items import END_ACTIONS, FlightSettings
from mission.cli.common import emit_report
from mission.cli.planning_args import add_planning_arguments, load

# The GeoJSON output gets a double extension so that it can never be the input AREA.geojson.
FORMATS = {"plan": ".plan", "waypoints": ".waypoints", "geojson": ".mission.geojson"}


def finite(text: str) -> float:
    """argparse type: a finite number (NaN and infinity would reach the mission file)."""
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_planning_arguments(parser)
    out = parser.add_argument_group("output")
    out.add_argument("-o", "--output", metavar="OUT",
                     help="output file (default: AREA with the format's extension)")
    out.add_argument("--format", nargs="+", choices=list(FORMATS), default=["plan"],
                     help="plan (QGroundControl, default), waypoints (QGC WPL 110), geojson")
    out.add_argument("--json", action="store_true",
                     help="the full report (compare's plus a mission section) on stdout")
    out.add_argument("--report", metavar="FILE", help="write the full report to FILE")
    fly = parser.add_argument_group("flight")
    fly.add_argument("--altitude", type=finite, default=30.0, metavar="M",
                     help="altitude above home (default 30)")
    fly.add_argument("--speed", type=finite, default=5.0, metavar="M/S",
                     help="cruise speed (default 5)")
    fly.add_argument("--acceleration", type=finite, default=2.0, metavar="M/S2",
                     help="acceleration for the flight-time estimate (default 2)")
    fly.add_argument("--simplify-tolerance", type=finite, default=0.5, metavar="M",
                     help="merge near-collinear waypoints within this distance (default 0.5)")
    fly.add_argument("--end", choices=END_ACTIONS, default="rtl",
                     help="rtl (default, home along an obstacle-free way), land or loiter at the "
                          "last waypoint, none")
    fly.add_argument("--firmware", choices=("ardupilot", "px4"), default="ardupilot",
                     help="autopilot (default ardupilot)")
    fly.add_argument("--no-fence", action="store_true", help="leave the geofence empty")
    fly.add_argument("--max-items", type=int, metavar="N",
                     help="items per sortie, home included (default 650 ardupilot, 2000 px4)")
    fly.add_argument("--endurance", type=finite, metavar="MIN",
                     help="flight time per battery in minutes (default: no limit)")
    b = parser.add_argument_group("beacon")
    b.add_argument("--beacon", choices=MODES, default="distance",
                   help="distance: trigger every --beacon-every m (default); points: a virtual "
                        "beacon at each local-trajectory vertex; none")
    b.add_argument("--beacon-every", type=finite, metavar="M",
                   help="distance: trigger spacing (default: the resolution); points: spacing "
                        "along the local trajectory (default: its vertices)")
    b.add_argument("--beacon-hold", type=finite, default=1.0, metavar="S",
                   help="points: hold time at a virtual beacon (default 1)")
    b.add_argument("--beacon-command", choices=list(COMMANDS), default="digicam",
                   help="points: broadcast command (default digicam)")
    b.add_argument("--relay", type=int, default=0, help="relay: relay index (default 0)")
    b.add_argument("--servo", type=int, default=9, help="servo: output, 1-based (default 9)")
    b.add_argument("--pwm", type=int, default=1900, help="servo: PWM in us (default 1900)")
    b.add_argument("--script-id", type=int, default=1, help="script: message id (default 1)")


def _base(args: argparse.Namespace) -> Path:
    """OUT without its extension; -o DIR (a directory without a mission extension) is DIR/AREA."""
    exts = sorted((*FORMATS.values(), ".geojson", ".json"), key=len, reverse=True)

    def strip(path: Path) -> Path | None:
        ext = next((e for e in exts if path.name.lower().endswith(e) and path.name != e), None)
        return path.with_name(path.name[: -len(ext)]) if ext else None

    target = Path(args.output) if args.output else Path(args.area)
    if args.output and target.is_dir() and strip(target) is None:
        target = target / Path(args.area).name
    return strip(target) or target


def _outputs(args: argparse.Namespace, count: int) -> dict[str, list[Path]]:
    """The files each format writes: OUT.ext, or OUT_1.ext .. OUT_n.ext for several sorties."""
    base = _base(args)
    inputs = {Path(f).resolve() for f in (args.area, *args.obstacles)}
    out = {}
    for fmt in dict.fromkeys(args.format):
        ext = FORMATS[fmt]
        if fmt == "geojson" or count == 1:
            out[fmt] = [base.with_name(base.name + ext)]
        else:
            out[fmt] = [base.with_name(f"{base.name}_{k}{ext}") for k in range(1, count + 1)]
        clash = next((p for p in out[fmt] if p.resolve() in inputs), None)
        if clash is not None:
            raise InputError(f"{clash}: output would overwrite an input file; choose another -o")
    return out


def _stale(base: Path, outputs: dict[str, list[Path]]) -> list[Path]:
    """Files of an earlier run under the same name that this run does not rewrite.

    Left in place, OUT_4.plan from a 17-sortie run would sit beside a new 3-sortie split and
    could be flown by mistake; OUT.plan likewise beside a new split, and the reverse.
    """
    stale = []
    for fmt, paths in outputs.items():
        ext = FORMATS[fmt]
        numbered = re.compile(re.escape(base.name) + r"_\d+" + re.escape(ext) + "$")
        found = [p for p in base.parent.glob(f"{glob.escape(base.name)}_*{ext}") if numbered.match(p.name)]
        found.append(base.with_name(base.name + ext))
        stale += [p for p in found if p.is_file() and p not in paths]
    return sorted(stale)


def _duration(seconds: float) -> str:
    minutes = round(seconds / 60)
    if minutes < 60:
        return f"{seconds / 60:.1f} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def _summary(report: dict[str, Any]) -> str:
    c, n, m = report["cells"], report["nodes"], report["mission"]
    lines = [
        f"{report['source']}: {c['empty']} empty / {c['mixed']} mixed / {c['full']} full cells at "
        f"{report['cell_size_m']:g} m; {n['localizable']} of {n['total']} nodes localizable",
        f"trajectory: {report['planner']} + {report['local']} r = {report['resolution_m']:g} m, "
        f"{report['complete']['length_m']:.0f} m",
        f"mission: {len(m['sorties'])} sortie(s), {m['items']} items, {m['length_m']:.0f} m, about "
        f"{_duration(m['time_s'])} at {m['speed_m_s']:g} m/s; "
        f"beacon {m['beacon']['mode']}: {m['beacon']['count']} broadcasts",
    ]
    lines += [
        f"  pocket left out ({p['reason']}): {p['cells']} cells, {p['area_m2']:.0f} m^2 at "
        f"{p['lat_lon'][0]:.6f}, {p['lat_lon'][1]:.6f}"
        for p in report["components"]["pockets"]
    ]
    for k, s in enumerate(m["sorties"], start=1):
        lines.append(
            f"  sortie {k}: {s['items']} items, {s['length_m']:.0f} m "
            f"({s['transit_m']:.0f} m transit), {_duration(s['time_s'])} -> {', '.join(s['files'])}"
        )
    return "\n".join(lines)


def _settings(args: argparse.Namespace) -> tuple[FlightSettings, BeaconSettings, Any]:
    """The checked flight, beacon and limit settings (before any planning)."""
    from mission.build.beacon import check_beacon
    from mission.build.sorties import DEFAULT_MAX_ITEMS, Limits

    flight = FlightSettings(
        args.altitude, args.speed, args.simplify_tolerance, args.end, args.firmware
    )
    flight.check()
    beacon = BeaconSettings(
        args.beacon, args.beacon_every, args.beacon_hold, args.beacon_command,
        args.relay, args.servo, args.pwm, args.script_id,
    )
    check_beacon(beacon, args.firmware)
    endurance = math.inf if args.endurance is None else args.endurance * 60.0
    max_items = DEFAULT_MAX_ITEMS[args.firmware] if args.max_items is None else args.max_items
    limits = Limits(max_items, endurance, args.acceleration)
    limits.check()
    return flight, beacon, limits


def _render(
    outputs: dict[str, list[Path]], sorties: list[Any], frame: Any, report: dict[str, Any]
) -> list[tuple[Path, str]]:
    """Every output file's text, built before the first one is written."""
    from mission.formats.geojson import dumps_paths
    from mission.formats.plan import dumps_plan
    from mission.formats.waypoints import dumps_waypoints

    dumps = {"plan": dumps_plan, "waypoints": dumps_waypoints}
    files = []
    for fmt, paths in outputs.items():
        if fmt == "geojson":
            props = [{k: r[k] for k in ("items", "length_m", "time_s")} for r in report["sorties"]]
            paths_xy, beacons = [s.path for s in sorties], [s.beacons for s in sorties]
            files.append((paths[0], dumps_paths(frame, paths_xy, beacons, props)))
        else:
            files += [(p, dumps[fmt](s.mission)) for p, s in zip(paths, sorties)]
    return files


def run(args: argparse.Namespace) -> int:
    from mission.build.sorties import build_sorties, locate_pockets, sorties_report
    from planning.pipeline import plan
    from planning.transits import default_home

    t0 = time.perf_counter()
    flight, beacon, limits = _settings(args)
    for paths in _outputs(args, 2).values():  # an unwritable place fails before planning
        check_writable(paths[0])
    if args.report:
        check_writable(args.report)
    scene, frame, workspace, options = load(args)
    if beacon.mode == "distance" and beacon.every is None:
        beacon = replace(beacon, every=options.resolution)
    result = plan(workspace, options, scene.source)
    t1 = time.perf_counter()
    home = workspace.home or default_home(workspace)
    sorties = build_sorties(
        result.trajectory, workspace, result.graph, frame, home, flight, beacon, limits,
        fence=not args.no_fence,
    )
    mission = sorties_report(sorties, frame, flight, beacon, limits)
    outputs = _outputs(args, len(sorties))
    for k, sortie in enumerate(mission["sorties"]):
        sortie["files"] = [str(paths[min(k, len(paths) - 1)]) for paths in outputs.values()]
    files = _render(outputs, sorties, frame, mission)
    for path, _text in files:  # the sortie count is known: check every name before writing one
        check_writable(path)
    for path, text in files:
        atomic_write(path, text)
    mission["removed_stale_files"] = [str(p) for p in _stale(_base(args), outputs)]
    for p in mission["removed_stale_files"]:
        Path(p).unlink()
        print(f"removed {p}: a sortie file of an earlier run under the same name", file=sys.stderr)
    mission["timing_s"] = {"mission": time.perf_counter() - t1, "total": time.perf_counter() - t0}
    report = {**result.report, "mission": mission}
    locate_pockets(report["components"]["pockets"], frame)
    emit_report(report, args.json, args.report)
    if not args.json:
        print(_summary(report))
    return 0

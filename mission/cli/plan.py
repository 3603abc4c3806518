"""`mission-gen plan AREA.geojson` (or just `mission-gen AREA.geojson`): plan and write the mission.

Parses the options into mission.plan.MissionOptions, calls plan_mission and writes .plan
(default), .waypoints and/or .geojson beside the input or at -o. Every output is checked writable
before planning and built in memory before the first one is written, so a bad input leaves no
file behind. Defaults are the library's (DEFAULTS); its errors name fields, shown here as flags.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from geo.errors import InputError
from mission.atomic import check_writable
from mission.build.beacon import COMMANDS, MODES, BeaconSettings
from mission.build.items import END_ACTIONS, FlightSettings
from mission.build.sorties import DEFAULT_MAX_ITEMS, Limits
from mission.cli.common import (
    emit_report,
    finite,
    non_negative_int,
    positive,
    progress,
    with_flags,
)
from mission.cli.localize import add_range_argument
from mission.cli.planning_args import (
    add_planning_arguments,
    grid_angle_line,
    plan_options,
    read_scene,
)
from mission.formats.outputs import FORMATS, output_paths
from mission.plan import (
    ALTITUDE_CEILING_M,
    DEFAULT_HOME_AMSL_M,
    MAX_SPEED_M_S,
    PLACEMENTS,
    LocalizeSettings,
    MissionOptions,
    PlanOptions,
    SizeLimits,
    home_amsl,
    plan_mission,
)
from mission.render.map import map_format, write_map
from mission.report import PlanReport
from planning.clearance import Clearance
from planning.localize import LocalizationReport

DEFAULTS = MissionOptions()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    fl, bc, lim = DEFAULTS.flight, DEFAULTS.beacon, DEFAULTS.limits
    add_planning_arguments(parser)
    out = parser.add_argument_group("output")
    out.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        help="output file (default: AREA with the format's extension)",
    )
    out.add_argument(
        "--format",
        nargs="+",
        choices=list(FORMATS),
        default=["plan"],
        help="plan (QGroundControl, default), waypoints (QGC WPL 110), geojson",
    )
    out.add_argument(
        "--json",
        action="store_true",
        help="the full report (compare's plus a mission section) on stdout",
    )
    out.add_argument("--report", metavar="FILE", help="write the full report to FILE")
    out.add_argument(
        "--map",
        metavar="FILE",
        help="draw cells, graph, trajectories, obstacles, fence, home and nodes "
        "to FILE.png, .svg or .pdf",
    )
    out.add_argument(
        "--dry-run",
        action="store_true",
        help="plan and print the summary, write no mission file (only --map and --report)",
    )
    fly = parser.add_argument_group("flight")
    fly.add_argument(
        "--altitude",
        type=finite,
        default=fl.altitude,
        metavar="M",
        help=f"altitude above home (default {fl.altitude:g}; above "
        f"{ALTITUDE_CEILING_M:g} needs --allow-high)",
    )
    fly.add_argument(
        "--allow-high",
        action="store_true",
        help=f"allow altitudes above {ALTITUDE_CEILING_M:g} m, the common legal limit",
    )
    fly.add_argument(
        "--speed",
        type=finite,
        default=fl.speed,
        metavar="M/S",
        help=f"cruise speed (default {fl.speed:g}, at most {MAX_SPEED_M_S:g})",
    )
    fly.add_argument(
        "--acceleration",
        type=finite,
        default=lim.acceleration,
        metavar="M/S2",
        help=f"acceleration for the flight-time estimate (default {lim.acceleration:g})",
    )
    fly.add_argument(
        "--simplify-tolerance",
        type=finite,
        default=fl.simplify_tolerance,
        metavar="M",
        help="merge near-collinear waypoints within this distance "
        f"(default {fl.simplify_tolerance:g})",
    )
    fly.add_argument(
        "--end",
        choices=END_ACTIONS,
        default=fl.end,
        help=f"rtl (home along an obstacle-free way), land or loiter at the last "
        f"waypoint, none (default {fl.end})",
    )
    fly.add_argument(
        "--home-amsl",
        type=finite,
        default=DEFAULTS.home_amsl,
        metavar="M",
        help="home altitude above mean sea level, for plannedHomePosition and line 0 "
        "of .waypoints (default: the home point's 3rd coordinate, else "
        f"{DEFAULT_HOME_AMSL_M:g} with a warning)",
    )
    fly.add_argument(
        "--firmware",
        choices=list(DEFAULT_MAX_ITEMS),
        default=DEFAULTS.firmware,
        help=f"autopilot (default {DEFAULTS.firmware})",
    )
    fly.add_argument(
        "--no-fence", action="store_false", dest="fence", help="leave the geofence empty"
    )
    stores = ", ".join(f"{n} {k}" for k, n in DEFAULT_MAX_ITEMS.items())
    fly.add_argument(
        "--max-items",
        type=int,
        default=lim.max_items,
        metavar="N",
        help=f"items per sortie, home included (default {stores})",
    )
    fly.add_argument(
        "--endurance",
        type=finite,
        default=lim.endurance_min,
        metavar="MIN",
        help="flight time per battery in minutes (default: no limit)",
    )
    b = parser.add_argument_group("beacon")
    b.add_argument(
        "--beacon",
        choices=MODES,
        default=bc.mode,
        help="distance: trigger every --beacon-every m; points: a virtual beacon at "
        f"each local-trajectory vertex; none (default {bc.mode})",
    )
    b.add_argument(
        "--beacon-every",
        type=finite,
        default=bc.every,
        metavar="M",
        help="distance: trigger spacing (default: the resolution); points: spacing "
        "along the local trajectory (default: its vertices)",
    )
    b.add_argument(
        "--beacon-hold",
        type=finite,
        default=bc.hold,
        metavar="S",
        help=f"points: hold time at a virtual beacon (default {bc.hold:g})",
    )
    b.add_argument(
        "--beacon-command",
        choices=list(COMMANDS),
        default=bc.command,
        help=f"points: broadcast command (default {bc.command})",
    )
    b.add_argument(
        "--relay", type=int, default=bc.relay, help=f"relay: relay index (default {bc.relay})"
    )
    b.add_argument(
        "--servo", type=int, default=bc.servo, help=f"servo: output, 1-based (default {bc.servo})"
    )
    b.add_argument("--pwm", type=int, default=bc.pwm, help=f"servo: PWM in us (default {bc.pwm})")
    b.add_argument(
        "--script-id",
        type=non_negative_int,
        default=bc.script_id,
        help=f"script: message id (default {bc.script_id})",
    )
    loc = parser.add_argument_group("localization (the report's model, and what to plan for)")
    add_range_argument(loc)
    loc.add_argument(
        "--target-share",
        type=finite,
        metavar="S",
        help="choose the resolution (from the cell size down to --resolution) and the beacon "
        "spacing of the shortest mission whose localizable share reaches S, e.g. 0.99",
    )
    loc.add_argument(
        "--placement",
        choices=PLACEMENTS,
        default=DEFAULTS.placement,
        help="trajectory: broadcast along the complete trajectory (default); localize (with "
        "--beacon points): choose virtual beacon points that every useful node hears 3 of, "
        "non-collinear, and fly the shortest obstacle-free tour through them",
    )
    size = parser.add_argument_group("size limits (checked on an estimate before planning)")
    size.add_argument(
        "--max-cells",
        type=positive,
        default=DEFAULTS.size.max_cells,
        metavar="N",
        help=f"cells of the grid (default {DEFAULTS.size.max_cells:.0e})",
    )
    size.add_argument(
        "--max-points",
        type=positive,
        default=DEFAULTS.size.max_points,
        metavar="N",
        help=f"complete-trajectory points (default {DEFAULTS.size.max_points:.0e})",
    )
    size.add_argument(
        "--max-sorties",
        type=int,
        default=DEFAULTS.max_sorties,
        metavar="N",
        help=f"sorties the flight time needs with --endurance (default {DEFAULTS.max_sorties})",
    )


def options(args: argparse.Namespace) -> MissionOptions:
    """The parsed arguments as the library's options."""
    return MissionOptions(
        planning=plan_options(args),
        flight=FlightSettings(args.altitude, args.speed, args.simplify_tolerance, args.end),
        beacon=BeaconSettings(
            args.beacon,
            args.beacon_every,
            args.beacon_hold,
            args.beacon_command,
            args.relay,
            args.servo,
            args.pwm,
            args.script_id,
        ),
        limits=Limits(args.max_items, args.endurance, args.acceleration),
        firmware=args.firmware,
        fence=args.fence,
        clearance=args.clearance,
        size=SizeLimits(args.max_cells, args.max_points),
        max_sorties=args.max_sorties,
        allow_high=args.allow_high,
        home_amsl=args.home_amsl,
        grid_angle=args.grid_angle,
        localization=LocalizeSettings(range_m=args.range),
        target_share=args.target_share,
        placement=args.placement,
    )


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


def _duration(seconds: float) -> str:
    minutes = round(seconds / 60)
    if minutes < 60:
        return f"{seconds / 60:.1f} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def _coverage_line(coverage: dict, mixed: dict) -> str:
    """Cells that got a local trajectory, and the share of useful nodes in them."""
    c, share = coverage["cells"], coverage["useful_share_in_covered_cells"]
    small = mixed.get("skipped_too_small")
    return (
        f"covered cells: {c['empty']} empty + {c['mixed']} mixed (--mixed {mixed['mode']}"
        + (f"; {small} too small" if small else "")
        + f"), {coverage['useful_nodes_in_covered_cells']} useful nodes in them"
        + (f" ({100 * share:.1f} %)" if share is not None else "")
    )


def _bound(data: Mapping[str, Any]) -> str:
    """How far the plan is from what no plan beats: the sweep limit area(C_free) / r for
    transects, the certified lower bound of the global trajectory for the cells mode."""
    if "transects" in data:
        return f" ({data['transects']['length_over_sweep_limit']:.3f} x the sweep limit area / r)"
    g = data.get("global", {})
    if "gap_to_bound_pct" not in g:
        return ""
    return (
        f" (global {g['length_m']:.0f} m, {g['gap_to_bound_pct']:.1f} % above its certified "
        f"lower bound {g['certified_lower_bound_m']:.0f} m)"
    )


def summary(report: PlanReport) -> str:
    """The few lines `plan` prints without --json."""
    p, m = report.planning, report.mission
    c = p.cells
    lines = [
        f"{p.source}: {c.empty} empty / {c.mixed} mixed / {c.full} full cells at "
        f"{p.cell_size_m:g} m; {p.localizable_nodes} of {p.nodes} nodes localizable",
        f"trajectory: {p.method}, "
        f"{p.complete_length_m:.0f} m{_bound(p.data)}"
        + (" (not flown: placement localize)" if report.placement else ""),
        f"mission: {len(m.sorties)} sortie(s), {m.items} items, {m.length_m:.0f} m, about "
        f"{_duration(m.time_s)} at {m.speed_m_s:g} m/s; "
        f"beacon {m.beacon.mode}: {m.beacon.count} broadcasts",
    ]
    if report.localization is not None:
        lines.append(_localization_line(report.localization))
    lines += _target_lines(report)
    if "mixed" in p.data:  # the cells mode (transects sweep mixed cells' free part anyway)
        lines.append(_coverage_line(p.data["coverage"], p.data["mixed"]))
    lines.append(_clearance_line(m.clearance))
    angle = grid_angle_line(p.data["grid"])
    if angle:
        lines.insert(1, angle)
    if m.fence.polygons:
        f = m.fence
        lines.append(
            f"geofence: the largest sortie's takes {f.storage_vertices:g} of the "
            f"{f.capacity_vertices:g} vertices the autopilot stores"
        )
    lines += [
        f"  pocket left out ({q.reason}): {q.cells} cells, {q.area_m2:.0f} m^2 at "
        f"{q.lat:.6f}, {q.lon:.6f}"
        for q in p.pockets
    ]
    for k, s in enumerate(m.sorties, start=1):
        lines.append(
            f"  sortie {k}: {s.items} items, {s.length_m:.0f} m "
            f"({s.transit_m:.0f} m transit), {_duration(s.time_s)}"
            + (f" -> {', '.join(s.files)}" if s.files else "")
        )
    return "\n".join(lines)


def _localization_line(loc: LocalizationReport) -> str:
    """How many useful nodes (or how much of the free area) the virtual beacons localize."""
    heard = f"from {loc.beacons} virtual beacons, radio range {loc.settings.range_m:g} m"
    if loc.subject == "nodes":
        return f"localization: {loc.localized} of {loc.useful} useful nodes localized {heard}"
    share = 0.0 if loc.localized_share is None else loc.localized_share
    return f"localization: {share:.1%} of the covered area localized {heard}"


def _target_lines(report: PlanReport) -> list[str]:
    """What target_share chose, or what placement localize placed (nothing otherwise)."""
    loc, t, pl = report.localization, report.target, report.placement
    share = "-" if loc is None or loc.localizable_share is None else f"{loc.localizable_share:.1%}"
    lines = []
    if t is not None:
        c = t.chosen
        every = "" if c.beacon_every_m is None else f", beacon every {c.beacon_every_m:g} m"
        lines.append(
            f"target share {t.target:g}: {'chose' if t.reached else 'not reached; best'} r = "
            f"{c.resolution_m:g} m{every}, {share} localizable, {c.length_m:.0f} m "
            f"({len(t.tried)} candidate(s) tried)"
        )
    if pl is not None:
        lines.append(
            f"placement localize: {len(pl.points)} virtual beacon points (of {pl.candidates} "
            f"candidates {pl.lattice_m:g} m apart), tour {pl.length_m:.0f} m; {share} of the "
            f"{pl.targets} {pl.subject if pl.subject == 'nodes' else 'area samples'} localizable"
        )
    return lines


def _clearance_line(c: Clearance) -> str:
    def metres(value: float | None) -> str:
        return "no obstacle" if value is None else f"{value:.1f} m"

    return (
        f"clearance: {c.required_m:g} m required; the path keeps "
        f"{metres(c.min_to_obstacles_m)} from obstacles, {metres(c.min_to_fence_m)} from the fence"
    )


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except InputError as exc:
        raise with_flags(exc) from None


def _run(args: argparse.Namespace) -> int:
    chosen = options(args)
    chosen.check()
    base, inputs = _base(args), (args.area, *args.obstacles)
    formats = [] if args.dry_run else args.format
    for paths in output_paths(base, formats, 2, inputs).values():
        check_writable(paths[0])  # an unwritable place fails before planning
    for extra in (args.report, args.map):
        if extra:
            check_writable(extra)
    if args.map:
        map_format(args.map)
    scene = read_scene(args)
    plan = plan_mission(scene, chosen, progress)
    _note_cells_only(chosen.planning)  # after planning: a refused option gets one line only
    report = plan.write(base, formats, inputs) if formats else plan.report
    if args.map:
        write_map(plan, args.map)
    if home_amsl(chosen, scene) is None:  # said once the files exist, beside what they hold
        print(
            f"mission-gen plan: warning: {args.area}: no home altitude stated (--home-amsl, or a "
            f"3rd coordinate on the home point); home is {DEFAULT_HOME_AMSL_M:g} m AMSL, as "
            "QGroundControl plans without terrain data",
            file=sys.stderr,
        )
    _note_long_sorties(report)
    for path in report.mission.removed_stale_files:
        print(
            f"removed {path}: a sortie file of an earlier run under the same name", file=sys.stderr
        )
    emit_report(report, args.json, args.report)
    if not args.json:
        print(summary(report))
    return 0


# A multirotor's battery: about half an hour; past it the flight needs --endurance or a resume.
LONG_SORTIE_S = 30 * 60


def _note_long_sorties(report: PlanReport) -> None:
    """With no --endurance the mission store alone splits sorties, and the transects coverage
    fits the paper scene's 42 km into one: say so, and how to get battery-sized sorties."""
    m = report.mission
    longest = max((s.time_s for s in m.sorties), default=0.0)
    if m.limits.endurance_min is None and longest > LONG_SORTIE_S:
        print(
            f"mission-gen plan: note: the longest sortie flies {_duration(longest)}, more than "
            f"one battery lasts on most multirotors; --endurance MIN splits the mission into "
            "sorties of MIN minutes each",
            file=sys.stderr,
        )


def _note_cells_only(chosen: PlanOptions) -> None:
    """Transects have no global trajectory, local pattern or pockets of empty cells: a user who
    set those options should hear that they shaped nothing."""
    if chosen.coverage != "transects":
        return
    unused = [
        flag
        for flag, value, default in (
            ("--planner", chosen.planner, DEFAULTS.planning.planner),
            ("--planner-param", chosen.planner_params, DEFAULTS.planning.planner_params),
            ("--local", chosen.local, DEFAULTS.planning.local),
            ("--min-pocket", chosen.min_pocket, DEFAULTS.planning.min_pocket),
        )
        if value != default
    ]
    if unused:
        print(
            f"mission-gen plan: note: {', '.join(unused)} only shape --coverage cells; the "
            "transects coverage ignores them",
            file=sys.stderr,
        )

"""`mission-gen replay LOG.tlog`: audit a flight log against the area and the plan.

Exit 0 for a clean flight, 1 if it broke a rule (inside an obstacle, outside the area or a plan
fence, flown far from the area), 2 for unreadable input.
"""

from __future__ import annotations

import argparse
import sys

from geo.errors import InputError
from mission.cli.common import add_obstacles_argument, non_negative


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="LOG", help="telemetry log (.tlog) of any MAVLink autopilot")
    parser.add_argument("--area", metavar="AREA", help="GeoJSON scene: the area and its obstacles")
    add_obstacles_argument(parser)
    parser.add_argument(
        "--plan", metavar="MISSION", help="the planned mission (.plan or .waypoints)"
    )
    parser.add_argument(
        "--tolerance",
        type=non_negative,
        default=0.5,
        metavar="M",
        help="positions this close to the area or a plan fence line count as on it "
        "(GPS accuracy; default 0.5 m); obstacles have none: any entry counts",
    )
    parser.add_argument(
        "--clearance",
        type=non_negative,
        metavar="M",
        help="also report the time spent closer than M metres to an obstacle",
    )
    parser.add_argument("--json", action="store_true", help="the audit as JSON on stdout")


def run(args: argparse.Namespace) -> int:
    from mission.cli.common import emit_report
    from mission.logs.replay import audit, summary_lines
    from mission.logs.tlog import read_tlog

    scene = mission = None
    if args.obstacles and not args.area:
        raise InputError("--obstacles needs --area (the area they lie in)")
    if args.area:
        from geo.scene import load_scene

        scene = load_scene(args.area, args.obstacles)
    if args.plan:
        from mission.formats import read_mission

        mission = read_mission(args.plan)
    report = audit(read_tlog(args.log), scene, mission, args.tolerance, args.clearance)
    if args.json:
        emit_report(report, True)
    else:
        print("\n".join(summary_lines(report)))
    if report["truncated"]:
        print(
            f"mission-gen replay: warning: {args.log}: ends inside a record (truncated); "
            "audited what came before",
            file=sys.stderr,
        )
    return 0 if report["clean"] else 1

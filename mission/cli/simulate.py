"""`mission-gen simulate MISSION`: fly a .plan or .waypoints offline against the kinematic vehicle.

Prints flight time, distance, beacon broadcasts and items reached; --tlog records the flight as
the vehicle's telemetry. The flight ends on landing, at the end of the mission (hovering) or once
a NAV_LOITER_UNLIM item is reached and held (ended: loiter; a real vehicle would stay there).
Exit 0 when every item was reached, 1 when not (time limit, a loop, an item the vehicle could not
reach), 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from mission.atomic import check_writable
from mission.cli.common import (
    airframe_speed,
    emit_report,
    non_negative,
    positive,
    progress,
    wind_vector,
)
from mission.fly.sim import DEFAULT_MAX_TIME_S


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mission", metavar="MISSION", help="a .plan (QGroundControl) or .waypoints (QGC WPL 110) file")
    parser.add_argument("--tlog", metavar="PATH", help="record the flight as a telemetry log (.tlog)")
    parser.add_argument("--json", action="store_true", help="the report as JSON on stdout")
    parser.add_argument("--seed", type=int, default=0, help="random seed for GPS noise (default 0)")
    parser.add_argument("--wind", type=wind_vector, default=(0.0, 0.0), metavar="E,N",
                        help="constant wind in m/s blowing towards east, north (default 0,0)")
    parser.add_argument("--gps-noise", type=non_negative, default=0.0, metavar="M",
                        help="standard deviation of the GPS position error in metres (default 0)")
    parser.add_argument("--speed", type=airframe_speed, metavar="M/S",
                        help="cruise speed (default: the mission's cruiseSpeed)")
    parser.add_argument("--max-time", type=positive, default=DEFAULT_MAX_TIME_S, metavar="S",
                        help="stop after this many simulated seconds (default 21600)")


def run(args: argparse.Namespace) -> int:
    from mission.fly.dynamics import VehicleParams
    from mission.fly.sim import fly, report
    from mission.formats import read_mission

    if args.tlog:
        check_writable(args.tlog)
    mission = read_mission(args.mission)
    params = VehicleParams(speed=mission.cruise_speed)
    if args.speed:
        params = replace(params, speed=args.speed, max_speed=max(params.max_speed, args.speed))
    flight = fly(mission, params, seed=args.seed, wind=args.wind, gps_noise_m=args.gps_noise,
                 max_time_s=args.max_time, progress=progress)
    result = report(flight)
    if args.tlog:
        from mission.logs.tlog import write_flight_tlog

        result["tlog"] = {"path": args.tlog, "records": write_flight_tlog(flight, args.tlog)}
    if args.json:
        emit_report(result, True)
    else:
        _print(result)
    for text in result["warnings"]:
        print(f"mission-gen simulate: warning: {text}", file=sys.stderr)
    return 0 if not result["items_not_reached"] and result["ended"] != "time limit" else 1


def _print(r: dict) -> None:
    minutes = r["flight_time_s"] / 60.0
    print(f"mission: {r['mission']} ({r['firmware']}, {r['items']} items)")
    print(f"flight time: {r['flight_time_s']:.1f} s ({minutes:.1f} min), ended: {r['ended']}")
    print(f"distance: {r['distance_m']:.1f} m, max altitude {r['max_alt_m']:.1f} m")
    print(f"items reached: {r['items_reached']}/{r['items']}"
          + (f", not reached: {r['items_not_reached'][:20]}" if r["items_not_reached"] else ""))
    by = ", ".join(f"{k} {v}" for k, v in r["beacon_commands"].items())
    print(f"beacon broadcasts: {r['beacon_broadcasts']}" + (f" ({by})" if by else ""))
    if "tlog" in r:
        print(f"tlog: {r['tlog']['path']} ({r['tlog']['records']} records)")

"""`mission-gen simulate MISSION...`: fly .plan / .waypoints files offline, one after the other.

Several files, or the base name of a split plan (OUT: OUT_1.plan .. OUT_N.plan), are flown in
order, each sortie from home with a fresh battery, and reported each, then in total; --tlog
PATH then writes one log per sortie, PATH_1.tlog .. PATH_N.tlog (the sortie files' naming).

Prints flight time, distance, beacon broadcasts and items reached; --tlog records the flight as
the vehicle's telemetry. The flight ends on landing, at the end of the mission (hovering) or once
a NAV_LOITER_UNLIM item is reached and held (ended: loiter; a real vehicle would stay there).
Exit 0 when every item of every sortie was reached, 1 when not (time limit, a loop, an item the
vehicle could not reach), 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from mission.atomic import check_writable
from mission.cli.common import (
    add_conditions_arguments,
    airframe_speed,
    emit_report,
    positive,
    progress,
)
from mission.fly.sim import DEFAULT_MAX_TIME_S
from mission.model import Mission


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "mission",
        metavar="MISSION",
        nargs="+",
        help=".plan (QGroundControl) or .waypoints (QGC WPL 110) files, or the "
        "base name of a split plan (OUT: OUT_1.plan .. OUT_N.plan), flown "
        "in order",
    )
    parser.add_argument(
        "--tlog",
        metavar="PATH",
        help="record the flight as a telemetry log (.tlog; PATH_k.tlog per sortie)",
    )
    parser.add_argument("--json", action="store_true", help="the report as JSON on stdout")
    parser.add_argument("--seed", type=int, default=0, help="random seed for GPS noise (default 0)")
    add_conditions_arguments(parser)
    parser.add_argument(
        "--speed",
        type=airframe_speed,
        metavar="M/S",
        help="cruise speed (default: the mission's cruiseSpeed)",
    )
    parser.add_argument(
        "--max-time",
        type=positive,
        default=DEFAULT_MAX_TIME_S,
        metavar="S",
        help="stop after this many simulated seconds (default 21600)",
    )


def run(args: argparse.Namespace) -> int:
    from mission.formats import read_mission
    from mission.formats.sortie_set import mission_files, sortie_paths

    missions = [read_mission(path) for path in mission_files(args.mission)]
    tlogs: list[str | None] = [None] * len(missions)
    if args.tlog:
        tlog = Path(args.tlog)
        tlogs = [str(p) for p in sortie_paths(tlog.with_suffix(""), tlog.suffix, len(missions))]
        for path in tlogs:
            check_writable(path)
    results = [_fly_one(args, mission, path) for mission, path in zip(missions, tlogs)]
    result = results[0] if len(results) == 1 else _total(results)
    if args.json:
        emit_report(result, True)
    else:
        for k, r in enumerate(results, start=1):
            if len(results) > 1:
                print(f"sortie {k} of {len(results)}:")
            _print(r)
        if len(results) > 1:
            _print_total(result)
    for r in results:
        for text in r["warnings"]:
            print(f"mission-gen simulate: {r['mission']}: warning: {text}", file=sys.stderr)
    return 0 if all(_flown(r) for r in results) else 1


def _fly_one(args: argparse.Namespace, mission: Mission, tlog: str | None) -> dict[str, Any]:
    """Fly one sortie and report it (and write its log)."""
    from mission.fly.dynamics import VehicleParams
    from mission.fly.sim import fly, report

    params = VehicleParams(speed=mission.cruise_speed)
    if args.speed:
        params = replace(params, speed=args.speed, max_speed=max(params.max_speed, args.speed))
    flight = fly(
        mission,
        params,
        seed=args.seed,
        wind=args.wind,
        gps_noise_m=args.gps_noise,
        max_time_s=args.max_time,
        progress=progress,
    )
    result = report(flight)
    if tlog:
        from mission.logs.tlog import write_flight_tlog

        result["tlog"] = {"path": tlog, "records": write_flight_tlog(flight, tlog)}
    return result


def _flown(r: dict[str, Any]) -> bool:
    return not r["items_not_reached"] and r["ended"] != "time limit"


def _total(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Several sorties: each one's report and the sums over them."""

    def total(key: str) -> float:
        return round(sum(r[key] for r in results), 2)

    return {
        "sorties": results,
        "battery_swaps": len(results) - 1,
        "flight_time_s": total("flight_time_s"),
        "distance_m": total("distance_m"),
        "items": int(total("items")),
        "items_reached": int(total("items_reached")),
        "beacon_broadcasts": int(total("beacon_broadcasts")),
        "all_flown": all(_flown(r) for r in results),
    }


def _print_total(t: dict[str, Any]) -> None:
    print(
        f"all {len(t['sorties'])} sorties ({t['battery_swaps']} battery swaps):"
        f" {t['flight_time_s'] / 60.0:.1f} min flying, {t['distance_m']:.1f} m,"
        f" {t['items_reached']}/{t['items']} items reached,"
        f" {t['beacon_broadcasts']} beacon broadcasts"
    )


def _print(r: dict) -> None:
    minutes = r["flight_time_s"] / 60.0
    print(f"mission: {r['mission']} ({r['firmware']}, {r['items']} items)")
    print(f"flight time: {r['flight_time_s']:.1f} s ({minutes:.1f} min), ended: {r['ended']}")
    print(f"distance: {r['distance_m']:.1f} m, max altitude {r['max_alt_m']:.1f} m")
    print(
        f"items reached: {r['items_reached']}/{r['items']}"
        + (f", not reached: {r['items_not_reached'][:20]}" if r["items_not_reached"] else "")
    )
    by = ", ".join(f"{k} {v}" for k, v in r["beacon_commands"].items())
    print(f"beacon broadcasts: {r['beacon_broadcasts']}" + (f" ({by})" if by else ""))
    if "tlog" in r:
        print(f"tlog: {r['tlog']['path']} ({r['tlog']['records']} records)")

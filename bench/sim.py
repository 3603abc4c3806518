"""Offline simulation speed: simulated seconds per wall second on the paper scenario's 20 m mission.

Plans the scenario at l = 20 m with `mission-gen plan` (its sorties), then flies every sortie
with mission.fly.sim.fly (10 Hz samples), and again with the .tlog recording `simulate --tlog` adds.
Goal: over 1000x real time. The upload benchmark (650 items to sim-vehicle) is bench/upload.py.

    /work/venv/bin/python bench/sim.py [--scene PATH] [--cell-size 20]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from mission.cli import main as cli  # noqa: E402
from mission.fly.sim import fly, report  # noqa: E402
from mission.formats import read_mission  # noqa: E402
from mission.logs.tlog import write_flight_tlog  # noqa: E402

GOAL = 1000.0
DEFAULT_SCENE = ROOT / "examples" / "paper_fig2.geojson"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--cell-size", type=float, default=20.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "mission.plan"
        if cli(["plan", str(args.scene), "--cell-size", str(args.cell_size), "-o", str(out)]) != 0:
            return 1
        sorties = sorted(Path(tmp).glob("mission*.plan"))
        missions = [read_mission(p) for p in sorties]
        items = sum(len(m.items) for m in missions)
        print(f"paper scenario, l = {args.cell_size:g} m: {len(missions)} sorties, {items} items")

        sim_s = wall_s = wall_tlog_s = 0.0
        reached = total = beacons = 0
        for m in missions:
            t0 = time.perf_counter()
            flight = fly(m)
            wall_s += time.perf_counter() - t0
            write_flight_tlog(flight, Path(tmp) / "flight.tlog")
            wall_tlog_s += time.perf_counter() - t0
            r = report(flight)
            sim_s += r["flight_time_s"]
            reached += r["items_reached"]
            total += r["items"]
            beacons += r["beacon_broadcasts"]
    print(
        f"simulated {sim_s:.0f} s of flight ({sim_s / 3600:.2f} h), {reached}/{total} items reached, "
        f"{beacons} beacon broadcasts"
    )
    for label, wall in (("fly (10 Hz track)", wall_s), ("fly + .tlog", wall_tlog_s)):
        ratio = sim_s / wall
        verdict = "meets" if ratio >= GOAL else "MISSES"
        print(
            f"{label:18s}: {wall:6.2f} s wall -> {ratio:7.0f}x real time ({ratio / GOAL:.1f}x the {GOAL:.0f}x goal: "
            f"{verdict})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Planning benchmark (not a test): times every stage and the peak memory of each case.

    /work/venv/bin/python bench/planning.py

Cases, each in its own process so that its peak RSS is its own:
  paper  the paper's scenario (examples/paper_fig2.geojson) at 20 m cells;
  large  a generated 4 km x 4 km area with 200 random convex obstacles at 10 m (~160,000 cells).
Each case runs every registered planner (planning.routes.PLANNERS, at its default parameters) and
every registered local pattern (planning.patterns.PATTERNS) at r = 5 m; a planner that refuses the
graph (the ant colony above its vertex limit) is listed as skipped with its reason.
Goals on this machine: large decompose + graph + greedy < 10 s total and < 1.5 GB peak; the ant
colony on the paper scenario at 20 m < 5 s. Baseline, measured in the same run on the same graph:
scipy's compiled depth-first order (a lower bound for any traversal of the graph).
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

import numpy as np
import shapely
from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)
from scipy.sparse import csgraph
from shapely.geometry import box

from geo.scene import load_scene  # noqa: E402
from planning.cells import decompose  # noqa: E402
from planning.graph import build_graph  # noqa: E402
from planning.patterns import PATTERNS  # noqa: E402
from planning.routes import PLANNERS  # noqa: E402
from planning.trajectory import complete_trajectory  # noqa: E402
from planning.workspace import Workspace  # noqa: E402

GOALS = {"large: decompose+graph+greedy": 10.0, "paper: aca": 5.0}
MEMORY_GOAL_MB = 1536.0


def large_workspace(seed: int = 0) -> Workspace:
    """4 km x 4 km, 200 random convex obstacles 20-150 m across (deterministic in the seed)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 4000, size=(200, 2))
    sizes = rng.uniform(20, 150, size=200)
    obstacles = [
        shapely.convex_hull(shapely.multipoints(c + s * (rng.random((6, 2)) - 0.5)))
        for c, s in zip(centres, sizes)
    ]
    return Workspace(
        box(0, 0, 4000, 4000), np.array(obstacles, dtype=object), source=f"generated(seed={seed})"
    )


def timed(label: str, times: dict[str, float], fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    times[label] = time.perf_counter() - t
    return out


def run_case(case: str) -> dict:
    if case == "paper":
        scene = load_scene(ROOT / "examples" / "paper_fig2.geojson")
        ws, cell_size = Workspace.from_scene(scene, scene.frame()), 20.0
    else:
        seed = 0
        while True:  # the paper's assumption 3: retry seeds until the empty cells are connected
            ws, cell_size = large_workspace(seed), 10.0
            if build_graph(decompose(ws, cell_size)).components()[0] == 1:
                break
            seed += 1
    times: dict[str, float] = {}
    grid = timed("decompose", times, decompose, ws, cell_size)
    graph = timed("graph", times, build_graph, grid)
    timed(
        "baseline: scipy depth_first_order",
        times,
        csgraph.depth_first_order,
        graph.matrix,
        0,
        directed=False,
    )
    backtracks, skipped = {}, {}
    for name, planner in PLANNERS.items():
        try:
            walk = timed(name, times, planner, graph)
        except ValueError as exc:
            skipped[name] = str(exc)
            continue
        backtracks[name] = len(walk) - graph.n
        for local, pattern in PATTERNS.items():
            label = f"complete ({name}, {local})"
            timed(label, times, complete_trajectory, graph, walk, pattern, 5.0)
    return {
        "case": case,
        "source": ws.source,
        "cells": grid.size,
        "vertices": graph.n,
        "counts": grid.counts(),
        "backtracks": backtracks,
        "skipped": skipped,
        "times_s": times,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def local_pattern_rows(r: float = 5.0) -> list[dict]:
    """Every registered local pattern on the paper's scenario at 50, 25, 20 and 10 m cells, on
    the greedy walk (the default planner): the time of the complete trajectory, and its true
    length over the sweep limit n l^2 / r (the length of lanes r apart over the n empty cells,
    no turns, no transits). Baseline: SCAN's time on the same walk in the same run."""
    scene = load_scene(ROOT / "examples" / "paper_fig2.geojson")
    ws = Workspace.from_scene(scene, scene.frame())
    rows = []
    for cell_size in (50.0, 25.0, 20.0, 10.0):
        graph = build_graph(decompose(ws, cell_size))
        walk = PLANNERS["greedy"](graph)
        limit = graph.n * cell_size**2 / r
        for local, pattern in PATTERNS.items():
            times: dict[str, float] = {}
            traj = timed(local, times, complete_trajectory, graph, walk, pattern, r)
            rows.append({"cell_size": cell_size, "local": local, "seconds": times[local],
                         "points": len(traj.points), "sweep_ratio": traj.length / limit})  # fmt: skip
    return rows


def print_local_pattern_rows(rows: list[dict]) -> None:
    print("local patterns (paper scenario, greedy walk, r = 5 m; time ratio to SCAN's):")
    base = {row["cell_size"]: row["seconds"] for row in rows if row["local"] == "scan"}
    for row in rows:
        ratio = row["seconds"] / base[row["cell_size"]] if row["cell_size"] in base else math.nan
        print(
            f"  {row['cell_size']:4g} m {row['local']:<12} {row['seconds']:7.3f} s {ratio:5.2f} x"
            f"  {row['points']:7d} points  length / (n l^2/r) {row['sweep_ratio']:.3f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--case", choices=("paper", "large"), help="run one case here and print JSON"
    )
    args = parser.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case)))
        return 0
    results = {}
    for case in ("paper", "large"):
        out = subprocess.run(
            [sys.executable, __file__, "--case", case], check=True, capture_output=True, text=True
        )
        results[case] = json.loads(out.stdout)
    for case, r in results.items():
        t = r["times_s"]
        base = t["baseline: scipy depth_first_order"]
        print(
            f"{case}: {r['source']}, {r['cells']} cells, {r['vertices']} empty, {r['counts']}, "
            f"backtracks {r['backtracks']}, peak RSS {r['peak_rss_mb']:.0f} MB"
        )
        for name, why in r["skipped"].items():
            print(f"  {name:<36} skipped: {why}")
        for label, seconds in t.items():
            ratio = f"{seconds / base:8.1f} x baseline" if not label.startswith("baseline") else ""
            print(f"  {label:<36} {seconds:8.3f} s  {ratio}")
    large, paper = results["large"]["times_s"], results["paper"]["times_s"]
    measured = {
        "large: decompose+graph+greedy": large["decompose"] + large["graph"] + large["greedy"],
        "paper: aca": paper["aca"],
    }
    print("goals:")
    for label, goal in GOALS.items():
        value = measured[label]
        print(f"  {label:<36} {value:8.3f} s  goal {goal:g} s  ratio {value / goal:.2f}")
    peak, goal = results["large"]["peak_rss_mb"], MEMORY_GOAL_MB
    print(f"  {'large: peak RSS':<36} {peak:8.0f} MB goal {goal:g} MB  ratio {peak / goal:.2f}")
    print_local_pattern_rows(local_pattern_rows())
    return 0


if __name__ == "__main__":
    sys.exit(main())

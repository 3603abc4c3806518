"""Sweep benchmark (not a test): mission.sweep.run_sweep in one process and in two.

    python bench/sweep.py

Scene: the paper's (examples/paper_fig2.geojson), cell sizes 20, 25, .., 60 m, greedy and DFS
(18 plan_mission calls). Baseline, measured in the same run: --jobs 1. Goal on a machine with 2
free cores: --jobs 2 in at most 0.7 x the baseline (the pool's start-up, about a second per
spawned worker, is part of it). The rows of both runs must be identical.
"""

from __future__ import annotations

import sys
import time

from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from geo.scene import load_scene  # noqa: E402
from mission.plan import MissionOptions  # noqa: E402
from mission.sweep.run import Axes, run_sweep  # noqa: E402

GOAL_RATIO = 0.7
AXES = Axes(tuple(float(v) for v in range(20, 61, 5)), (5.0,), ("greedy", "dfs"), ("scan",), (0,))


def main() -> int:
    scene = load_scene(ROOT / "examples" / "paper_fig2.geojson")
    combinations = AXES.combinations(scene, MissionOptions())
    times, results = {}, {}
    for jobs in (1, 2):
        t = time.perf_counter()
        results[jobs] = run_sweep(combinations, jobs)
        times[jobs] = time.perf_counter() - t
    same = results[1] == results[2]
    ratio = times[2] / times[1]
    print(f"{len(combinations)} combinations of the paper's scene (rows identical: {same})")
    print(f"  baseline: --jobs 1   {times[1]:7.2f} s")
    print(f"  --jobs 2             {times[2]:7.2f} s  {ratio:5.2f} x baseline  goal {GOAL_RATIO:g}")
    return 0 if same and ratio <= GOAL_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())

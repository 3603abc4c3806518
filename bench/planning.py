"""Planning benchmark (not a test): times every stage and the peak memory of each case.

    /work/venv/bin/python bench/planning.py

Cases, each in its own process so that its peak RSS is its own:
  paper  the paper's scenario (examples/paper_fig2.geojson) at 20 m cells, and the best planner
         at 50 / 25 / 20 m beside fast-tsp's own tour on the shortest-path closure;
  large  a generated 4 km x 4 km area with 200 random convex obstacles at 10 m (~160,000 cells);
  huge   a generated 10 km x 10 km area, the same density of obstacles, at 10 m (10^6 cells):
         decompose, graph and the best planner only.
Plan rows (`--plan CASE` runs one here): the large and huge scenes written as GeoJSON and
planned end to end by mission.plan.plan_mission (cells coverage, best planner, shortest
backtracks, size.max_points raised to PLAN_MAX_POINTS, as the default refuses the huge scene,
every other option plan's default), every sortie file written to a temporary
directory: seconds (reading the file to the last sortie written), peak RSS, sorties, items, and
best / (n - 1) l of the flown global walk. Goals: huge < 60 s and < 2 GB, large < 15 s.
Each case runs every registered planner (planning.routes.PLANNERS, at its default parameters) and
every registered local pattern (planning.patterns.PATTERNS) at r = 5 m; a planner that refuses the
graph (the ant colony above its vertex limit) is listed as skipped with its reason.
Mumbai rows (mumbai_rows, each cell size in its own process): the OpenStreetMap quarter
(examples/mumbai_buildings.geojson, --area-from-bounds 30, --clearance 3) planned and written at
10 and 5 m cells at plan's defaults (transects): seconds and peak RSS, against the same plan
without a fence (the baseline: the ratio is what the fence per sortie costs), sorties, the largest
sortie fence against ArduPilot's storage, and the coverage of the reachable free area (share of
C_free within r/2 of the legs flown with the trigger on, read back from the written files).
Mixed rows (`--mixed` prints only these): `--mixed cover` against skip on the paper's scenario
at 50 / 25 / 20 / 10 m, clearance 3 m: seconds, length and the useful nodes in covered cells.
Goals on this machine: large decompose + graph + greedy < 10 s total and < 1.5 GB peak, with best
< 15 s; the ant
colony on the paper scenario at 20 m < 5 s; best < 3 s at each paper cell size; huge: decompose +
graph + best < 60 s, < 2 GB peak, best within 5 % of (n - 1) l. Baseline, measured in the same run on the same graph:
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
from pathlib import Path

import numpy as np
import shapely
from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)
from scipy.sparse import csgraph
from shapely.geometry import box

from geo.scene import load_scene  # noqa: E402
from planning.cells import decompose  # noqa: E402
from planning.graph import build_graph  # noqa: E402
from planning.patterns import PATTERNS  # noqa: E402
from planning.routes import PLANNERS, best  # noqa: E402
from planning.routes.walk import walk_length  # noqa: E402
from planning.trajectory import complete_trajectory  # noqa: E402
from planning.workspace import Workspace  # noqa: E402

GOALS = {
    "large: decompose+graph+greedy": 10.0,
    "paper: aca": 5.0,
    "paper: best (50 m)": 3.0,
    "paper: best (25 m)": 3.0,
    "paper: best (20 m)": 3.0,
    "large: decompose+graph+best": 15.0,
    "huge: decompose+graph+best": 60.0,
}
MEMORY_GOAL_MB = {"large": 1536.0, "huge": 2048.0}
PLAN_GOAL_S = {"large": 15.0, "huge": 60.0}  # plan_mission + write, the whole library path
PLAN_MEMORY_GOAL_MB = 2048.0
PLAN_MAX_POINTS = 1e7  # size.max_points of the plan rows (plan's default refuses the huge one)
BEST_GOAL = 0.05  # huge: best's true length at most 5 % above (n - 1) l
SIZES_KM = {"large": 4.0, "huge": 10.0}


def large_workspace(seed: int = 0, km: float = 4.0) -> Workspace:
    """km x km, 200 random convex obstacles 20-150 m across per 16 km^2 (deterministic in the
    seed)."""
    side, count = 1000.0 * km, round(200 * km * km / 16)
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, side, size=(count, 2))
    sizes = rng.uniform(20, 150, size=count)
    obstacles = [
        shapely.convex_hull(shapely.multipoints(c + s * (rng.random((6, 2)) - 0.5)))
        for c, s in zip(centres, sizes)
    ]
    return Workspace(
        box(0, 0, side, side),
        np.array(obstacles, dtype=object),
        source=f"generated({km:g} km, seed={seed})",
    )


def write_scene(ws: Workspace, path: Path) -> Path:
    """The workspace as a GeoJSON area with obstacles (lon/lat of a frame centred on it), so
    that the plan rows read a file as `mission-gen plan` does."""
    from shapely.geometry import mapping

    from geo.frame import LocalFrame

    frame = LocalFrame(36.0, 120.12)
    c = ws.area.centroid
    polygons = np.array([ws.area, *ws.obstacles], dtype=object)
    lonlat = shapely.transform(polygons, lambda xy: _wgs84(frame, xy - [c.x, c.y]))
    roles = ["area"] + ["obstacle"] * len(ws.obstacles)
    features = [
        {"type": "Feature", "properties": {"role": role}, "geometry": mapping(g)}
        for role, g in zip(roles, lonlat)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def _wgs84(frame, xy: np.ndarray) -> np.ndarray:
    return np.column_stack(frame.to_wgs84(xy[:, 0], xy[:, 1]))


def run_plan(case: str) -> dict:
    """One plan row: the generated scene of `case` planned and written end to end."""
    import tempfile

    from geo.errors import InputError
    from mission.plan import MissionOptions, plan_mission
    from planning.estimate import SizeLimits
    from planning.pipeline import PlanOptions

    cell = 10.0
    planning = PlanOptions(cell_size=cell, planner="best", backtrack="shortest", coverage="cells")
    # plan's default size.max_points (2e6) refuses the huge scene (3.9e6 broadcasts) before any
    # work; the row lifts it to measure the whole path, and says so (`max_points`).
    size = SizeLimits(max_points=PLAN_MAX_POINTS)
    with tempfile.TemporaryDirectory() as d:
        scene = write_scene(large_workspace(0, SIZES_KM[case]), Path(d) / f"{case}.geojson")
        (Path(d) / "out").mkdir()
        t = time.perf_counter()
        try:
            result = plan_mission(scene, MissionOptions(planning=planning, size=size))
        except InputError as exc:  # plan's size limits: the row says so
            return {"case": case, "refused": str(exc), "seconds": time.perf_counter() - t}
        report = result.write(Path(d) / "out" / case)
        seconds = time.perf_counter() - t
        written = sum(1 for _ in (Path(d) / "out").glob("*.plan"))
    graph = result.result.graph
    return {
        "case": case,
        "max_points": PLAN_MAX_POINTS,
        "seconds": seconds,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "sorties": len(result.sorties),
        "written": written,
        "items": report.mission.items,
        "vertices": graph.n,
        "best_over_lower": walk_length(graph, result.result.walk) / ((graph.n - 1) * cell),
        "timing_s": {**result.report.planning.data["timing_s"], **vars(report.mission.timing_s)},
    }


def plan_rows() -> None:
    """Print the plan rows, each case in its own process (its own peak RSS)."""
    print("plan end to end (plan_mission + write, --coverage cells --planner best, cells 10 m):")
    for case in ("large", "huge"):
        out = subprocess.run(
            [sys.executable, __file__, "--plan", case], check=True, capture_output=True, text=True
        )
        r = json.loads(out.stdout)
        if "refused" in r:
            print(f"  {case}: refused after {r['seconds']:.1f} s: {r['refused']}")
            continue
        stages = ", ".join(f"{k} {v:.1f}" for k, v in r["timing_s"].items())
        print(
            f"  {case}: {r['seconds']:6.1f} s (goal {PLAN_GOAL_S[case]:g} s, ratio "
            f"{r['seconds'] / PLAN_GOAL_S[case]:.2f}), peak RSS {r['peak_rss_mb']:.0f} MB (ratio "
            f"{r['peak_rss_mb'] / PLAN_MEMORY_GOAL_MB:.2f} of {PLAN_MEMORY_GOAL_MB:g}), "
            f"{r['sorties']} sorties ({r['written']} files), {r['items']} items, "
            f"{r['vertices']} empty cells, best {r['best_over_lower']:.4f} x (n-1) l "
            f"(size.max_points {r['max_points']:g})"
        )
        print(f"    stages (s): {stages}")


def baseline(graph, times: dict[str, float]) -> None:
    """The baseline every time is printed against: scipy's compiled depth-first order."""
    timed(
        "baseline: scipy depth_first_order",
        times,
        csgraph.depth_first_order,
        graph.matrix,
        0,
        directed=False,
    )


def best_rows(ws: Workspace, times: dict[str, float]) -> dict[str, dict[str, float]]:
    """The best planner at the paper's cell sizes, and fast-tsp's own tour on the closure of the
    same graph (the reference, same budget), as true length / (n - 1) l."""
    rows = {}
    for size in (50.0, 25.0, 20.0):
        graph = build_graph(decompose(ws, size))
        walk = timed(f"best ({size:g} m)", times, best.plan, graph)
        tour = timed(f"fast-tsp closure tour ({size:g} m)", times, best.closure_walk, graph)
        lower = (graph.n - 1) * size
        rows[f"{size:g} m"] = {
            "best": walk_length(graph, walk) / lower,
            "fast-tsp": walk_length(graph, tour) / lower,
            "backtracks": len(walk) - graph.n,
        }
    return rows


def run_huge() -> dict:
    """10^6 cells: decompose, graph and best, and how far best is above (n - 1) l."""
    times: dict[str, float] = {}
    seed = 0
    while True:  # the paper's assumption 3, as for the large case
        ws = large_workspace(seed, SIZES_KM["huge"])
        grid = timed("decompose", times, decompose, ws, 10.0)
        graph = timed("graph", times, build_graph, grid)
        if graph.components()[0] == 1:
            break
        seed += 1
    baseline(graph, times)
    walk = timed("best", times, best.plan, graph)
    return {
        "case": "huge",
        "source": ws.source,
        "cells": grid.size,
        "vertices": graph.n,
        "counts": grid.counts(),
        "best_over_lower": walk_length(graph, walk) / ((graph.n - 1) * 10.0),
        "backtracks": {"best": len(walk) - graph.n},
        "skipped": {},
        "times_s": times,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def timed(label: str, times: dict[str, float], fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    times[label] = time.perf_counter() - t
    return out


def run_case(case: str) -> dict:
    if case == "huge":
        return run_huge()
    if case == "paper":
        scene = load_scene(ROOT / "examples" / "paper_fig2.geojson")
        ws, cell_size = Workspace.from_scene(scene, scene.frame()), 20.0
    else:
        seed = 0
        while True:  # the paper's assumption 3: retry seeds until the empty cells are connected
            ws, cell_size = large_workspace(seed, SIZES_KM[case]), 10.0
            if build_graph(decompose(ws, cell_size)).components()[0] == 1:
                break
            seed += 1
    times: dict[str, float] = {}
    grid = timed("decompose", times, decompose, ws, cell_size)
    graph = timed("graph", times, build_graph, grid)
    baseline(graph, times)
    backtracks, skipped, over_lower = {}, {}, {}
    rows = best_rows(ws, times) if case == "paper" else {}
    for name, planner in PLANNERS.items():
        try:
            walk = timed(name, times, planner, graph)
        except ValueError as exc:
            skipped[name] = str(exc)
            continue
        backtracks[name] = len(walk) - graph.n
        over_lower[name] = walk_length(graph, walk) / ((graph.n - 1) * cell_size)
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
        "over_lower": over_lower,
        "skipped": skipped,
        "best": rows,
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


def mixed_rows(r: float = 5.0) -> list[dict]:
    """`--mixed cover` against `--mixed skip` (the baseline, same run, same scene) on the paper's
    scenario at plan's 3 m clearance: planning seconds, complete length, and the share of the
    useful nodes in covered cells."""
    from planning.pipeline import PlanOptions, plan

    scene = load_scene(ROOT / "examples" / "paper_fig2.geojson")
    ws = Workspace.from_scene(scene, scene.frame(), 3.0)
    rows = []
    for cell_size in (50.0, 25.0, 20.0, 10.0):
        row: dict = {"cell_size": cell_size}
        for mode in ("skip", "cover"):
            options = PlanOptions(cell_size=cell_size, planner="greedy", resolution=r, mixed=mode)
            t = time.perf_counter()
            res = plan(ws, options)
            row[mode] = {
                "seconds": time.perf_counter() - t,
                "length_m": res.trajectory.length,
                "share": res.report["coverage"]["useful_share_in_covered_cells"],
                "mixed": res.report["coverage"]["cells"]["mixed"],
            }
        rows.append(row)
    return rows


def print_mixed_rows(rows: list[dict]) -> None:
    print("mixed cells (paper scenario, greedy, clearance 3 m; cover against skip, same run):")
    for row in rows:
        s, c = row["skip"], row["cover"]
        print(
            f"  {row['cell_size']:4g} m  cover {c['seconds']:6.2f} s = {c['seconds'] / s['seconds']:4.2f}"
            f" x skip, length {c['length_m'] / s['length_m']:.2f} x, {c['mixed']} mixed cells"
            f" covered, useful nodes in covered cells {100 * c['share']:.1f} %"
            f" (skip {100 * s['share']:.1f} %)"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--case", choices=("paper", "large", "huge"), help="run one case here and print JSON"
    )
    parser.add_argument("--mixed", action="store_true", help="print only the mixed-cell rows")
    parser.add_argument(
        "--plan",
        choices=("large", "huge", "rows"),
        help="one plan row as JSON, or rows: print both",
    )
    parser.add_argument("--mumbai", nargs=2, metavar=("CELL", "FENCE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case)))
        return 0
    if args.mixed:
        print_mixed_rows(mixed_rows())
        return 0
    if args.plan == "rows":
        plan_rows()
        return 0
    if args.plan:
        print(json.dumps(run_plan(args.plan)))
        return 0
    if args.mumbai:
        print(json.dumps(run_mumbai(float(args.mumbai[0]), args.mumbai[1] == "fence")))
        return 0
    results = {}
    for case in ("paper", "large", "huge"):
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
        for size, row in r.get("best", {}).items():
            print(
                f"  best at {size}: {row['best']:.4f} x (n-1) l, fast-tsp's closure tour "
                f"{row['fast-tsp']:.4f}, ratio {row['best'] / row['fast-tsp']:.4f}, "
                f"{row['backtracks']} backtracks"
            )
        if "best_over_lower" in r:
            print(f"  best: {r['best_over_lower']:.4f} x (n-1) l  goal {1 + BEST_GOAL:g}")
        for name, ratio in r.get("over_lower", {}).items():
            print(f"  {name:<36} {ratio:8.4f} x (n-1) l")
        for name, why in r["skipped"].items():
            print(f"  {name:<36} skipped: {why}")
        for label, seconds in t.items():
            ratio = f"{seconds / base:8.1f} x baseline" if not label.startswith("baseline") else ""
            print(f"  {label:<36} {seconds:8.3f} s  {ratio}")
    large, paper = results["large"]["times_s"], results["paper"]["times_s"]
    huge = results["huge"]["times_s"]
    measured = {
        "large: decompose+graph+greedy": large["decompose"] + large["graph"] + large["greedy"],
        "large: decompose+graph+best": large["decompose"] + large["graph"] + large["best"],
        "paper: aca": paper["aca"],
        **{f"paper: best ({s:g} m)": paper[f"best ({s:g} m)"] for s in (50.0, 25.0, 20.0)},
        "huge: decompose+graph+best": huge["decompose"] + huge["graph"] + huge["best"],
    }
    print("goals:")
    for label, goal in GOALS.items():
        value = measured[label]
        print(f"  {label:<36} {value:8.3f} s  goal {goal:g} s  ratio {value / goal:.2f}")
    for case, goal in MEMORY_GOAL_MB.items():
        peak = results[case]["peak_rss_mb"]
        label = f"{case}: peak RSS"
        print(f"  {label:<36} {peak:8.0f} MB goal {goal:g} MB  ratio {peak / goal:.2f}")
    print_local_pattern_rows(local_pattern_rows())
    print_mixed_rows(mixed_rows())
    mumbai_rows()
    plan_rows()
    return 0


# --- Mumbai rows -------------------------------------------------------------------------------

MUMBAI_CELLS = (10.0, 5.0)
MUMBAI_CLEARANCE_M = 3.0


def broadcast_legs(plan_file: Path, frame) -> np.ndarray:
    """Legs (shapely segments, local metres) a written sortie flies with the distance trigger on:
    from the waypoint after which DO_SET_CAM_TRIGG_DIST(d > 0) runs to the one after which
    DO_SET_CAM_TRIGG_DIST(0) runs."""
    from mission.commands import NAV_WAYPOINT
    from mission.formats import read_mission

    mission = read_mission(plan_file)
    points, on, state = [], [], False
    for item in mission.items:
        if item.command == NAV_WAYPOINT:
            points.append(item.params[4:6])
            on.append(state)
        elif item.command == 206:  # DO_SET_CAM_TRIGG_DIST: p1 > 0 on, 0 off
            state = item.params[0] > 0
            if on:
                on[-1] = on[-1] or state  # the trigger goes on at this waypoint
    lat, lon = np.array(points, dtype=float).reshape(-1, 2).T
    xy = np.column_stack(frame.to_local(lon, lat))
    fired = np.array(on[1:], dtype=bool) & np.array(on[:-1], dtype=bool)
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1)) if len(xy) > 1 else []
    return np.asarray(segs, dtype=object)[fired] if len(xy) > 1 else np.zeros(0, dtype=object)


def run_mumbai(cell: float, fence: bool) -> dict:
    """Plan and write the Mumbai quarter at `cell` m cells; the figures of one row."""
    import tempfile
    from dataclasses import replace

    from mission.plan import MissionOptions, plan_mission

    t = time.perf_counter()
    scene = load_scene(ROOT / "examples" / "mumbai_buildings.geojson", (), 30.0)
    defaults = MissionOptions()  # plan's own defaults (transects), not the paper's PlanOptions()
    options = replace(
        defaults,
        planning=replace(defaults.planning, cell_size=cell),
        clearance=MUMBAI_CLEARANCE_M,
        fence=fence,
    )
    result = plan_mission(scene, options)
    with tempfile.TemporaryDirectory() as d:
        written = result.write(Path(d) / "mumbai")
        seconds = time.perf_counter() - t
        row = {
            "cell": cell,
            "fence": fence,
            "seconds": seconds,
            "sorties": len(result.sorties),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        }
        if fence:
            files = [Path(s.files[0]) for s in written.mission.sorties]
            row["fence_max"] = written.mission.fence.storage_vertices
            row["fence_capacity"] = written.mission.fence.capacity_vertices
            row["coverage"] = _coverage(scene, result, files, options.planning.resolution)
    return row


def _coverage(scene, result, files: list[Path], resolution: float) -> float:
    """Share of the reachable C_free (the part of the free space after the clearance that holds
    home) within r/2 of the legs flown with the trigger on."""
    ws = Workspace.from_scene(scene, result.frame, MUMBAI_CLEARANCE_M)
    home = shapely.points(result.sorties[0].path[0])
    reachable = [p for p in shapely.get_parts(ws.free) if shapely.dwithin(p, home, 1e-6)]
    legs = np.concatenate([broadcast_legs(f, result.frame) for f in files])
    seen = shapely.union_all(shapely.buffer(legs, resolution / 2))
    free = reachable[0]
    return float(shapely.area(shapely.intersection(free, seen)) / shapely.area(free))


def mumbai_rows() -> None:
    """Print the Mumbai rows: each plan in its own process (its own peak RSS)."""
    print("mumbai: examples/mumbai_buildings.geojson --area-from-bounds 30 --clearance 3")
    for cell in MUMBAI_CELLS:
        rows = {}
        for fence in ("fence", "no-fence"):
            out = subprocess.run(
                [sys.executable, __file__, "--mumbai", f"{cell:g}", fence],
                check=True,
                capture_output=True,
                text=True,
            )
            rows[fence] = json.loads(out.stdout)
        r, base = rows["fence"], rows["no-fence"]
        print(
            f"  {cell:g} m cells: {r['seconds']:7.1f} s ({r['seconds'] / base['seconds']:.2f} x the "
            f"plan without fence, {base['seconds']:.1f} s), peak RSS {r['peak_rss_mb']:.0f} MB "
            f"({base['peak_rss_mb']:.0f} MB), {r['sorties']} sorties ({base['sorties']}), largest "
            f"sortie fence {r['fence_max']:g} / {r['fence_capacity']:g}, coverage of the "
            f"reachable free area {100 * r['coverage']:.1f} %"
        )


if __name__ == "__main__":
    sys.exit(main())

"""Coverage benchmark (not a test): length against the sweep limit, measured from written files.

    python bench/coverage.py [--cell-size 25 50 20] [--json]

Scene: examples/paper_fig2.geojson at plan's default clearance (3 m) and r = 5 m. Rows:
  cells       `python -m mission AREA -o DIR/x.plan --cell-size L --coverage cells` (best + scan);
  transects   the same with --coverage transects (plan's default);
  peer        coverage-path-planner (pip, a bench-only tool, not a dependency of mission-gen):
              boustrophedon lines r apart, at 12 sweep angles, on the scene (the area with its
              obstacles as holes) and on C_free (the free space after the clearance), home to
              home.
Each mission row is read back from its written .plan sorties (mission.formats), converted to the
scene's local frame, and measured by planning.coverage: the whole flown length (home, every
sortie, the ways home) and the broadcast part (the distance trigger on) over the sweep limit
area(C_free) / r of this run's workspace, the share of C_free within r/2 of the broadcast legs,
the smallest distance to the scene's obstacles and fence, and the length inside obstacles.
Goal (a): transects at most 1.05 x the sweep limit with at least 98 % within r/2 and the clearance
kept. Goal (b): best + scan at 50 m, its complete length at most 1.10 x (n l^2 / r + its
transits), printed at 50/25/20/10 m beside eq. (5) over n l^2 / r.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import shapely
from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from geo.frame import LocalFrame  # noqa: E402
from geo.scene import load_scene  # noqa: E402
from mission.coverage import measure_files  # noqa: E402
from mission.plan import DEFAULT_CLEARANCE_M, MissionOptions  # noqa: E402
from planning import metrics  # noqa: E402
from planning.coverage import Coverage, cells_sweep_limit, measure  # noqa: E402
from planning.pipeline import plan  # noqa: E402
from planning.transits import default_home  # noqa: E402
from planning.workspace import Workspace  # noqa: E402

AREA = ROOT / "examples" / "paper_fig2.geojson"
R = 5.0
PEER_ANGLES = range(0, 180, 15)
GOAL_A = 1.05
GOAL_B = 1.10
PAPER_CELLS = (50.0, 25.0, 20.0, 10.0)


def plan_row(ws: Workspace, frame: LocalFrame, cell: float, *extra: str) -> dict:
    """Plan and write the scene through the CLI; the measures of the written sorties."""
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [sys.executable, "-m", "mission", str(AREA), "-o", f"{d}/x.plan", "--cell-size",
             f"{cell:g}", "--json", *extra],
            capture_output=True, text=True, check=True, cwd=ROOT,
        )  # fmt: skip
        report = json.loads(out.stdout)
        files = [Path(s["files"][0]) for s in report["mission"]["sorties"]]
        c = measure_files(files, ws, frame, R)
    return {"sorties": len(files), **_figures(c)}


def _figures(c: Coverage) -> dict:
    return {**asdict(c), "ratio": c.ratio, "broadcast_ratio": c.broadcast_ratio}


def peer_rows(ws: Workspace, home: np.ndarray) -> list[dict]:
    """coverage-path-planner's lines at every angle, on the scene and on C_free, home to home."""
    try:
        import coverage_path_planner as cpp
    except ImportError:
        print("coverage-path-planner not installed (pip install coverage-path-planner)")
        return []

    def polygon(ring: shapely.LinearRing):
        return cpp.Polygon([cpp.Point(float(x), float(y)) for x, y in ring.coords[:-1]])

    inputs = {
        "scene": (ws.area.exterior, [o.exterior for o in ws.obstacles]),
        "C_free": (ws.free.exterior, list(ws.free.interiors)),
    }
    rows = []
    for name, (outer, holes) in inputs.items():
        for angle in PEER_ANGLES:
            env = cpp.Environment(polygon(outer))
            for h in holes:
                env.addObstacle(polygon(h))
            s = cpp.PathSettings()
            s.pattern, s.offset, s.angle, s.distanceToBorder = "lines", R, np.radians(angle), 0.0
            s.mowArea, s.mowBorder, s.mowExclusionsBorder = True, False, False
            got = cpp.PathService().computeFullTask(env, s, cpp.Point(*map(float, home)))
            xy = np.array([(p.x, p.y) for p in got.path.getPoints()], dtype=float).reshape(-1, 2)
            pts = np.vstack([home, xy, home])
            on = np.r_[False, np.ones(max(len(xy) - 1, 0), bool), False]
            rows.append(
                {"mode": f"peer {name} {angle}deg", **_figures(measure([(pts, on)], ws, R))}
            )
    return rows


def paper_rows(scene, frame: LocalFrame) -> list[dict]:
    """(b): best + scan at each paper cell size with plan's cells-mode defaults but the paper's
    --mixed skip (n l^2 / r counts the empty cells only): the complete length over n l^2 / r plus
    its transits, beside eq. (5) over n l^2 / r."""
    defaults = MissionOptions()
    ws = Workspace.from_scene(scene, frame, defaults.clearance)
    ws = replace(ws, home=ws.home or default_home(ws))
    rows = []
    for cell in PAPER_CELLS:
        result = plan(
            ws, replace(defaults.planning, cell_size=cell, coverage="cells", mixed="skip")
        )
        n, c = result.graph.n, result.report["complete"]
        limit = cells_sweep_limit(n, cell, R)
        rows.append({
            "cell": cell,
            "n": n,
            "complete_m": c["length_m"],
            "transit_m": c["transit_length_m"],
            "cells_limit_m": limit,
            "ratio": c["length_m"] / (limit + c["transit_length_m"]),
            "eq5_ratio": metrics.complete_lower_bound(n, cell, R) / limit,
        })  # fmt: skip
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell-size", type=float, nargs="+", default=[25.0, 50.0, 20.0])
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    scene = load_scene(AREA)
    frame = scene.frame()
    ws = Workspace.from_scene(scene, frame, DEFAULT_CLEARANCE_M)
    home = np.asarray(ws.home or default_home(ws), dtype=float)
    rows = []
    for cell in args.cell_size:
        for mode, extra in (
            ("cells", ("--coverage", "cells")),
            ("transects", ("--coverage", "transects")),
        ):
            print(f"planning {mode} at {cell:g} m ...", file=sys.stderr)
            rows.append({"mode": f"{mode} {cell:g} m", **plan_row(ws, frame, cell, *extra)})
    print("peer ...", file=sys.stderr)
    rows += peer_rows(ws, home)
    paper = paper_rows(scene, frame)
    if args.json:
        print(json.dumps({"sweep_limit_m": rows[0]["sweep_limit_m"], "rows": rows, "b": paper}))
        return 0
    print(f"{AREA.name}, clearance {DEFAULT_CLEARANCE_M:g} m, r = {R:g} m: sweep limit "
          f"area(C_free) / r = {rows[0]['sweep_limit_m']:.0f} m")  # fmt: skip
    print(f"{'mode':<22} {'x limit':>8} {'bcast x':>8} {'in r/2':>7} {'obst m':>7} "
          f"{'fence m':>8} {'inside m':>9}")  # fmt: skip
    for r in rows:
        obst = "-" if r["min_to_obstacles_m"] is None else f"{r['min_to_obstacles_m']:.2f}"
        print(f"{r['mode']:<22} {r['ratio']:>8.3f} {r['broadcast_ratio']:>8.3f} "
              f"{r['covered_pct']:>6.1f}% {obst:>7} {r['min_to_fence_m']:>8.2f} "
              f"{r['inside_obstacles_m']:>9.1f}")  # fmt: skip
    for r in rows:
        if r["mode"].startswith("transects"):
            ok = r["ratio"] <= GOAL_A and r["covered_pct"] >= 98.0 and r["inside_obstacles_m"] == 0
            print(f"goal (a) {r['mode']}: {'met' if ok else 'MISSED'}")
    print(
        "(b) best + scan, plan's cells mode with --mixed skip: complete / (n l^2 / r + transits); eq. (5) / (n l^2 / r)"
    )
    for p in paper:
        mark = (
            ("  goal <= 1.10 " + ("met" if p["ratio"] <= GOAL_B else "MISSED"))
            if p["cell"] == 50.0
            else ""
        )
        print(
            f"  {p['cell']:>4g} m: n = {p['n']:>4}, {p['ratio']:.3f}   eq. (5) {p['eq5_ratio']:.3f}{mark}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Time GeoJSON -> written .plan for the paper scenario at 20 m: the whole `mission-gen` process.

Goal: under 2 s on this machine. Printed beside three baselines measured in the same run, so the
figure means something on another machine: a bare interpreter that imports numpy, the same
process doing only the planning (scene, cells, graph, greedy, SCAN) without the mission part, and
the library's plan_mission + write (what the CLI wraps: its ratio is the CLI's own cost).

    python bench/mission.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "examples" / "paper_fig2.geojson"
PLANNING_ONLY = (
    "import sys; from mission.cli.planning_args import add_planning_arguments, load; "
    "import argparse; from planning.pipeline import plan; p = argparse.ArgumentParser(); "
    "add_planning_arguments(p); a = p.parse_args(sys.argv[1:]); s, f, w, o = load(a); plan(w, o)"
)
LIBRARY = (
    "import sys; from mission.plan import MissionOptions, PlanOptions, plan_mission; "
    "options = MissionOptions(planning=PlanOptions(cell_size=20.0)); "
    "plan_mission(sys.argv[1], options).write(sys.argv[2])"
)


def _wall(cmd: list[str], repeat: int) -> float:
    """Median wall time of a command, which must succeed."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "paper.plan"
        full = _wall(
            [py, "-m", "mission", str(SCENE), "--cell-size", "20", "-o", str(out)], args.repeat
        )
        written = sorted(p.name for p in Path(tmp).iterdir())
        library = _wall([py, "-c", LIBRARY, str(SCENE), str(Path(tmp) / "lib")], args.repeat)
    numpy_start = _wall([py, "-c", "import numpy"], args.repeat)
    planning = _wall([py, "-c", PLANNING_ONLY, str(SCENE), "--cell-size", "20"], args.repeat)
    print(f"paper scenario at 20 m -> {len(written)} file(s): {', '.join(written)}")
    print(
        f"mission-gen process       {full:6.3f} s  (goal < 2 s: {'met' if full < 2 else 'NOT met'})"
    )
    print(f"python -c 'import numpy'  {numpy_start:6.3f} s  ratio {full / numpy_start:5.1f}x")
    print(
        f"planning only             {planning:6.3f} s  ratio {full / planning:5.2f}x "
        f"(mission part {full - planning:+.3f} s)"
    )
    print(
        f"library plan_mission      {library:6.3f} s  ratio {full / library:5.2f}x "
        f"(CLI's own part {full - library:+.3f} s)"
    )


if __name__ == "__main__":
    main()

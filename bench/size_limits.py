"""How fast `plan` refuses what is too large, against the paper scene's ordinary plan.

Prints, from one run on one machine, the median wall time of
  plan 25 m:          python -m mission examples/paper_fig2.geojson --cell-size 25 (the baseline)
  50 km at 5 m:       a 50 km square at 5 m cells (1e8 cells, refused on its estimate)
  paper at r = 1 cm:  the paper scene at --resolution 0.01
  cell 1e-300 m:      the paper scene at --cell-size 1e-300
each one's ratio to the baseline, and whether it was refused (exit 2) within the 2 s of issue 10.

    python bench/size_limits.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import shapely
from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from tests.geojson_util import write_scene

SCENE = ROOT / "examples" / "paper_fig2.geojson"
GOAL_S = 2.0


def _wall(cmd: list[str], repeat: int, code: int) -> float:
    """Median wall time of a command that must end with exit status `code`."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
        if done.returncode != code:
            raise SystemExit(f"{' '.join(cmd)}: exit {done.returncode}, expected {code}")
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    plan = [sys.executable, "-m", "mission", "plan"]
    with tempfile.TemporaryDirectory() as tmp:
        out = ["-o", str(Path(tmp) / "out.plan")]
        square = write_scene(Path(tmp) / "square.geojson", shapely.box(0, 0, 50_000, 50_000))
        base = _wall([*plan, str(SCENE), "--cell-size", "25", *out], args.repeat, 0)
        refusals = {
            "50 km at 5 m": [*plan, str(square), "--cell-size", "5", *out],
            "paper at r = 1 cm": [*plan, str(SCENE), "--resolution", "0.01", *out],
            "cell 1e-300 m": [*plan, str(SCENE), "--cell-size", "1e-300", *out],
        }
        wall = {name: _wall(cmd, args.repeat, 2) for name, cmd in refusals.items()}
    print(f"{'case':<18} {'median s':>9} {'ratio':>6} {'goal':>10}")
    print(f"{'plan 25 m':<18} {base:9.3f} {1.0:6.2f}")
    for name, t in wall.items():
        verdict = f"{GOAL_S:g} s {'met' if t <= GOAL_S else 'MISSED'}"
        print(f"{name:<18} {t:9.3f} {t / base:6.2f} {verdict:>10}")


if __name__ == "__main__":
    main()

"""Start-up cost of `mission-gen`, against the libraries every run needs anyway.

Prints, from one run on one machine, the median wall time of
  baseline:  python -c "import numpy, shapely, pyproj"
  --help:    python -m mission --help
  plan 25 m: python -m mission examples/paper_fig2.geojson --cell-size 25 -o TMP/paper.plan
and each command's excess over the baseline and its ratio to it. Goals (issue 7): --help within
0.10 s of the baseline, the 25 m plan within 0.25 s.

    python bench/startup.py [--repeat 7]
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
GOALS_S = {"--help": 0.10, "plan 25 m": 0.25}


def _wall(cmd: list[str], repeat: int) -> float:
    """Median wall time of a command, which must succeed (one warm-up run first)."""
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "baseline": [py, "-c", "import numpy, shapely, pyproj"],
            "--help": [py, "-m", "mission", "--help"],
            "plan 25 m": [
                py,
                "-m",
                "mission",
                str(SCENE),
                "--cell-size",
                "25",
                "-o",
                str(Path(tmp) / "paper.plan"),
            ],
        }
        wall = {name: _wall(cmd, args.repeat) for name, cmd in cases.items()}
    base = wall["baseline"]
    print(f"{'case':<12} {'median s':>9} {'excess s':>9} {'ratio':>6} {'goal':>12}")
    for name, t in wall.items():
        goal = GOALS_S.get(name)
        verdict = "" if goal is None else (f"+{goal:.2f} {'met' if t - base <= goal else 'MISSED'}")
        print(f"{name:<12} {t:9.3f} {t - base:9.3f} {t / base:6.2f} {verdict:>12}")


if __name__ == "__main__":
    main()

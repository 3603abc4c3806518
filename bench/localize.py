"""Localization benchmark (not a test): planning.localize.localize on many nodes and beacons.

    /work/venv/bin/python bench/localize.py

Scene: a 500 m x 500 m area without obstacles; 10,000 virtual beacons on SCAN lanes 5 m apart,
one every 5 m, at 30 m altitude; nodes uniformly at random (seed 0); R = 50 m, 1 m range noise.
Cases: 300 nodes (the paper's count) and 100,000 nodes. Goals on this machine: under 1 s and
under 20 s for the whole report. Baseline, measured in the same run on the same points: numpy's
dense distance matrix, in blocks, counting the beacons each node hears (the neighbour search
alone, no estimate) -- what the KD-tree replaces.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from _root import ROOT  # noqa: F401, I001  (first: puts the checkout ahead of bench/)
from shapely.geometry import box

from planning.localize import LocalizeSettings, hear, localize  # noqa: E402
from planning.workspace import Workspace  # noqa: E402

GOALS_S = {300: 1.0, 100_000: 20.0}
SETTINGS = LocalizeSettings(range_m=50.0, range_noise_m=1.0)
BLOCK = 500  # nodes per block of the dense baseline


def beacons() -> np.ndarray:
    lanes = np.arange(2.5, 500.0, 5.0)
    x, y = np.meshgrid(lanes, lanes)
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 30.0)])


def baseline(nodes: np.ndarray, b: np.ndarray, range_m: float) -> np.ndarray:
    """Beacons heard per node from the dense distance matrix (numpy, no tree)."""
    out = np.empty(len(nodes), dtype=np.int64)
    r2 = range_m * range_m - b[:, 2] ** 2  # horizontal reach per beacon, squared
    for s in range(0, len(nodes), BLOCK):
        d2 = ((nodes[s : s + BLOCK, None, :] - b[None, :, :2]) ** 2).sum(axis=2)
        out[s : s + BLOCK] = np.count_nonzero(d2 <= r2, axis=1)
    return out


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def main() -> int:
    b = beacons()
    hear(b[:1, :2], b, SETTINGS)  # imports scipy.spatial before anything is timed
    ok = True
    for n, goal in GOALS_S.items():
        nodes = np.random.default_rng(0).uniform(0.0, 500.0, (n, 2))
        ws = Workspace(box(0, 0, 500, 500), np.zeros(0, dtype=object), nodes=nodes)
        counts, base_s = timed(baseline, nodes, b, SETTINGS.range_m)
        heard, hear_s = timed(hear, nodes, b, SETTINGS)
        report, total_s = timed(localize, ws, b, SETTINGS)
        same = np.array_equal(np.bincount(heard.node, minlength=n), counts)
        ok &= same and total_s < goal
        print(
            f"{n} nodes x {len(b)} beacons: {len(heard.node)} heard pairs "
            f"(same as the baseline: {same}), localizable {100 * report.localizable_share:.1f} %, "
            f"mean error {report.error.mean_m:.3f} m"
        )
        print(f"  baseline: dense numpy count   {base_s:8.3f} s")
        print(f"  neighbour search (KD-tree)    {hear_s:8.3f} s  {hear_s / base_s:6.2f} x baseline")
        ratio = total_s / base_s
        print(f"  whole report                  {total_s:8.3f} s  {ratio:6.2f} x baseline"
              f"  goal {goal:g} s  ratio {total_s / goal:.2f}")  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""What --grid-angle auto costs and gains, against one decomposition of the same scene.

Prints, from one run on one machine, for each scene at 25 m cells and a 3 m clearance (plan's
defaults): the seconds of one axis-aligned decomposition of the scene as loaded (the baseline:
C_free built too, as each candidate angle builds its own), of the search, their ratio, the angles tried, the angle chosen and the mixed / empty cells at 0 and at that angle.
  turned  examples/paper_fig2_turned20.geojson (the paper scene turned 20 degrees)
  paper   examples/paper_fig2.geojson (axis-aligned already: the search should keep 0)
  mumbai  examples/mumbai_buildings.geojson with --area-from-bounds 30 (147 real buildings)
Goal: the search costs at most about 40 decompositions (ratio <= 40).

    python bench/grid_angle.py
"""

from __future__ import annotations

import time

from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from geo.scene import load_scene
from planning.cells import decompose
from planning.gridangle import choose_angle
from planning.workspace import Workspace

CELL_M, CLEARANCE_M, TOLERANCE_M = 25.0, 3.0, 0.01
SCENES = {
    "turned": (ROOT / "examples" / "paper_fig2_turned20.geojson", None),
    "paper": (ROOT / "examples" / "paper_fig2.geojson", None),
    "mumbai": (ROOT / "examples" / "mumbai_buildings.geojson", 30.0),
}


def main() -> None:
    print("scene    decompose s  search s  ratio  angles  angle  mixed 0 -> at angle  empty")
    for name, (path, bounds) in SCENES.items():
        scene = load_scene(path, area_from_bounds=bounds)
        cold = Workspace.from_scene(scene, scene.frame(), CLEARANCE_M)
        t0 = time.perf_counter()
        decompose(cold, CELL_M, TOLERANCE_M)  # C_free and the grown obstacles built too, as
        t1 = time.perf_counter()  # for every candidate angle
        ws = Workspace.from_scene(scene, scene.frame(), CLEARANCE_M)
        c = choose_angle(ws, [CELL_M], TOLERANCE_M)
        t2 = time.perf_counter()
        one, search = t1 - t0, t2 - t1
        print(
            f"{name:8} {one:11.3f} {search:9.2f} {search / one:6.1f} {c.candidates:7} "
            f"{c.angle_deg:6.2f} {c.mixed_at_zero:8} -> {c.mixed:<8} {c.empty_at_zero} -> {c.empty}"
        )


if __name__ == "__main__":
    main()

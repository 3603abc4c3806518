"""Global trajectory planners (the paper, III.B-C): connectivity graph -> flown walk.

Every planner is `plan(graph, start=None) -> np.ndarray` of vertex indices: the sequence of empty
cells the beacon passes, backtracks included, so consecutive entries are adjacent in G, the first
entry is where the algorithm starts and every vertex appears at least once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes import aca, dfs, greedy

Planner = Callable[[ConnectivityGraph, "int | None"], np.ndarray]

PLANNERS: dict[str, Planner] = {"dfs": dfs.plan, "greedy": greedy.plan, "aca": aca.plan}

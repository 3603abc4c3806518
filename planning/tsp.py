"""fast-tsp's tour with its budget counted in the CPU the search gets, not in wall-clock time.

fast_tsp.find_tour stops at a wall-clock deadline ("Wall-clock time budget for the call in
seconds, including setup", its docstring), so on a loaded machine the same call searches less and
may return a longer tour: a backtrack the graph does not need (tests/test_best.py failed so at
load 8 on 2 cores). tour() measures the CPU the process got during the call; when that is less
than STARVED of the wall time it took, it searches once more with the wall budget stretched so
that the search gets about the CPU of the first budget, and keeps the cheaper of the two tours.
"""

from __future__ import annotations

import time

import numpy as np

STARVED = 0.8  # a call that got less CPU than this share of its wall time is searched again
STRETCH_MAX = 8.0  # the second budget is at most this many times the first


def tour(cities: np.ndarray, seconds: float, *, converge: bool = True) -> list[int]:
    """A short closed tour over the symmetric integer distance matrix `cities`, searched for
    `seconds` of CPU (or until fast-tsp's convergence rule stops it, when `converge`)."""
    import fast_tsp  # here, not at import: start-up (bench/startup.py)

    wall, cpu = time.perf_counter(), time.process_time()
    found = fast_tsp.find_tour(cities, seconds, stop_when_converged=converge)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if cpu >= STARVED * wall:
        return found
    stretch = min(STRETCH_MAX, wall / max(cpu, 1e-3))
    again = fast_tsp.find_tour(cities, seconds * stretch, stop_when_converged=converge)
    return min(found, again, key=lambda t: fast_tsp.compute_cost(t, cities))

"""planning.tsp: fast-tsp's budget counted in the CPU the search got."""

from __future__ import annotations

import fast_tsp
import numpy as np

from planning import tsp

CITIES = np.array([[0, 1, 9, 1], [1, 0, 1, 9], [9, 1, 0, 1], [1, 9, 1, 0]], dtype=np.int64)
LONG, SHORT = [0, 2, 1, 3], [0, 1, 2, 3]  # costs 20 and 4


class _Clock:
    """Stands for the time module in planning.tsp: the fake search moves both clocks."""

    def __init__(self) -> None:
        self.wall = self.cpu = 0.0

    def perf_counter(self) -> float:
        return self.wall

    def process_time(self) -> float:
        return self.cpu


def _fake(monkeypatch, share: float, tours: list[list[int]]) -> list[float]:
    """find_tour replaced: each call takes its budget of wall time and gets `share` of it as
    CPU, and returns the next of `tours`; the budgets it was given are returned."""
    budgets: list[float] = []
    clock = _Clock()

    def find_tour(cities, seconds, stop_when_converged=False):
        budgets.append(seconds)
        clock.wall += seconds
        clock.cpu += share * seconds
        return tours[len(budgets) - 1]

    monkeypatch.setattr(fast_tsp, "find_tour", find_tour)
    monkeypatch.setattr(tsp, "time", clock)
    return budgets


def test_a_starved_search_runs_again_longer_and_the_cheaper_tour_is_kept(monkeypatch):
    budgets = _fake(monkeypatch, share=0.25, tours=[LONG, SHORT])
    assert tsp.tour(CITIES, 0.5) == SHORT
    assert budgets == [0.5, 2.0]  # a quarter of the CPU: four times the wall time


def test_the_stretch_is_bounded(monkeypatch):
    budgets = _fake(monkeypatch, share=0.0, tours=[LONG, SHORT])
    tsp.tour(CITIES, 0.5)
    assert budgets == [0.5, 0.5 * tsp.STRETCH_MAX]


def test_the_first_tour_stays_when_the_second_is_no_cheaper(monkeypatch):
    _fake(monkeypatch, share=0.25, tours=[SHORT, LONG])
    assert tsp.tour(CITIES, 0.05) == SHORT


def test_a_search_that_had_the_cpu_runs_once(monkeypatch):
    budgets = _fake(monkeypatch, share=tsp.STARVED, tours=[LONG, SHORT])
    assert tsp.tour(CITIES, 0.5) == LONG
    assert budgets == [0.5]


def test_the_real_solver_finds_the_short_tour():
    found = tsp.tour(CITIES, 0.05)
    assert sorted(found) == [0, 1, 2, 3]
    assert fast_tsp.compute_cost(found, CITIES) == 4

"""Plan for a localization target: the resolution r and beacon spacing that reach a share S.

The paper fixes the resolution r of the local trajectories; what the nodes need is only that each
hears 3 non-collinear virtual beacons. The complete trajectory's length grows as r falls (a cell
of side l takes about l / r lanes), while the beacons along each lane can be spaced as finely as
wanted at no extra length. So the search tries r = l / k for k = 1, 2, ... (each a whole number
of lanes per cell, so every cell's pattern is the same) from the coarsest down to `finest`, and
at each r the spacings r, r / 2, r / 4, ... down to `finest`: the first r some spacing of which
reaches S is the shortest mission that does (every finer r is about l / r times longer; the
spacing only moves the sortie cuts), and of its spacings the coarsest that reaches S is kept
(fewest broadcasts). `evaluate` is the caller's: it plans and
measures one candidate the same way the written mission will be measured.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from geo.errors import InputError


@dataclass(frozen=True)
class Candidate:
    """One (resolution, beacon spacing) tried, and what its mission measured."""

    resolution_m: float
    beacon_every_m: float | None  # None: the caller's fixed spacing
    length_m: float  # the mission's flown length
    share: float  # localizable share of the useful nodes (or of the free-area samples)


@dataclass(frozen=True)
class TargetChoice:
    """The search: what was asked, every candidate tried in order, and the one chosen."""

    target: float
    tried: tuple[Candidate, ...]
    chosen: Candidate
    reached: bool  # False: no candidate reached the target; chosen is the best share found

    def to_json(self) -> dict[str, Any]:
        return {
            "target_share": self.target,
            "reached": self.reached,
            "chosen": vars(self.chosen).copy(),
            "tried": [vars(c).copy() for c in self.tried],
        }


def check_share(share: float) -> None:
    if not (math.isfinite(share) and 0 < share <= 1):
        raise InputError(f"target_share {share:g}: must be a share in (0, 1], e.g. 0.99")


def resolutions(cell_size: float, finest: float) -> list[float]:
    """r = l / k for k = 1, 2, ... while r >= finest (finest itself last when l / finest is not a
    whole number), coarsest first."""
    count = max(1, math.floor(cell_size / finest + 1e-9))
    out = [cell_size / k for k in range(1, count + 1)]
    if out[-1] > finest * (1 + 1e-9):
        out.append(finest)
    return out


def spacings(resolution: float, finest: float) -> list[float]:
    """r, r / 2, r / 4, ... while at least `finest` (r alone when r is the finest)."""
    out = [resolution]
    while out[-1] / 2 >= finest * (1 - 1e-9):
        out.append(out[-1] / 2)
    return out


def candidates(
    cell_size: float, finest: float, fixed_spacing: bool = False
) -> list[tuple[float, float | None]]:
    """(r, beacon spacing) in the order tried; fixed_spacing: the user chose the spacing (None),
    so only r is searched."""
    return [
        (r, every)
        for r in resolutions(cell_size, finest)
        for every in ([None] if fixed_spacing else spacings(r, finest))
    ]


def search(
    pairs: Iterable[tuple[float, float | None]],
    target: float,
    evaluate: Callable[[float, float | None], Candidate],
) -> TargetChoice:
    """The first of `pairs` (see candidates) whose share reaches `target`: the shortest."""
    check_share(target)
    tried: list[Candidate] = []
    for r, every in pairs:
        tried.append(evaluate(r, every))
        if tried[-1].share >= target:
            return TargetChoice(target, tuple(tried), tried[-1], True)
    best = max(tried, key=lambda c: (c.share, -c.length_m))
    return TargetChoice(target, tuple(tried), best, False)

"""Where a local trajectory starts and ends: the cheapest of a pattern's variants.

Every pattern has a few variants (orientation, direction, mirror image) that cover the cell
equally; the one flown minimises the transit into its first point from where the beacon is and
out of its last point towards the next cell, so it is entered on the side facing the previous
cell and left on the side facing the next. Ties go to the first variant in the pattern's own
enumeration, so the choice is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TypeVar

Point = tuple[float, float]
T = TypeVar("T")


def detour(entry: Point, first: Point, last: Point, exit_hint: Point | None) -> float:
    """Transit into `first` from `entry` plus out of `last` towards `exit_hint` (None: none)."""
    cost = math.hypot(first[0] - entry[0], first[1] - entry[1])
    if exit_hint is not None:
        cost += math.hypot(last[0] - exit_hint[0], last[1] - exit_hint[1])
    return cost


def cheapest(variants: Iterable[T], cost: Callable[[T], float]) -> T:
    """The variant of least cost; the first one on a tie (within 1e-9 m)."""
    best_cost, best = math.inf, None
    for v in variants:
        c = cost(v)
        if c < best_cost - 1e-9:
            best_cost, best = c, v
    if best is None:
        raise ValueError("a pattern offered no variant")
    return best

"""Where a local trajectory starts and ends: the best of a pattern's variants.

Every pattern has a few variants (orientation, direction, mirror image) that cover the cell
equally. The one flown starts in the half of the cell facing where the beacon comes from and ends
in the half facing the next cell (the side, or for a diagonal neighbour either side at the
corner, it shares with them), if any variant does; among those it minimises the transit into its
first point from the entry point plus out of its last point towards the next cell. Ties go to the
first variant in the pattern's own enumeration, so the choice is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TypeVar

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]
Cost = tuple[int, float]  # (ends outside their facing half, transit metres)
T = TypeVar("T")


class Ends:
    """One cell's entry point and exit hint, and the edges of the cell each lies on or beyond
    (none for a point inside the cell, or no exit hint): the costs of its variants."""

    __slots__ = ("entry", "exit_hint", "xm", "ym", "eps", "faces_in", "faces_out")

    def __init__(self, bounds: Bounds, entry: Point, exit_hint: Point | None) -> None:
        x0, y0, x1, y1 = bounds
        self.eps = eps = 1e-9 * (abs(x0) + abs(y0) + abs(x1) + abs(y1) + 1.0)
        self.entry, self.exit_hint = entry, exit_hint
        self.xm, self.ym = (x0 + x1) / 2, (y0 + y1) / 2

        def faces(p: Point | None) -> tuple[bool, bool, bool, bool]:
            if p is None:
                return (False, False, False, False)
            return (p[0] <= x0 + eps, p[0] >= x1 - eps, p[1] <= y0 + eps, p[1] >= y1 - eps)

        self.faces_in, self.faces_out = faces(entry), faces(exit_hint)

    def misses(self, point: Point, faces: tuple[bool, bool, bool, bool]) -> int:
        """1 if some edge is faced and `point` is in none of the half cells along the faced
        edges, else 0."""
        if not any(faces):
            return 0
        w, e, s, n = faces
        px, py, eps = point[0], point[1], self.eps
        near = (
            (w and px <= self.xm + eps)
            or (e and px >= self.xm - eps)
            or (s and py <= self.ym + eps)
            or (n and py >= self.ym - eps)
        )
        return 0 if near else 1

    def cost(self, first: Point, last: Point) -> Cost:
        """A variant's cost from its first and last point (see the module docstring)."""
        entry, exit_hint = self.entry, self.exit_hint
        transit = math.hypot(first[0] - entry[0], first[1] - entry[1])
        if exit_hint is not None:
            transit += math.hypot(last[0] - exit_hint[0], last[1] - exit_hint[1])
        return self.misses(first, self.faces_in) + self.misses(last, self.faces_out), transit


def cheapest(variants: Iterable[T], cost: Callable[[T], Cost]) -> T:
    """The variant of least cost; the first one on a tie (transits within 1e-9 m)."""
    best_cost, best = (math.inf, math.inf), None
    for v in variants:
        m, c = cost(v)
        if m < best_cost[0] or (m == best_cost[0] and c < best_cost[1] - 1e-9):
            best_cost, best = (m, c), v
    if best is None:
        raise ValueError("a pattern offered no variant")
    return best

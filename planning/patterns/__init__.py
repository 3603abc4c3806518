"""Local trajectories inside one empty cell (the paper, III.D): any existing pattern will do.

Every pattern is `pattern(bounds, entry_point, exit_hint, r) -> (k, 2) points`: bounds is the
cell (xmin, ymin, xmax, ymax), entry_point where the beacon comes from, exit_hint a point towards
the next cell (None for the last cell), r the resolution. The points stay inside the closed cell.
A new pattern is one module plus one line in PATTERNS; `plan --local`, `compare --local` and
bench/planning.py then offer it.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planning.patterns import scan

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]


@dataclass(frozen=True)
class Pattern:
    """A registered local pattern: its function and the name tables print."""

    pattern: Callable[[Bounds, Point, "Point | None", float], np.ndarray]
    label: str

    @property
    def doc(self) -> str:
        """The first line of the pattern's module docstring, for help texts."""
        return (inspect.getdoc(inspect.getmodule(self.pattern)) or "").partition("\n")[0]

    def __call__(
        self, bounds: Bounds, entry: Point, exit_hint: Point | None, r: float
    ) -> np.ndarray:
        return self.pattern(bounds, entry, exit_hint, r)


PATTERNS: dict[str, Pattern] = {"scan": Pattern(scan.pattern, "SCAN")}

"""Local trajectories inside one empty cell (the paper, III.D): any existing pattern will do.

Every pattern is `pattern(bounds, entry_point, exit_hint, r) -> (k, 2) points`: bounds is the
cell (xmin, ymin, xmax, ymax), entry_point where the beacon comes from, exit_hint a point towards
the next cell (None for the last cell), r the resolution. The points stay inside the closed cell.
A pattern that lays lanes on a global lattice also takes `origin=` (the grid origin, None: the
cell's own south-west corner); the registry passes it only to a pattern whose signature has it.
A new pattern is one module plus one line in PATTERNS; `plan --local`, `compare --local` and
bench/planning.py then offer it.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planning.patterns import circles, double_scan, hilbert, s_curves, scan
from planning.patterns.frame import Framed, place

Point = tuple[float, float]
Bounds = tuple[float, float, float, float]


@dataclass(frozen=True)
class Pattern:
    """A registered local pattern: its function and the name tables print."""

    pattern: Callable[..., np.ndarray]
    label: str
    takes_origin: bool = field(init=False)

    def __post_init__(self) -> None:
        params = inspect.signature(self.pattern).parameters
        object.__setattr__(self, "takes_origin", "origin" in params)

    @property
    def doc(self) -> str:
        """The first line of the pattern's module docstring, for help texts."""
        return (inspect.getdoc(inspect.getmodule(self.pattern)) or "").partition("\n")[0]

    def __call__(
        self,
        bounds: Bounds,
        entry: Point,
        exit_hint: Point | None,
        r: float,
        origin: Point | None = None,
    ) -> np.ndarray:
        if self.takes_origin:
            return self.pattern(bounds, entry, exit_hint, r, origin=origin)
        return self.pattern(bounds, entry, exit_hint, r)

    def in_cells(
        self,
        bounds: np.ndarray,
        entries: np.ndarray,
        chained: np.ndarray,
        exits: np.ndarray,
        r: float,
        origin: Point | None = None,
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """Cells flown one after another (bounds (m, 4)): each one's points as place() takes them
        (a Framed pattern's in the cell's frame, any other's placed) and the first and last of
        them placed, (m, 2) each. Cell k enters from entries[k], or where cell k - 1 ends where
        chained[k]; exits[k] is its exit hint (NaN: none)."""
        if isinstance(self.pattern, Framed):
            return self.pattern.in_cells(bounds, entries, chained, exits, r, origin)
        out: list[np.ndarray] = []
        for box, entry, link, hint in zip(bounds.tolist(), entries.tolist(), chained, exits):
            here = tuple(out[-1][-1].tolist()) if link else tuple(entry)
            ahead = None if np.isnan(hint).any() else tuple(hint.tolist())
            out.append(np.asarray(self(tuple(box), here, ahead, r, origin), dtype=float))
        return out, np.array([p[0] for p in out]), np.array([p[-1] for p in out])

    def place(self, points: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """in_cells' points of many cells where they lie (`low`, `high`: each point's cell's
        south-west and north-east corner)."""
        return place(points, low, high) if isinstance(self.pattern, Framed) else points


PATTERNS: dict[str, Pattern] = {
    "scan": Pattern(scan.pattern, "SCAN"),
    "double-scan": Pattern(double_scan.pattern, "DOUBLE-SCAN"),
    "hilbert": Pattern(hilbert.pattern, "HILBERT"),
    "circles": Pattern(circles.pattern, "CIRCLES"),
    "s-curves": Pattern(s_curves.pattern, "S-CURVES"),
}

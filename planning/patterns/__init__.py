"""Local trajectories inside one empty cell (the paper, III.D): any existing pattern will do.

Every pattern is `pattern(bounds, entry_point, exit_hint, r) -> (k, 2) points`: bounds is the
cell (xmin, ymin, xmax, ymax), entry_point where the beacon comes from, exit_hint a point towards
the next cell (None for the last cell), r the resolution. The points stay inside the closed cell.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning.patterns import scan

Point = tuple[float, float]
Pattern = Callable[[tuple[float, float, float, float], Point, "Point | None", float], np.ndarray]

PATTERNS: dict[str, Pattern] = {"scan": scan.pattern}

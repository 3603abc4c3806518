"""How well a flown path covers the free space, against the sweep limit (a measure, no planning).

Why these figures: a beacon at resolution r serves the ground within r/2 of where it broadcasts,
so no path that brings all of C_free (after the clearance) within r/2 of it can be much shorter
than area(C_free) / r, the sweep limit (lanes r apart, no turn, no transit). A path is judged by
its length over that limit, by the share of C_free it actually brings within r/2, and by the
clearance it keeps from the scene's own obstacles and fence (planning.clearance).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from planning.clearance import clearance_report, legs
from planning.workspace import Workspace


def sweep_limit(ws: Workspace, r: float) -> float:
    """area(C_free) / r: the length of lanes r apart that fill C_free with nothing between."""
    return float(ws.free.area) / r


@dataclass(frozen=True)
class Coverage:
    """One set of paths (the sorties of a mission) measured on one workspace at resolution r."""

    length_m: float  # every leg, transits and ways home included
    broadcast_m: float  # the legs flown with the beacon on
    sweep_limit_m: float
    covered_pct: float  # of C_free within r/2 of a broadcast leg
    min_to_obstacles_m: float | None  # None: no obstacle
    min_to_fence_m: float | None
    inside_obstacles_m: float  # length of the legs inside the scene's own obstacles

    @property
    def ratio(self) -> float:
        return self.length_m / self.sweep_limit_m

    @property
    def broadcast_ratio(self) -> float:
        return self.broadcast_m / self.sweep_limit_m


def measure(paths: Sequence[tuple[np.ndarray, np.ndarray]], ws: Workspace, r: float) -> Coverage:
    """Measure paths given as (points (N, 2), broadcast flags (N-1,)) in the workspace's metres."""
    pts = [np.asarray(p, float).reshape(-1, 2) for p, _ in paths]
    flags = [np.asarray(b, bool).reshape(-1) for _, b in paths]
    segs = [legs(p) if len(p) > 1 else np.empty(0, dtype=object) for p in pts]
    lengths = [np.hypot(*np.diff(p, axis=0).T) for p in pts]
    on = np.concatenate([s[f] for s, f in zip(segs, flags)]) if segs else np.empty(0, object)
    served = shapely.union_all(shapely.buffer(on, r / 2)) if len(on) else shapely.Polygon()
    free = ws.free
    covered = float(shapely.intersection(free, served).area) / float(free.area)
    inside = 0.0
    if len(ws.obstacles) and segs:
        every = np.concatenate(segs)
        inside = float(
            shapely.length(shapely.intersection(every, ws.obstacle_union_original)).sum()
        )
    c = clearance_report(pts, ws)
    return Coverage(
        length_m=float(sum(x.sum() for x in lengths)),
        broadcast_m=float(sum(x[f].sum() for x, f in zip(lengths, flags))),
        sweep_limit_m=sweep_limit(ws, r),
        covered_pct=100.0 * covered,
        min_to_obstacles_m=c.min_to_obstacles_m,
        min_to_fence_m=c.min_to_fence_m,
        inside_obstacles_m=inside,
    )


def cells_sweep_limit(n: int, l: float, r: float) -> float:
    """n l^2 / r: the sweep limit of n empty cells of side l, what eqs. (3)-(5) are measured on."""
    return n * l * l / r

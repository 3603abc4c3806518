"""Which rows of a sweep are worth flying: the Pareto front and the recommendation.

A plan is better the shorter its complete trajectory (flight time, batteries) and the larger
its localizable share (the mission's purpose). A row is Pareto-optimal when no other row is at
least as short and localizes at least as much, and strictly better in one. The recommendation
for a target share is the shortest plan that reaches it with every radio seed swept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission.sweep.run import Row

DEFAULT_TARGET_SHARE = 0.99


def planned(row: Row) -> bool:
    """The row has both figures the choice weighs."""
    return row.complete_length_m is not None and row.localizable_share is not None


def pareto(rows: Sequence[Row]) -> np.ndarray:
    """(n,) bool: the Pareto-optimal rows (minimum complete length, maximum localizable share);
    rows without both figures are never on the front."""
    ok = np.array([planned(r) for r in rows], dtype=bool)
    length = np.array([r.complete_length_m if planned(r) else np.inf for r in rows], dtype=float)
    share = np.array([r.localizable_share if planned(r) else -np.inf for r in rows], dtype=float)
    # dominated[i, j]: row j dominates row i
    no_worse = (length[None, :] <= length[:, None]) & (share[None, :] >= share[:, None])
    better = (length[None, :] < length[:, None]) | (share[None, :] > share[:, None])
    dominated = (no_worse & better & ok[None, :]).any(axis=1)
    return ok & ~dominated


@dataclass(frozen=True)
class Recommendation:
    """The shortest plan whose worst share over the seeds reaches the target (row: that worst
    seed's), or None and the best share any plan reaches."""

    target_share: float
    row: Row | None
    best_share: float | None  # the highest worst-seed share of any plan


def recommend(rows: Sequence[Row], target_share: float = DEFAULT_TARGET_SHARE) -> Recommendation:
    """The recommendation for `target_share`; ties in length go to fewer sorties, then to the
    order of the sweep."""
    worst: dict[tuple, Row] = {}
    for r in rows:
        seen = worst.get(r.key)
        # a seed that cannot be planned disqualifies the plan
        if seen is None or (planned(seen) and _share(r) < _share(seen)):
            worst[r.key] = r
    plans = [r for r in worst.values() if planned(r)]
    reaching = [r for r in plans if _share(r) >= target_share]
    best = max((_share(r) for r in plans), default=None)
    chosen = min(reaching, key=lambda r: (r.complete_length_m, r.sorties), default=None)
    return Recommendation(target_share, chosen, best)


def _share(row: Row) -> float:
    """The localizable share; -inf for a row without one (below every target)."""
    return -np.inf if row.localizable_share is None else row.localizable_share

"""DO_SET_CAM_TRIGG_DIST as both autopilots run it: a broadcast every N metres of straight-line
distance from the previous one, solved exactly on each tick's segment.

Why a module: where a distance-triggered beacon fires decides where the virtual beacons are, and
it must not depend on the tick length (several broadcasts fall in one tick at high speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class DistanceTrigger:
    """The trigger state: spacing (0: off), the item that set it, the last broadcast position."""

    def __init__(self) -> None:
        self.distance = 0.0
        self.seq = -1
        self.last: tuple[float, float] | None = None

    def set(self, distance: float, seq: int, here: Sequence[float]) -> None:
        """Start (or stop, distance 0) triggering; the distance counts from `here`."""
        self.distance = distance
        self.seq = seq
        self.last = (here[0], here[1])

    def crossings(self, before: Sequence[float], after: Sequence[float]) -> list[tuple[float, ...]]:
        """(x, y, z, f) of every broadcast on the segment before -> after, f the fraction of the
        segment at which it falls; the last broadcast position moves along."""
        assert self.last is not None  # set() comes first
        n2 = self.distance * self.distance
        lx, ly = self.last
        if (after[0] - lx) ** 2 + (after[1] - ly) ** 2 < n2:
            return []
        ax, ay, bx, by = before[0], before[1], after[0] - before[0], after[1] - before[1]
        qa = bx * bx + by * by
        f = 0.0
        out = []
        while qa > 0.0 and (after[0] - lx) ** 2 + (after[1] - ly) ** 2 >= n2:
            ox, oy = ax - lx, ay - ly  # segment point at f = 0, seen from the last broadcast
            qb = 2.0 * (ox * bx + oy * by)
            qc = ox * ox + oy * oy - n2
            f = max(f, min(1.0, (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)))
            lx, ly = ax + f * bx, ay + f * by
            out.append((lx, ly, before[2] + f * (after[2] - before[2]), f))
        self.last = (lx, ly)
        return out

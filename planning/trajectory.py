"""Complete trajectory: the global walk with a local trajectory inside each empty cell."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """A metric polyline that records which legs broadcast and which cell each point serves.

    points:    (N, 2) float, local metres (x east, y north), in flying order.
    broadcast: (N-1,) bool, leg i (points[i] -> points[i+1]) belongs to a local trajectory, so
               the beacon broadcasts on it; transit and backtrack legs are False.
    cells:     (N,) int, the cell id each point lies in (the cell being covered or passed).
    spans:     (K, 3) int, one row per empty cell in the order it is covered:
               (cell id, index of the first point of its local trajectory, index of its last).
    """

    points: np.ndarray
    broadcast: np.ndarray
    cells: np.ndarray
    spans: np.ndarray

    @property
    def leg_lengths(self) -> np.ndarray:
        return np.hypot(*np.diff(self.points, axis=0).T)

    @property
    def length(self) -> float:
        return float(self.leg_lengths.sum())

"""The coverage of written missions: their sorties read back as flown paths with the legs that
broadcast, for planning.coverage.

Why from the files: what the autopilot flies is what was written (waypoints merged, stops, ways
home added by mission.build), so a coverage figure is only honest measured on the files.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from geo.frame import LocalFrame
from mission import commands as cmd
from mission.localize import written_path
from mission.model import Mission
from planning.coverage import Coverage, measure
from planning.workspace import Workspace


def broadcast_path(mission: Mission, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    """(points from home to home in the frame, which legs broadcast): a leg is on from the
    waypoint after which DO_SET_CAM_TRIGG_DIST(d > 0) runs until one with d = 0 runs."""
    points, _, events = written_path(mission, frame)
    state = np.zeros(len(points), dtype=np.int8)  # 1 on, -1 off, 0 unchanged at that point
    for at, command, p in events:
        if command == cmd.DO_SET_CAM_TRIGG_DIST:
            state[at] = 1 if p[0] > 0 else -1
    last = np.maximum.accumulate(np.where(state != 0, np.arange(len(points)), -1))
    on = (last >= 0) & (state[np.maximum(last, 0)] == 1)
    return points, on[:-1]


def measure_files(
    files: Sequence[str | Path], ws: Workspace, frame: LocalFrame, r: float
) -> Coverage:
    """planning.coverage.measure on the sorties written in `files`."""
    from mission.formats import read_mission

    return measure([broadcast_path(read_mission(f), frame) for f in files], ws, r)

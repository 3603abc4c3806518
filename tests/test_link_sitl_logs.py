"""The committed sitl_logs/ flights (made by sitl_logs/make_logs.sh through the whole chain) audit
clean: no obstacle incursion, every mission item reached, every beacon broadcast present where
the same plan flown offline broadcasts."""

from __future__ import annotations

import json

import numpy as np
import pytest

from geo.frame import LocalFrame
from mission.cli import main
from mission.fly.sim import fly
from mission.formats import read_mission
from tests.link_util import EXAMPLE, ROOT

LOGS = ROOT / "sitl_logs"
# log, plan, MAV_AUTOPILOT, broadcast message, how far a logged broadcast may be from the offline
# one (CAMERA_FEEDBACK carries its position; PX4's CAMERA_TRIGGER does not, replay interpolates)
CASES = [
    ("paper50_ardupilot.tlog", "paper50.plan", 3, "CAMERA_FEEDBACK", 0.5),
    ("paper50_px4_loss10.tlog", "paper50_px4.plan", 12, "CAMERA_TRIGGER", 2.0),
]


@pytest.mark.parametrize("log, plan, autopilot, message, within_m", CASES)
def test_sitl_log_audits_clean(log, plan, autopilot, message, within_m, capsys):
    path = LOGS / log
    assert path.stat().st_size < 1_000_000  # small enough to commit
    assert (
        main(["replay", str(path), "--area", str(EXAMPLE), "--plan", str(LOGS / plan), "--json"])
        == 0
    )
    audit = json.loads(capsys.readouterr().out)
    assert audit["clean"] and audit["violations"] == []
    assert audit["vehicle"]["autopilot"] == autopilot
    assert audit["area"]["inside_obstacles"] == {"time_s": 0.0, "episodes": 0, "first": []}
    assert audit["area"]["outside_area"]["time_s"] == 0.0
    assert audit["area"]["min_obstacle_distance_m"] > 0
    mission = read_mission(LOGS / plan)
    assert audit["plan"]["items_not_reached"] == [] and audit["plan"]["items"] == len(mission.items)
    assert audit["mission"]["completed"]
    # every broadcast the plan makes, flown offline by the same vehicle model, is in the log
    offline = fly(mission).beacons
    logged = audit["beacons"]["broadcasts"]
    assert audit["beacons"]["by_message"] == {message: len(offline)}
    frame = LocalFrame(*mission.home[:2])
    want = np.column_stack(
        frame.to_local(np.array([e.lon for e in offline]), np.array([e.lat for e in offline]))
    )
    got = np.column_stack(
        frame.to_local(np.array([b["lon"] for b in logged]), np.array([b["lat"] for b in logged]))
    )
    assert np.linalg.norm(want - got, axis=1).max() < within_m

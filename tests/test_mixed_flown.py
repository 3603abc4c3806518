"""Plan's default `--mixed cover` flown: the kinematic vehicle flies the sorties of the paper
scene at 10 m cells whose written waypoints have the most short legs into sharp turns (the
mixed cells' clipped lane pieces, where a vehicle that comes on too fast swings wide), and
replay's audit of the logs finds no obstacle entry, no fence breach and the 3 m clearance kept
(less the corner cutting test_real_maps allows). The legs are measured from the .plan files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely

from geo.frame import LocalFrame
from geo.scene import load_scene
from mission.formats import read_mission
from mission.logs.tlog import read_tlog
from planning.workspace import Workspace
from tests.paths import EXAMPLE
from tests.test_real_maps import CLEARANCE, WAYPOINT, _assert_clean, _fly_and_audit, plan_json

SHORT_M = 3.0  # a leg this short gives no room to brake from cruise speed (5 m/s at 2 m/s^2: 6 m)
SHARP_DEG = 30.0
FLOWN = 2  # sorties flown: each takes seconds to simulate and audit


def short_turns(plan_file: Path, frame: LocalFrame) -> int:
    """Legs shorter than SHORT_M between waypoints of the written sortie that end in a turn
    sharper than SHARP_DEG."""
    wp = np.array([(i.lon, i.lat) for i in read_mission(plan_file).items if i.command == WAYPOINT])
    d = np.diff(np.column_stack(frame.to_local(wp[:, 0], wp[:, 1])), axis=0)
    length = np.hypot(*d.T)
    d, length = d[length > 1e-3], length[length > 1e-3]
    unit = d / length[:, None]
    sharp = np.einsum("ij,ij->i", unit[:-1], unit[1:]) < math.cos(math.radians(SHARP_DEG))
    return int(np.count_nonzero((length[:-1] < SHORT_M) & sharp))


def test_the_default_cover_plan_flies_its_mixed_cells_within_the_clearance(tmp_path: Path) -> None:
    out = tmp_path / "paper10.plan"
    report = plan_json(
        str(EXAMPLE), "--cell-size", "10", "--coverage", "cells",
        "--clearance", f"{CLEARANCE:g}", "-o", str(out),
    )  # fmt: skip
    assert report["mixed"]["mode"] == "cover" and report["mixed"]["covered"] > 0
    scene = load_scene(EXAMPLE)
    frame = scene.frame()
    files = [Path(s["files"][0]) for s in report["mission"]["sorties"]]
    counts = [short_turns(f, frame) for f in files]
    hardest = sorted(range(len(files)), key=lambda k: -counts[k])[:FLOWN]
    assert all(counts[k] > 0 for k in hardest), counts  # the case the stops were for
    boundary = Workspace.from_scene(scene, frame).area.boundary  # the fence's outer line
    for k in hardest:
        r = _fly_and_audit(files[k], scene, tmp_path)
        _assert_clean(r)
        assert r["mission"]["completed"]
        log = read_tlog(tmp_path / files[k].with_suffix(".tlog").name)
        flown = shapely.points(np.column_stack(frame.to_local(log.lon, log.lat)))
        fence = float(shapely.distance(flown, boundary).min())
        assert fence >= CLEARANCE - 0.5, (k, fence)

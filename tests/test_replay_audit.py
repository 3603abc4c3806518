"""`mission-gen replay`: audits of simulated flights (clean, through an obstacle, out of the area),
of the real ArduPilot log against an independent computation, and of unreadable files."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from geo.frame import LocalFrame
from geo.scene import load_scene
from mission.cli import main
from mission.commands import FRAME_GLOBAL_RELATIVE_ALT
from mission.formats import read_mission
from mission.formats.plan import dumps_plan
from mission.logs.tlog import TlogWriter
from mission.model import Mission, MissionItem
from planning.workspace import Workspace
from tests.geojson_util import write_scene
from tests.paths import ARDUPILOT_TLOG, EXAMPLE
from tests.vehicle_util import LAND, TAKEOFF, TRIGG_DIST, WAYPOINT, do, geodesic_length


def replay(capsys, *argv: str) -> tuple[int, dict, str]:
    code = main(["replay", *argv, "--json"])
    out = capsys.readouterr()
    return code, json.loads(out.out) if out.out else {}, out.err


@pytest.fixture(scope="module")
def scene_path() -> Path:
    return EXAMPLE


@pytest.fixture(scope="module")
def paper_flight(tmp_path_factory, scene_path) -> tuple[Path, Path]:
    """The paper scenario planned at 50 m (one sortie), flown offline into a .tlog."""
    d = tmp_path_factory.mktemp("paper")
    plan = d / "paper.plan"
    assert (
        main(
            [
                "plan",
                str(scene_path),
                "--cell-size",
                "50",
                "--resolution",
                "25",
                "--max-items",
                "2000",
                "-o",
                str(plan),
            ]
        )
        == 0
    )
    tlog = d / "paper.tlog"
    assert main(["simulate", str(plan), "--tlog", str(tlog)]) == 0
    return plan, tlog


def scene_mission(
    scene_path: Path,
    start: tuple[float, float],
    end: tuple[float, float],
    firmware: str = "ardupilot",
    beacons: bool = False,
) -> Mission:
    """Home at `start` (scene metres), take off, fly to `end`, land: a straight track."""
    frame = load_scene(scene_path).frame()
    (lon0, lon1), (lat0, lat1) = frame.to_wgs84(
        np.array([start[0], end[0]]), np.array([start[1], end[1]])
    )
    items = [MissionItem(TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, 0, 0, 0, 20.0))]
    if beacons:
        items.append(do(TRIGG_DIST, 10.0, 0, 1))
    items += [
        MissionItem(
            WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, 0, float(lat1), float(lon1), 20.0)
        ),
        MissionItem(LAND, FRAME_GLOBAL_RELATIVE_ALT, (0,) * 7),
    ]
    return Mission(
        tuple(items), (float(lat0), float(lon0), 10.0), firmware=firmware, source="straight"
    )


def fly_to_tlog(m: Mission, d: Path, name: str, capsys) -> tuple[Path, Path, dict]:
    """Write the mission, simulate it into a .tlog; returns the simulate report too."""
    plan, tlog = d / f"{name}.plan", d / f"{name}.tlog"
    plan.write_text(dumps_plan(m))
    assert main(["simulate", str(plan), "--tlog", str(tlog), "--json"]) == 0
    return plan, tlog, json.loads(capsys.readouterr().out)


def test_simulated_paper_flight_replays_clean(paper_flight, scene_path, capsys) -> None:
    plan, tlog = paper_flight
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene_path), "--plan", str(plan))
    assert code == 0 and r["clean"] and r["violations"] == []
    assert (
        r["area"]["inside_obstacles"]["time_s"] == 0 and r["area"]["outside_area"]["episodes"] == 0
    )
    assert r["area"]["min_obstacle_distance_m"] > 0
    mission = read_mission(plan)
    assert r["plan"]["items_not_reached"] == [] and r["plan"]["items"] == len(mission.items)
    assert (
        r["plan"]["cross_track_m"]["max"] < 2.0
    )  # within the acceptance radius of the planned path
    assert r["samples"]["ignored_no_fix"] == 0 and r["vehicle"]["sysid"] == 1
    assert r["beacons"]["count"] > 0 and set(r["beacons"]["by_message"]) == {"CAMERA_FEEDBACK"}


def test_track_through_an_obstacle_breaks_the_rule(tmp_path: Path, scene_path, capsys) -> None:
    scene = load_scene(scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    for obstacle in ws.obstacles:  # an obstacle an east-west line can cross alone
        x0, y0, x1, y1 = obstacle.bounds
        cy = obstacle.centroid.y
        line = LineString([(x0 - 15, cy), (x1 + 15, cy)])
        others = [o for o in ws.obstacles if o is not obstacle]
        if ws.area.contains(line) and not any(line.intersects(o) for o in others):
            break
    else:
        pytest.fail("no obstacle crossable alone in the paper scene")
    plan, tlog, _ = fly_to_tlog(
        scene_mission(scene_path, (x0 - 15, cy), (x1 + 15, cy)), tmp_path, "through", capsys
    )
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene_path), "--plan", str(plan))
    assert code == 1 and not r["clean"] and "inside an obstacle" in r["violations"][0]
    inside = r["area"]["inside_obstacles"]
    chord = line.intersection(obstacle).length  # obstacles have no tolerance: the whole chord
    assert inside["episodes"] == 1 and inside["time_s"] == pytest.approx(chord / 5.0, abs=0.3)
    assert r["area"]["min_obstacle_distance_m"] == 0.0
    assert main(["replay", str(tlog)]) == 0  # without the area there is no rule to break
    capsys.readouterr()


def test_leaving_the_area_is_a_geofence_breach(tmp_path: Path, scene_path, capsys) -> None:
    scene = load_scene(scene_path)
    ws = Workspace.from_scene(scene, scene.frame())
    x0, y0, x1, y1 = ws.area.bounds
    y = next(
        v
        for v in np.linspace(y0 + 10, y1 - 10, 50)
        if not any(LineString([(x1 - 60, v), (x1 + 40, v)]).intersects(o) for o in ws.obstacles)
    )
    plan, tlog, _ = fly_to_tlog(
        scene_mission(scene_path, (x1 - 60, y), (x1 + 40, y)), tmp_path, "out", capsys
    )
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene_path))
    assert code == 1 and r["area"]["outside_area"]["episodes"] == 1
    assert r["area"]["outside_area"]["time_s"] > (40 - 0.5) / 5.0
    assert any("geofence" in v for v in r["violations"])


def test_px4_camera_triggers_are_placed_from_the_track(tmp_path: Path, scene_path, capsys) -> None:
    m = scene_mission(scene_path, (-200.0, -240.0), (200.0, -240.0), firmware="px4", beacons=True)
    plan, tlog, sim = fly_to_tlog(m, tmp_path, "px4", capsys)
    code, r, _ = replay(capsys, str(tlog))
    assert code == 0 and set(r["beacons"]["by_message"]) == {"CAMERA_TRIGGER"}
    got, want = r["beacons"]["broadcasts"], sim["broadcasts"]
    assert len(got) == len(want) > 30
    for g, w in zip(got, want):
        assert geodesic_length(np.array([g["lat"], w["lat"]]), np.array([g["lon"], w["lon"]])) < 0.5


def independent_track(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """GLOBAL_POSITION_INT of system 1 read with pymavlink directly: times, lat, lon, no-fix count."""
    from mission.mavlink_env import mavutil

    conn = mavutil().mavlink_connection(str(path), dialect="ardupilotmega")
    rows, no_fix = [], 0
    while (m := conn.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        if m.get_srcSystem() != 1:
            continue
        if m.lat == 0 and m.lon == 0:
            no_fix += 1
        else:
            rows.append((m._timestamp, m.lat / 1e7, m.lon / 1e7))
    conn.close()
    t, lat, lon = np.array(sorted(rows)).T
    return t, lat, lon, no_fix


def test_real_arducopter_log_matches_its_own_positions(capsys) -> None:
    path = ARDUPILOT_TLOG
    code, r, _ = replay(capsys, str(path))
    assert code == 0
    assert (
        r["vehicle"]["sysid"] == 1 and r["vehicle"]["mav_type"] == 2
    )  # a quadrotor, not the GCS (255)
    assert any(s["sysid"] == 255 and s.get("mav_type") == 6 for s in r["systems"])
    assert r["bad_data"] > 0
    t, lat, lon, no_fix = independent_track(path)
    assert (
        r["samples"]
        == {
            "used": len(t),
            "ignored_no_fix": no_fix,
            "ignored_bad_position": 0,
            "ignored_bad_time": 0,
        }
        and no_fix > 0
    )
    assert r["duration_s"] == pytest.approx(t[-1] - t[0], abs=0.01)
    assert r["distance_m"] == pytest.approx(geodesic_length(lat, lon), rel=0.002)
    assert r["altitude_m"]["rel_max"] > 5.0


def test_truncated_log_is_audited_up_to_the_cut(paper_flight, tmp_path: Path, capsys) -> None:
    _, tlog = paper_flight
    data = tlog.read_bytes()
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(data[: len(data) - 3])  # the last record loses its checksum
    code, r, err = replay(capsys, str(cut))
    assert (
        code == 0 and r["truncated"] and "truncated" in err and len(err.strip().splitlines()) == 1
    )
    _, whole, _ = replay(capsys, str(tlog))
    assert not whole["truncated"] and r["messages"] == whole["messages"] - 1


@pytest.mark.parametrize("content", [b"", b"\x00" * 7, "head20", "random"])
def test_unreadable_logs_exit_2_in_one_line(paper_flight, tmp_path: Path, capsys, content) -> None:
    if content == "head20":
        content = paper_flight[1].read_bytes()[:20]
    elif content == "random":
        content = random.Random(0).randbytes(60_000)
    bad = tmp_path / "bad.tlog"
    bad.write_bytes(content)
    code = main(["replay", str(bad)])
    out = capsys.readouterr()
    assert code == 2 and out.out == ""
    assert (
        len(out.err.strip().splitlines()) == 1
        and "bad.tlog" in out.err
        and "Traceback" not in out.err
    )


def test_a_log_without_a_vehicle_exits_2(tmp_path: Path, capsys) -> None:
    from mission.logs.tlog import TlogWriter

    path = tmp_path / "gcs.tlog"
    with TlogWriter(path, system=255, component=190) as w:
        for k in range(5):
            w.write(w.mav.heartbeat_encode(6, 8, 0, 0, 0), 100.0 + k)
    code = main(["replay", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and "no vehicle" in err
    assert main(["replay", str(tmp_path / "missing.tlog")]) == 2
    assert main(["replay", str(tmp_path)]) == 2
    capsys.readouterr()


def test_points_stay_outside_the_obstacles_of_the_plan_itself(paper_flight, scene_path) -> None:
    """Independent of replay: the simulated track, from the tlog, against the scene's obstacles."""
    _, tlog = paper_flight
    t, lat, lon, _ = independent_track(tlog)
    scene = load_scene(scene_path)
    frame = scene.frame()
    ws = Workspace.from_scene(scene, frame)
    x, y = frame.to_local(lon, lat)
    assert not shapely.intersects(shapely.points(x, y), ws.obstacle_union.buffer(-0.5)).any()


def track_tlog(path: Path, frame: LocalFrame, xy: np.ndarray, rate: float = 10.0) -> Path:
    """A vehicle reporting the positions `xy` (metres in `frame`) at `rate` Hz, 20 m up."""
    lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    with TlogWriter(path) as w:
        for k, (la, lo) in enumerate(zip(lat, lon)):
            t = 1000.0 + k / rate
            if k % int(rate) == 0:
                w.write(w.mav.heartbeat_encode(2, 3, 0, 0, 0), t)
            w.write(
                w.mav.global_position_int_encode(
                    int(k * 1000 / rate),
                    round(float(la) * 1e7),
                    round(float(lo) * 1e7),
                    30000,
                    20000,
                    0,
                    0,
                    0,
                    0,
                ),
                t,
            )
    return path


def straight(
    a: tuple[float, float], b: tuple[float, float], speed: float = 5.0, rate: float = 10.0
) -> np.ndarray:
    n = int(np.hypot(b[0] - a[0], b[1] - a[1]) / speed * rate) + 1
    return np.linspace(a, b, n)


@pytest.fixture()
def mast_scene(tmp_path: Path) -> tuple[Path, LocalFrame]:
    """A 200 m field with a 0.6 m mast at its centre and a wall to the north."""
    area = shapely.box(-100, -100, 100, 100)
    mast, wall = shapely.box(-0.3, -0.3, 0.3, 0.3), shapely.box(-50, 40, 50, 50)
    path = write_scene(tmp_path / "mast.geojson", area, [mast, wall])
    return path, load_scene(path).frame()


def test_a_straight_flight_through_a_thin_mast_is_an_entry(
    tmp_path: Path, mast_scene, capsys
) -> None:
    scene, frame = mast_scene
    ws = Workspace.from_scene(load_scene(scene), frame)
    mast = min(ws.obstacles, key=lambda o: o.area)
    c = mast.centroid
    tlog = track_tlog(
        tmp_path / "mast.tlog", frame, straight((c.x - 30, c.y + 0.05), (c.x + 30, c.y + 0.05))
    )
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene))
    inside = r["area"]["inside_obstacles"]
    assert code == 1 and "inside an obstacle" in r["violations"][0]
    chord = LineString([(c.x - 30, c.y + 0.05), (c.x + 30, c.y + 0.05)]).intersection(mast).length
    assert inside["episodes"] == 1 and inside["time_s"] == pytest.approx(chord / 5.0, abs=0.02)
    # The default 0.5 m tolerance does not hide it, nor does a larger one (it is for fence lines).
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene), "--tolerance", "2")
    assert code == 1 and r["area"]["inside_obstacles"]["episodes"] == 1


def test_along_a_wall_and_near_it_is_not_an_entry_but_closer_than_the_clearance(
    tmp_path: Path, mast_scene, capsys
) -> None:
    scene, frame = mast_scene
    ws = Workspace.from_scene(load_scene(scene), frame)
    wall = max(ws.obstacles, key=lambda o: o.area)
    x0, y0, x1, _ = wall.bounds
    for name, dy in (("along", 0.0), ("near", 0.53)):
        track = straight((x0 + 10, y0 - dy), (x1 - 10, y0 - dy))
        tlog = track_tlog(tmp_path / f"{name}.tlog", frame, track)
        code, r, out = replay(capsys, str(tlog), "--area", str(scene), "--clearance", "3")
        assert code == 0 and r["area"]["inside_obstacles"]["episodes"] == 0, name
        close = r["area"]["closer_than_clearance"]
        assert close["min_distance_m"] == pytest.approx(dy, abs=0.02)
        independent = shapely.distance(shapely.points(track), wall)
        assert close["min_distance_m"] == pytest.approx(independent.min(), abs=0.01)
        assert close["episodes"] == 1 and close["time_s"] == pytest.approx(
            (len(track) - 1) / 10.0, abs=0.01
        )
    assert main(["replay", str(tlog), "--area", str(scene), "--clearance", "3"]) == 0
    assert "clearance 3 m:" in capsys.readouterr().out
    _, r, _ = replay(capsys, str(tlog), "--area", str(scene))
    assert "closer_than_clearance" not in r["area"]


def test_a_log_far_from_the_area_is_flagged(tmp_path: Path, mast_scene, capsys) -> None:
    scene, frame = mast_scene
    tlog = track_tlog(tmp_path / "far.tlog", frame, straight((5000.0, 5000.0), (5100.0, 5000.0)))
    code, r, _ = replay(capsys, str(tlog), "--area", str(scene))
    assert code == 1 and any("wrong area file" in v for v in r["violations"])
    assert r["area"]["distance_to_area_m"] > 5000
    near = track_tlog(tmp_path / "near.tlog", frame, straight((150.0, 0.0), (160.0, 0.0)))
    code, r, _ = replay(capsys, str(near), "--area", str(scene))  # outside, but the right area
    assert code == 1 and not any("wrong area file" in v for v in r["violations"])

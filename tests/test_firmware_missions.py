"""Missions as the real autopilots take them, checked over the files `plan` writes: commands
without a position in MAV_FRAME_MISSION, yaw NaN exactly where each firmware allows it, a stated
home altitude, QGroundControl's altitude keys, and Mission Planner's fence and rally files read
back by pymavlink and MAVSDK."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from geo.errors import InputError
from geo.scene import load_scene
from mission import commands as cmd
from mission.cli import main
from mission.firmware import FIRMWARES
from mission.fly.acceptance import check_item
from mission.fly.protocol import WireItem
from mission.formats.fence_files import dumps_rally
from mission.formats.mavsdk_import import import_plan, offline_mission_raw
from mission.mavlink_env import mavutil
from mission.plan import MissionOptions, PlanOptions, plan_mission
from tests.geojson_util import feature, write_scene
from tests.link_util import as_tuples, download, expected_items, free_udp_port, sim_vehicle
from tests.paths import EXAMPLE

HOME_AMSL = 42.5
# Commands whose p4 is a heading; the firmware decides where NaN may stand (firmware.nan_params).
NAN_YAW = {"ardupilot": {16, 21, 22}, "px4": {16, 17, 21, 22}}


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[str, Path]:
    """The paper scenario at 50 m cells, written as .plan and .waypoints for each firmware."""
    out = {}
    for firmware in FIRMWARES:
        base = tmp_path_factory.mktemp(firmware) / "paper"
        options = "--cell-size 50 --resolution 50 --speed 10 --end loiter".split()
        argv = [str(EXAMPLE), *options, "--firmware", firmware, "--home-amsl", str(HOME_AMSL)]
        assert main([*argv, "--format", "plan", "waypoints", "-o", str(base)]) == 0
        out[firmware] = base
    return out


def _plan(base: Path) -> dict:
    return json.loads(base.with_suffix(".plan").read_text())


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_commands_without_a_position_are_in_frame_2(written, firmware: str) -> None:
    fw = FIRMWARES[firmware]
    for it in _plan(written[firmware])["mission"]["items"]:
        positioned = cmd.is_nav(it["command"]) and it["command"] != cmd.NAV_RETURN_TO_LAUNCH
        assert it["frame"] == (cmd.FRAME_GLOBAL_RELATIVE_ALT if positioned else cmd.FRAME_MISSION)
        p = [math.nan if v is None else float(v) for v in it["params"]]
        wire = WireItem(0, it["frame"], it["command"], 0, 1, *p[:4],
                        round(p[4] * 1e7), round(p[5] * 1e7), p[6])  # fmt: skip
        assert check_item(fw, cmd.MISSION, wire, 2) == cmd.MISSION_RESULT_ACCEPTED


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_rtl_is_in_frame_2_in_every_sortie(tmp_path: Path, firmware: str) -> None:
    """A split plan: every sortie but the last ends with RTL, the last one too by default."""
    base = tmp_path / "split"
    argv = [str(EXAMPLE), "--cell-size", "50", "--resolution", "50", "--max-items", "40"]
    assert main([*argv, "--firmware", firmware, "--home-amsl", "0", "-o", str(base)]) == 0
    files = sorted(tmp_path.glob("split_*.plan"))
    assert len(files) >= 2
    for path in files:
        items = json.loads(path.read_text())["mission"]["items"]
        rtl = [it for it in items if it["command"] == cmd.NAV_RETURN_TO_LAUNCH]
        assert len(rtl) == 1 and rtl[0] is items[-1] and rtl[0]["frame"] == cmd.FRAME_MISSION
        assert rtl[0]["params"] == [0.0] * 7


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_yaw_is_null_exactly_where_the_firmware_allows_nan(written, firmware: str) -> None:
    fw = FIRMWARES[firmware]
    items = _plan(written[firmware])["mission"]["items"]
    assert {it["command"] for it in items} >= {16, 22, 17}  # takeoff, waypoints, loiter end
    for it in items:
        nulls = [k for k, v in enumerate(it["params"]) if v is None]
        assert nulls == ([3] if it["command"] in NAN_YAW[firmware] else [])
        params = [math.nan if v is None else v for v in it["params"]]
        assert fw.bad_nan_param(it["command"], params) is None


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_mavsdk_imports_the_plan_with_nan_yaw_and_rtl_frame(written, firmware: str) -> None:
    base = written[firmware]
    with offline_mission_raw(firmware) as mission_raw:
        data = import_plan(mission_raw, base.with_suffix(".plan"))
    first = FIRMWARES[firmware].first_seq  # ArduPilot: MAVSDK puts home in front
    items = data.mission_items[first:]
    assert len(items) == len(_plan(base)["mission"]["items"])
    for it in items:
        assert math.isnan(it.param4) == (it.command in NAN_YAW[firmware])
    if first:
        home = data.mission_items[0]
        assert home.frame == cmd.FRAME_GLOBAL_INT and home.z == pytest.approx(HOME_AMSL)


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_qgc_altitude_keys_and_stated_home(written, firmware: str) -> None:
    mission = _plan(written[firmware])["mission"]
    assert mission["plannedHomePosition"][2] == HOME_AMSL
    assert mission["globalPlanAltitudeMode"] == 1  # every positioned item is relative
    keys = {"AltitudeMode", "Altitude", "AMSLAltAboveTerrain"}
    for it in mission["items"]:
        if it["frame"] == cmd.FRAME_GLOBAL_RELATIVE_ALT:
            assert it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6]
            assert it["AMSLAltAboveTerrain"] is None
        else:
            assert not keys & set(it)


@pytest.mark.parametrize("firmware", list(FIRMWARES))
def test_waypoints_load_in_pymavlink_with_home_altitude_and_nan_yaw(written, firmware) -> None:
    mavutil()  # mavwp builds MISSION_ITEMs with the MAVLink 2 dialect
    from pymavlink import mavwp

    base = written[firmware]
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(base.with_suffix(".waypoints")))
    assert n == len(_plan(base)["mission"]["items"]) + 1
    home = loader.wp(0)
    assert (home.frame, home.command, home.z) == (cmd.FRAME_GLOBAL, 16, pytest.approx(HOME_AMSL))
    for i in range(1, n):
        w = loader.wp(i)
        assert math.isnan(w.param4) == (w.command in NAN_YAW[firmware])
    assert "\tNaN\t" in base.with_suffix(".waypoints").read_text()  # .NET's spelling


def test_fence_file_reads_back_in_pymavlink(written) -> None:
    mavutil()
    from pymavlink import mavwp

    base = written["ardupilot"]
    fence = load_fence_polygons(base)
    plan = _plan(base)
    expected = [(p["inclusion"], p["polygon"]) for p in plan["geoFence"]["polygons"]]
    assert len(expected) >= 2 and [inc for inc, _ in fence[1]] == [inc for inc, _ in expected]
    for (_, got), (_, want) in zip(fence[1], expected):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)
    assert fence[0] == pytest.approx(plan["mission"]["plannedHomePosition"][:2], abs=1e-8)
    loader = mavwp.MissionItemProtocol_Fence()  # MAVProxy's `fence load`
    n = loader.load(str(base.with_name("paper.fence.waypoints")))
    assert n == 1 + sum(len(v) for _, v in expected)
    assert {loader.wp(i).mission_type for i in range(n)} == {cmd.FENCE}
    assert not base.with_name("paper.ral").exists()  # no rally point, no rally file


def load_fence_polygons(base: Path) -> tuple[list[float], list[tuple[bool, list]]]:
    """Return point and polygons of a fence file, grouped by each vertex's count (param1)."""
    mavutil()
    from pymavlink import mavwp

    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(base.with_name(base.name + ".fence.waypoints")))
    items = [loader.wp(i) for i in range(loader.count())]
    assert items[0].command == 5000 and items[0].seq == 0
    polygons: list[tuple[bool, list]] = []
    counts: list[int] = []
    for w in items[1:]:
        assert w.command in (5001, 5002) and w.frame == cmd.FRAME_GLOBAL
        if not polygons or len(polygons[-1][1]) == counts[-1]:
            polygons.append((w.command == 5001, []))
            counts.append(int(w.param1))
        assert (w.command == 5001, int(w.param1)) == (polygons[-1][0], counts[-1])
        polygons[-1][1].append([w.x, w.y])
    assert [len(v) for _, v in polygons] == counts  # the last polygon is complete too
    return [items[0].x, items[0].y], polygons


def test_rally_file_reads_back_in_pymavlink(tmp_path: Path) -> None:
    mavutil()
    from pymavlink import mavwp

    lat, lon = 36.0012345, 120.1198765
    mission = plan_mission(EXAMPLE, MissionOptions(PlanOptions(cell_size=50, resolution=50)))
    one = dataclasses.replace(
        mission.missions[0], rally=((lat, lon, 25.0), (lat + 1e-3, lon, 30.5))
    )
    path = tmp_path / "r.ral"
    path.write_text(dumps_rally(one))
    legacy = mavwp.MAVRallyLoader()
    assert legacy.load(str(path)) == 2
    p = legacy.rally_point(1)
    assert (p.lat, p.lng, p.alt) == (round((lat + 1e-3) * 1e7), round(lon * 1e7), 30)
    items = mavwp.MissionItemProtocol_Rally()  # MAVProxy's `rally load`
    items.load(str(path))
    assert [(w.command, w.frame) for w in items.wpoints] == [(5100, 3)] * 2
    assert dumps_rally(mission.missions[0]) is None


def test_a_plan_without_rally_points_removes_an_old_rally_file(tmp_path: Path) -> None:
    (tmp_path / "p.ral").write_text("RALLY\t36\t120\t20\t0\t0\t0\n")
    (tmp_path / "p.fence.waypoints").write_text("old\n")
    argv = [str(EXAMPLE), "--cell-size", "50", "--resolution", "50", "--home-amsl", "3"]
    assert main([*argv, "--format", "waypoints", "--no-fence", "-o", str(tmp_path / "p")]) == 0
    assert sorted(f.name for f in tmp_path.iterdir()) == ["p.waypoints"]


def _scene_with_home(tmp_path: Path, coords: list, name: str = "h") -> Path:
    path = write_scene(tmp_path / f"{name}.geojson", box(0, 0, 200, 150))
    doc = json.loads(path.read_text())
    doc["features"].append(feature({"type": "Point", "coordinates": coords}, role="home"))
    path.write_text(json.dumps(doc))
    return path


def test_home_altitude_comes_from_the_option_then_the_home_point(tmp_path: Path, capsys) -> None:
    area = json.loads(write_scene(tmp_path / "a.geojson", box(0, 0, 200, 150)).read_text())
    lon, lat = area["features"][0]["geometry"]["coordinates"][0][0]
    lon, lat = lon + 2e-4, lat + 2e-4
    fast = PlanOptions(cell_size=25, resolution=25)
    stated = _scene_with_home(tmp_path, [lon, lat, 123.25], "stated")
    assert load_scene(stated).home_amsl == 123.25
    assert plan_mission(stated, MissionOptions(fast)).missions[0].home[2] == 123.25
    chosen = plan_mission(stated, MissionOptions(fast, home_amsl=-7.5))
    assert {m.home[2] for m in chosen.missions} == {-7.5}
    flat = _scene_with_home(tmp_path, [lon, lat], "flat")
    assert load_scene(flat).home_amsl is None
    assert plan_mission(flat, MissionOptions(fast)).missions[0].home[2] == 0.0
    capsys.readouterr()
    assert main([str(flat), "--cell-size", "25", "-o", str(tmp_path / "f.plan")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no home altitude stated" in err[0] and "flat.geojson" in err[0]
    assert json.loads((tmp_path / "f.plan").read_text())["mission"]["plannedHomePosition"][2] == 0
    assert main([str(stated), "--cell-size", "25", "-o", str(tmp_path / "s.plan")]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    "coords, message",
    [
        ([120.1201, 36.0001, "high"], "altitude 'high' is not numeric"),
        ([120.1201, 36.0001, None], "altitude None is not numeric"),
    ],
)
def test_a_bad_home_altitude_is_bad_input_naming_the_file(tmp_path, coords, message) -> None:
    path = _scene_with_home(tmp_path, coords)
    with pytest.raises(InputError, match=message) as exc:
        load_scene(path)
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)


def test_a_nan_home_altitude_option_is_refused() -> None:
    with pytest.raises(InputError, match="^home_amsl nan: must be a finite altitude"):
        MissionOptions(home_amsl=math.nan).check()


@pytest.mark.timeout(90)
def test_a_px4_mission_uploads_to_the_px4_vehicle(written, tmp_path, capsys) -> None:
    """RTL in frame 2 and NaN yaw, as PX4 takes them; the vehicle holds what MAVSDK sent."""
    plan = tmp_path / "px4.plan"
    text = written["px4"].with_suffix(".plan").read_text()
    doc = json.loads(text)
    doc["mission"]["items"][-1] = {  # end with RTL, the item PX4 refused in frame 3
        **doc["mission"]["items"][-1],
        "command": 20,
        "frame": 2,
        "params": [0.0] * 7,
    }
    for key in ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain"):
        doc["mission"]["items"][-1].pop(key, None)
    plan.write_text(json.dumps(doc))
    port = free_udp_port()
    home = "{:.7f},{:.7f},{}".format(*doc["mission"]["plannedHomePosition"])
    with sim_vehicle(
        tmp_path, "--connect", f"udpout:127.0.0.1:{port}", "--autopilot", "px4", "--home", home
    ):
        rc = main(
            ["upload", str(plan), "--connect", f"udpin://127.0.0.1:{port}", "--timeout", "30"]
        )
        assert rc == 0, capsys.readouterr().err
        held = as_tuples(download(port, 20))
    assert held == expected_items(plan, firmware="px4")
    assert held[-1][1:3] == (cmd.FRAME_MISSION, 20)

"""The mission file formats: .plan and .waypoints written, read back, and checked by MAVSDK and pymavlink."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from geo.errors import InputError
from mission.commands import FRAME_GLOBAL_RELATIVE_ALT, FRAME_MISSION
from mission.formats import read_mission
from mission.formats.mavsdk_import import import_plan, offline_mission_raw
from mission.formats.plan import dumps_plan
from mission.formats.waypoints import dumps_waypoints
from mission.model import FencePolygon, Mission, MissionItem
from tests.paths import MISSION_PLANNER_FILE

MP_FILE = MISSION_PLANNER_FILE


def _mission(firmware: str = "ardupilot") -> Mission:
    """A small mission with every kind of item and a fence and rally point, full-precision coordinates."""
    lat, lon = 36.001234567891, 120.123456789012
    items = (
        MissionItem(22, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, 0, lat, lon, 30.0)),
        MissionItem(178, FRAME_MISSION, (1, 5.0, -1, 0, 0, 0, 0)),
        MissionItem(206, FRAME_MISSION, (5.0, 0, 1, 0, 0, 0, 0)),
        MissionItem(16, FRAME_GLOBAL_RELATIVE_ALT, (1.0, 0, 0, 0, lat + 1e-4, lon - 2e-4, 30.0)),
        MissionItem(203, FRAME_MISSION, (0, 0, 0, 0, 1, 0, 0)),
        MissionItem(206, FRAME_MISSION, (0, 0, 0, 0, 0, 0, 0)),
        MissionItem(20, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, 0, 0, 0, 0)),
    )
    fence = (
        FencePolygon(((lat, lon), (lat + 0.01, lon), (lat + 0.01, lon + 0.01)), True),
        FencePolygon(
            ((lat + 0.001, lon + 0.001), (lat + 0.002, lon + 0.001), (lat + 0.002, lon + 0.002)),
            False,
        ),
    )
    return Mission(items, (lat, lon, 12.5), firmware, fence=fence, rally=((lat, lon, 30.0),))


def test_plan_document_has_the_fields_qgc_and_mavsdk_require(tmp_path: Path) -> None:
    doc = json.loads(dumps_plan(_mission()))
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and type(doc["version"]) is int
    m = doc["mission"]
    assert m["version"] == 2 and type(m["version"]) is int
    assert m["firmwareType"] == 3 and m["plannedHomePosition"] == [
        36.001234567891,
        120.123456789012,
        12.5,
    ]
    assert [it["doJumpId"] for it in m["items"]] == list(range(1, 8))
    assert all(len(it["params"]) == 7 for it in m["items"])
    assert doc["geoFence"]["version"] == 2 and len(doc["geoFence"]["polygons"]) == 2
    assert doc["rallyPoints"] == {
        "version": 2,
        "points": [[36.001234567891, 120.123456789012, 30.0]],
    }
    assert json.loads(dumps_plan(_mission("px4")))["mission"]["firmwareType"] == 12


def test_plan_and_waypoints_round_trip(tmp_path: Path) -> None:
    mission = _mission()
    (tmp_path / "m.plan").write_text(dumps_plan(mission))
    assert read_mission(tmp_path / "m.plan") == mission
    (tmp_path / "m.waypoints").write_text(dumps_waypoints(mission))
    back = read_mission(tmp_path / "m.waypoints")
    assert back.home == pytest.approx(mission.home, abs=1e-8)
    assert [(i.command, i.frame, i.autocontinue) for i in back.items] == [
        (i.command, i.frame, i.autocontinue) for i in mission.items
    ]
    for a, b in zip(back.items, mission.items):
        assert a.params == pytest.approx(b.params, abs=5e-9)


def test_nan_is_never_written_as_a_token() -> None:
    """QGC spells NaN null; json's NaN token would make MAVSDK reject the file."""
    item = MissionItem(16, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, math.nan, 36.0, 120.0, 30))
    text = dumps_plan(Mission((item,), (36.0, 120.0, 0.0)))
    assert "NaN" not in text
    assert json.loads(text)["mission"]["items"][0]["params"][3] is None
    with pytest.raises(InputError, match="infinite"):
        dumps_plan(Mission((MissionItem(16, 2, (math.inf, 0, 0, 0, 0, 0, 0)),), (36.0, 120.0, 0.0)))


def test_waypoints_layout_tabs_lf_home_on_line_0() -> None:
    text = dumps_waypoints(_mission())
    lines = text.split("\n")
    assert lines[0] == "QGC WPL 110" and lines[-1] == "" and "\r" not in text
    rows = [line.split("\t") for line in lines[1:-1]]
    assert all(len(r) == 12 for r in rows)
    assert rows[0][:4] == ["0", "1", "0", "16"] and rows[0][8] == "36.00123457"
    assert [int(r[0]) for r in rows] == list(range(8))
    assert rows[4][8] == "36.00133457" and rows[4][9] == "120.12325679"


def test_waypoints_load_in_pymavlink(tmp_path: Path) -> None:
    from pymavlink import mavwp

    (tmp_path / "m.waypoints").write_text(dumps_waypoints(_mission()))
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "m.waypoints")) == 8
    assert loader.wp(4).command == 16 and loader.wp(4).param1 == 1.0


def test_mission_planner_file_reads_back_with_the_same_items() -> None:
    lines = MP_FILE.read_text().split("\n")[1:]
    rows = [line.split() for line in lines if line.strip()]
    for source in (MP_FILE,):
        mission = read_mission(source)
        assert mission.home == (float(rows[0][8]), float(rows[0][9]), float(rows[0][10]))
        assert len(mission.items) == len(rows) - 1 == 6
        for item, row in zip(mission.items, rows[1:]):
            assert item.command == int(row[3]) and item.frame == int(row[2])
            assert item.params == tuple(float(v) for v in row[4:11])
            assert item.autocontinue == bool(int(row[11]))
    assert mission.items[0].command == 22  # takeoff first, home is not an item


def test_read_accepts_any_whitespace_and_crlf(tmp_path: Path) -> None:
    text = MP_FILE.read_text().replace("\t", "   ").replace("\n", "\r\n")
    (tmp_path / "spaces.txt").write_text(text)
    assert read_mission(tmp_path / "spaces.txt").items == read_mission(MP_FILE).items


def test_read_qgc_survey_complex_item(tmp_path: Path) -> None:
    doc = json.loads(dumps_plan(_mission()))
    simple = doc["mission"]["items"]
    doc["mission"]["items"] = [
        simple[0],
        {
            "type": "ComplexItem",
            "complexItemType": "survey",
            "version": 5,
            "TransectStyleComplexItem": {"Items": simple[1:4]},
        },
        *simple[4:],
    ]
    (tmp_path / "survey.plan").write_text(json.dumps(doc))
    assert read_mission(tmp_path / "survey.plan").items == _mission().items


@pytest.mark.parametrize("firmware, extra", [("ardupilot", 1), ("px4", 0)])
def test_mavsdk_importer_accepts_our_plan(tmp_path: Path, firmware: str, extra: int) -> None:
    """MAVSDK inserts plannedHomePosition as item 0 for ArduPilot only."""
    mission = _mission(firmware)
    (tmp_path / "m.plan").write_text(dumps_plan(mission))
    with offline_mission_raw(firmware) as mission_raw:
        data = import_plan(mission_raw, tmp_path / "m.plan")
    assert len(data.mission_items) == len(mission.items) + extra
    assert [i.command for i in data.mission_items[extra:]] == [i.command for i in mission.items]
    assert len(data.geofence_items) == 6 and len(data.rally_items) == 1
    wp = data.mission_items[extra + 3]
    assert (wp.x, wp.y) == (round(mission.items[3].lat * 1e7), round(mission.items[3].lon * 1e7))


def test_mavsdk_refusal_is_one_line(tmp_path: Path) -> None:
    doc = json.loads(dumps_plan(_mission()))
    doc["version"] = 1.5
    (tmp_path / "bad.plan").write_text(json.dumps(doc))
    with offline_mission_raw() as mission_raw:
        with pytest.raises(
            InputError, match=r"bad\.plan: MAVSDK refuses this \.plan: FAILED_TO_PARSE"
        ):
            import_plan(mission_raw, tmp_path / "bad.plan")


def _plan_with(tmp_path: Path, edit) -> Path:
    doc = json.loads(dumps_plan(_mission()))
    edit(doc)
    path = tmp_path / "edited.plan"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(version="1"), r"'version' is missing or not an integer"),
        (lambda d: d.update(version=2), r"version 2 is not supported"),
        (lambda d: d.update(fileType="Survey"), r"fileType is not 'Plan'"),
        (lambda d: d["mission"].update(version=1), r"mission: version 1 is not supported"),
        (lambda d: d["mission"].pop("plannedHomePosition"), r"plannedHomePosition' is missing"),
        (
            lambda d: d["mission"]["items"][3]["params"].pop(),
            r"mission item 3: 'params' has 6 values",
        ),
        (
            lambda d: d["mission"]["items"][3]["params"].__setitem__(4, 95.0),
            r"mission item 3: latitude 95",
        ),
        (lambda d: d["mission"]["items"][2].update(command="206"), r"mission item 2: 'command'"),
        (
            lambda d: d["mission"]["items"][1].update(type="Fancy"),
            r"mission item 1: item type 'Fancy' is not SimpleItem",
        ),
        (
            lambda d: d["mission"]["items"][1]["params"].__setitem__(0, "x"),
            r"item 1: param 1: 'x' is not",
        ),
        (
            lambda d: d["geoFence"]["polygons"][1]["polygon"][2].pop(),
            r"geoFence polygon 1: vertex 2",
        ),
    ],
)
def test_bad_plan_names_file_and_item(tmp_path: Path, edit, message: str) -> None:
    path = _plan_with(tmp_path, edit)
    with pytest.raises(InputError, match=message) as exc:
        read_mission(path)
    assert str(exc.value).startswith(str(path)) and "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", r"not a mission file"),
        ("hello\n", r"not a mission file"),
        ("{not json", r"not a \.plan: invalid JSON"),
        ("QGC WPL 100\n", r"not a QGC WPL 110 file"),
        ("QGC WPL 110\n", r"no home line"),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t36\t120\t5\t1\n1\t0\t3\t16\t0\t0\t0\n",
            r"line 3: .*7 values",
        ),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t36\t120\t5\t1\n1\t0\t3\t16\t0\t0\t0\t0\tabc\t120\t5\t1\n",
            r"line 3: could not convert",
        ),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t36\t190\t5\t1\n",
            r"item 0 \(home\): latitude 36.0 / longitude 190",
        ),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t36\t120\t5\t1\n1\t0\t3\t16\t0\t0\t0\t0\tnan\t120\t5\t1\n",
            r"item 1: position .* not finite",
        ),
    ],
)
def test_bad_mission_text_is_one_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.mission"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as exc:
        read_mission(path)
    assert str(exc.value).startswith(str(path)) and "\n" not in str(exc.value)


def test_unreadable_mission_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read"):
        read_mission(tmp_path / "missing.plan")
    (tmp_path / "bin.plan").write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(InputError, match="not UTF-8"):
        read_mission(tmp_path / "bin.plan")


def test_items_with_an_altitude_carry_qgc_altitude_keys() -> None:
    """SimpleMissionItem::save writes AltitudeMode / Altitude / AMSLAltAboveTerrain together, for
    items that specify an altitude only; the plan's mode is Mixed (0) when the items differ."""
    doc = json.loads(dumps_plan(_mission()))
    keys = {"AltitudeMode", "Altitude", "AMSLAltAboveTerrain"}
    for it in doc["mission"]["items"]:
        if it["frame"] == FRAME_GLOBAL_RELATIVE_ALT:
            assert (it["AltitudeMode"], it["Altitude"], it["AMSLAltAboveTerrain"]) == (
                1,
                it["params"][6],
                None,
            )
        else:
            assert not keys & set(it)
    assert doc["mission"]["globalPlanAltitudeMode"] == 1
    mixed = _mission()
    amsl = MissionItem(16, 0, (0, 0, 0, 0, 36.0, 120.0, 80.0))
    doc = json.loads(dumps_plan(Mission((*mixed.items, amsl), mixed.home)))
    assert (
        doc["mission"]["items"][-1]["AltitudeMode"] == 2
        and doc["mission"]["globalPlanAltitudeMode"] == 0
    )


def test_nan_yaw_is_written_as_dotnet_spells_it_and_reads_back(tmp_path: Path) -> None:
    item = MissionItem(16, FRAME_GLOBAL_RELATIVE_ALT, (0, 0, 0, math.nan, 36.0, 120.0, 30))
    text = dumps_waypoints(Mission((item,), (36.0, 120.0, 55.0)))
    assert text.splitlines()[2].split("\t")[7] == "NaN"
    (tmp_path / "m.waypoints").write_text(text)
    back = read_mission(tmp_path / "m.waypoints")
    assert math.isnan(back.items[0].params[3]) and back.home[2] == 55.0


def test_fence_file_has_the_return_point_then_every_vertex() -> None:
    from mission.formats.fence_files import dumps_fence

    mission = _mission()
    rows = [line.split("\t") for line in dumps_fence(mission).splitlines()[1:]]
    assert all(len(r) == 12 for r in rows) and [int(r[0]) for r in rows] == list(range(len(rows)))
    assert rows[0][3] == "5000" and (float(rows[0][8]), float(rows[0][9])) == pytest.approx(
        mission.home[:2]
    )
    assert [(r[3], r[4]) for r in rows[1:]] == [("5001", "3.00000000")] * 3 + [
        ("5002", "3.00000000")
    ] * 3
    assert dumps_fence(Mission(mission.items, mission.home)) is None


def test_compact_plan_is_what_the_json_encoder_writes(paper_scene_path) -> None:
    """The items written by hand (mission.formats.plan.compact_plan) are the encoder's text:
    NaN params as null, every frame's altitude fields, the fence and home as they are."""
    from mission.formats.plan import compact_plan, plan_document
    from mission.plan import plan_mission

    mission = plan_mission(paper_scene_path).sorties[0].mission
    odd = MissionItem(178, 2, (1.0, math.nan, -1.0, 0.1 + 0.2, 1e-300, -0.0, 7.0), False)
    # items alike but for the sign of a zero are two kinds; integers are written as floats
    signed = MissionItem(16, 3, (0.0, -0.0, 0, math.nan, math.nan, 1e16, 30))
    mission = replace(
        mission, items=(odd, *mission.items, odd, signed, replace(signed, params=(0.0,) * 7))
    )
    want = json.dumps(plan_document(mission), separators=(",", ":"), allow_nan=False)
    assert compact_plan(mission) == want
    for k in (1, 4):  # infinity in a param or in the position: refused, as the encoder does
        params = list(odd.params)
        params[k] = math.inf
        with pytest.raises(InputError, match="infinite"):
            dumps_plan(replace(mission, items=(*mission.items, replace(odd, params=tuple(params)))))

"""`mission-gen AREA.geojson`: the paper scenario end to end, checked by MAVSDK, pymavlink and an
independent geometry check (lat/lon back to metres through a fresh pyproj projection, shapely)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import CRS, Transformer
from shapely.geometry import shape

from mission.build.beacon import flown_corners
from mission.cli import main
from mission.fly.vehicle import VehicleParams
from mission.formats.mavsdk_import import import_plan, offline_mission_raw
from mission.formats.outputs import COMPANIONS

POSITION_COMMANDS = {16, 17, 21, 22}  # waypoint, loiter, land, takeoff
RTL, TRIGG_DIST = 20, 206


class Scene:
    """The scene straight from the GeoJSON, in metres of a projection built here, not by geo/."""

    def __init__(self, path: Path) -> None:
        doc = json.loads(path.read_text())
        feats = doc["features"]
        area = shape(next(f["geometry"] for f in feats if f["properties"].get("role") == "area"))
        c = area.centroid
        crs = CRS.from_proj4(f"+proj=aeqd +lat_0={c.y} +lon_0={c.x} +ellps=WGS84 +units=m")
        self._fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self.area = self.local_geometry(area)
        self.obstacles = [
            self.local_geometry(shape(f["geometry"]))
            for f in feats
            if f["properties"].get("role") == "obstacle"
        ]

    def local(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        x, y = self._fwd.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return np.column_stack([x, y])

    def local_geometry(self, g):
        return shapely.transform(g, lambda xy: self.local(xy[:, 1], xy[:, 0]))


def exit_code(argv: list[str]) -> int:
    """main()'s status, also for the usage errors argparse reports by SystemExit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def flown_positions(plan: dict) -> np.ndarray:
    """(lat, lon) of every point the vehicle flies through, in order; RTL returns to home."""
    home = plan["mission"]["plannedHomePosition"][:2]
    out = []
    for it in plan["mission"]["items"]:
        if it["command"] in POSITION_COMMANDS:
            assert it["frame"] == 3
            out.append(it["params"][4:6])
        elif it["command"] == RTL:
            out.append(home)
    return np.array(out)


def check_legs_free(scene: Scene, plan: dict) -> int:
    """Every leg between consecutive positions stays inside the area and outside every obstacle."""
    pos = flown_positions(plan)
    xy = scene.local(pos[:, 0], pos[:, 1])
    legs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    tol = 0.02  # metres: coordinates are rounded to 1e-7 degrees in the files we compare with
    assert shapely.covers(scene.area.buffer(tol), legs).all()
    for obstacle in scene.obstacles:
        assert not shapely.intersects(obstacle.buffer(-tol), legs).any()
    return len(legs)


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory, paper_scene_path: Path) -> dict[float, tuple[Path, dict]]:
    """The paper scenario planned at 50, 25 and 20 m into .plan + .waypoints + .geojson, split
    into several sorties by a 300-item store (plan's default mission fits 650 items)."""
    runs = {}
    for size in (50.0, 25.0, 20.0):
        out = tmp_path_factory.mktemp(f"paper{size:g}")
        code = main(
            [
                str(paper_scene_path),
                "-o",
                str(out / "paper.plan"),
                "--cell-size",
                str(size),
                "--max-items",
                "300",
                "--format",
                "plan",
                "waypoints",
                "geojson",
                "--report",
                str(out / "report.json"),
            ]
        )
        assert code == 0
        runs[size] = (out, json.loads((out / "report.json").read_text()))
    return runs


def _files(report: dict, ext: str) -> list[Path]:
    """Each sortie's own file of a format (not the fence and rally files every sortie shares)."""
    shared = tuple(e for kinds in COMPANIONS.values() for e in kinds.values())
    return [
        Path(f)
        for s in report["mission"]["sorties"]
        for f in s["files"]
        if f.endswith(ext) and not f.endswith(shared)
    ]


def test_paper_plans_are_accepted_by_mavsdk_with_the_reported_counts(paper_runs) -> None:
    with offline_mission_raw("ardupilot") as mission_raw:
        for _size, (_out, report) in paper_runs.items():
            for sortie, path in zip(report["mission"]["sorties"], _files(report, ".plan")):
                data = import_plan(mission_raw, path)
                assert len(data.mission_items) == sortie["uploaded_items"] == sortie["items"] + 1
                assert len(data.mission_items) <= report["mission"]["limits"]["max_items"]
                assert len(data.geofence_items) == report["mission"]["fence"]["vertices"]
                text = path.read_text()
                assert "NaN" not in text  # MAVSDK refuses the token; QGC's NaN is null
                for it in json.loads(text)["mission"]["items"]:  # null: yaw p4 ArduPilot takes
                    nulls = [k for k, v in enumerate(it["params"]) if v is None]
                    assert nulls == ([3] if it["command"] in (16, 21, 22) else [])


def test_paper_waypoints_load_in_pymavlink(paper_runs) -> None:
    from pymavlink import mavwp

    for _size, (_out, report) in paper_runs.items():
        for sortie, path in zip(report["mission"]["sorties"], _files(report, ".waypoints")):
            assert mavwp.MAVWPLoader().load(str(path)) == sortie["items"] + 1  # home on line 0


def test_every_leg_stays_in_the_free_space(paper_runs, paper_scene_path: Path) -> None:
    scene = Scene(paper_scene_path)
    for _size, (_out, report) in paper_runs.items():
        for path in _files(report, ".plan"):
            # every sortie has legs (the last one of a split may be short)
            assert check_legs_free(scene, json.loads(path.read_text())) > 2


def _broadcast_runs(scene: Scene, plan: dict) -> tuple[list[np.ndarray], float]:
    """The path flown from each trigger-on waypoint to its trigger-off waypoint (corners as the
    autopilot flies them, see flown_corners: checked against the vehicle in
    test_beacon_switching), and the spacing."""
    items = plan["mission"]["items"]
    pos, runs, every = [], [], None
    for it in items:
        if it["command"] in POSITION_COMMANDS:
            pos.append(it["params"][4:6])
        elif it["command"] == TRIGG_DIST:
            assert it["frame"] == 2
            if it["params"][0] > 0:
                runs.append([len(pos) - 1])
                every = it["params"][0]
                assert it["params"][2] == 1  # fire once at once, at the start
            else:
                runs[-1].append(len(pos) - 1)
    pos = np.array(pos)
    corners = flown_corners(scene.local(pos[:, 0], pos[:, 1]), VehicleParams().acceptance_radius)
    return [np.vstack([*corners[on:off], corners[off, :1]]) for on, off in runs], every


def _locate(points: np.ndarray, path: np.ndarray) -> list[tuple[int, float]]:
    """(segment, parameter) of each point along the path, in order (the path may cross itself)."""
    out, seg, t_prev = [], 0, 0.0
    for p in points:
        while True:
            a, d = path[seg], path[seg + 1] - path[seg]
            t = float(np.clip((p - a) @ d / max(d @ d, 1e-12), 0.0, 1.0))
            if np.hypot(*(a + t * d - p)) < 0.01 and t >= t_prev - 1e-6:
                break
            seg, t_prev = seg + 1, 0.0
        out.append((seg, t))
        t_prev = t
    return out


def test_distance_beacons_are_where_the_report_says(tmp_path: Path, paper_scene_path: Path) -> None:
    """The autopilot fires at the start of each run, then whenever it is `every` metres (straight
    line) from the last trigger: check the report's positions against that rule on the flown path.
    Greedy: its backtracks make several runs per sortie (best's walk has none to switch off on)."""
    scene = Scene(paper_scene_path)
    code = main([str(paper_scene_path), "-o", str(tmp_path / "paper.plan"), "--cell-size", "25",
                 "--planner", "greedy", "--report", str(tmp_path / "report.json")])  # fmt: skip
    assert code == 0
    report = json.loads((tmp_path / "report.json").read_text())
    for sortie, path in zip(report["mission"]["sorties"], _files(report, ".plan")):
        runs, every = _broadcast_runs(scene, json.loads(path.read_text()))
        assert every == report["resolution_m"] and len(runs) > 1  # off between local trajectories
        beacons = np.array(sortie["beacon_positions"])
        b = scene.local(beacons[:, 0], beacons[:, 1])
        assert len(b) == sortie["beacons"] > 10
        starts = [0]
        for flown in runs[1:]:  # each run starts where its trigger-on waypoint is reached
            starts.append(
                next(
                    k for k in range(starts[-1] + 1, len(b)) if np.hypot(*(b[k] - flown[0])) < 0.01
                )
            )
        for flown, k0, k1 in zip(runs, starts, starts[1:] + [len(b)]):
            run = b[k0:k1]
            np.testing.assert_allclose(run[0], flown[0], atol=0.01)
            np.testing.assert_allclose(np.hypot(*np.diff(run, axis=0).T), every, atol=0.01)
            where = _locate(run, flown) + [(len(flown) - 1, 0.0)]  # on the path, in order
            for k in range(len(run)):
                # Between trigger k and the next (or the trigger-off point) the vehicle stays
                # within `every` of trigger k: no trigger is missing.
                between = flown[where[k][0] + 1 : where[k + 1][0] + 1]
                assert (np.hypot(*(between - run[k]).T) <= every + 0.01).all()


def assert_every_empty_cell_has_a_beacon(
    source: str, cell_size: float, sorties: list[dict], clearance: float = 0.0
) -> None:
    """Together the sorties put a virtual beacon in every empty cell of the decomposition."""
    from geo.scene import load_scene
    from planning.cells import EMPTY, decompose
    from planning.workspace import Workspace

    scene = load_scene(source)
    frame = scene.frame()
    grid = decompose(Workspace.from_scene(scene, frame, clearance), cell_size)
    lat, lon = np.concatenate([np.array(s["beacon_positions"]) for s in sorties]).T
    assert set(grid.ids_with(EMPTY)) <= set(
        grid.cell_of(np.column_stack(frame.to_local(lon, lat))).tolist()
    )


def test_every_empty_cell_gets_a_virtual_beacon(paper_runs) -> None:
    for size, (_out, report) in paper_runs.items():
        assert len(report["mission"]["sorties"]) > 1  # 300 items do not hold the paper's mission
        mission = report["mission"]
        assert_every_empty_cell_has_a_beacon(
            report["source"], size, mission["sorties"], mission["clearance"]["required_m"]
        )


def test_points_mode_beacons_follow_their_waypoints(tmp_path: Path, paper_scene_path: Path) -> None:
    out = tmp_path / "p.plan"
    code = main(
        [
            str(paper_scene_path),
            "-o",
            str(out),
            "--cell-size",
            "50",
            "--beacon",
            "points",
            "--beacon-command",
            "image",
            "--beacon-hold",
            "2",
            "--firmware",
            "px4",
            "--clearance",
            "0",
            "--max-items",
            "500",
            "--report",
            str(tmp_path / "r.json"),
        ]
    )
    assert code == 0
    report = json.loads((tmp_path / "r.json").read_text())
    assert len(report["mission"]["sorties"]) == 2  # about 800 items, 500 a sortie
    scene = Scene(paper_scene_path)
    captures = 0
    for sortie, path in zip(report["mission"]["sorties"], _files(report, ".plan")):
        plan = json.loads(path.read_text())
        items = plan["mission"]["items"]
        fired = [
            (a["params"][4], a["params"][5], a["params"][0])
            for a, b in zip(items, items[1:])
            if b["command"] == 2000
        ]
        assert len(fired) == sortie["beacons"] > 100
        np.testing.assert_allclose(np.array(fired)[:, :2], sortie["beacon_positions"], atol=1e-9)
        assert {f[2] for f in fired} == {2.0}  # the hold time on every beacon waypoint
        shots = [it for it in items if it["command"] == 2000]
        assert all(it["frame"] == 2 and it["params"][2] == 1 for it in shots)
        # the capture sequence number keeps growing across sorties
        assert [it["params"][3] for it in shots] == list(
            range(captures + 1, captures + len(shots) + 1)
        )
        captures += len(shots)
        assert len(items) <= 2000
        check_legs_free(scene, plan)


def test_geojson_output_has_paths_and_beacons(paper_runs) -> None:
    _out, report = paper_runs[50.0]
    (path,) = set(_files(report, ".geojson"))
    doc = json.loads(path.read_text())
    roles = [f["properties"].get("role") for f in doc["features"]]
    assert roles.count("path") == len(report["mission"]["sorties"])
    assert roles.count("beacon") == report["mission"]["beacon"]["count"]
    shapes = [shape(f["geometry"]) for f in doc["features"]]
    assert all(s.is_valid and not s.is_empty for s in shapes)


def test_px4_refuses_relay_naming_the_alternative(
    tmp_path: Path, paper_scene_path: Path, capsys
) -> None:
    args = [
        str(paper_scene_path),
        "-o",
        str(tmp_path / "x.plan"),
        "--firmware",
        "px4",
        "--beacon",
        "points",
    ]
    assert main(args + ["--beacon-command", "relay"]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        len(err.splitlines()) == 1
        and ("image" in err or "digicam" in err)
        and "relay" in err.lower()
    )
    assert main(args + ["--beacon-command", "script"]) == 2
    assert main(args + ["--beacon-command", "servo"]) == 2
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--altitude", "0"], "--altitude 0: must be > 0"),
        (["--altitude", "-5"], "--altitude -5: must be > 0"),
        (["--speed", "0"], "--speed 0: must be > 0"),
        (["--speed", "nan"], "--speed: invalid finite value"),
        (["--beacon", "points", "--beacon-command", "laser"], "invalid choice: 'laser'"),
        (["--beacon-every", "0"], "--beacon-every 0: must be > 0"),
        (["--max-items", "5"], "--max-items 5: a sortie needs at least 8 items"),
        (["--endurance", "0"], "--endurance 0: must be > 0"),
        (["--acceleration", "0"], "--acceleration 0: must be > 0"),
        (["--beacon-hold", "-1"], "--beacon-hold -1: must be >= 0"),
        (["--beacon", "points", "--beacon-command", "servo", "--servo", "0"], "--servo 0: "),
        (["--endurance", "1"], "no sortie can fly"),
        (["--cell-size", "0"], "--cell-size"),
        (["--cell-size", "600"], "larger than the area"),
        (["--end", "crash"], "invalid choice: 'crash'"),
    ],
)
def test_bad_options_exit_2_with_one_line_and_no_file(
    tmp_path, paper_scene_path, capsys, extra, message
) -> None:
    assert exit_code([str(paper_scene_path), "-o", str(tmp_path / "x.plan"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_every_field_the_library_names_maps_to_a_flag_of_plan() -> None:
    """The one table from library parameters to CLI flags names real fields and real flags."""
    import argparse
    import re

    from mission.cli import plan as plan_cli
    from mission.cli.common import PARAMETER_FLAGS

    parser = argparse.ArgumentParser()
    plan_cli.add_arguments(parser)
    flags = {s for action in parser._actions for s in action.option_strings}
    for parameter, said in PARAMETER_FLAGS.items():
        named = re.findall(r"(?<!\w)-{1,2}[a-z][\w-]*", said)
        assert named and set(named) <= flags, parameter
        if "." in parameter:
            group, name = parameter.split(".")
            assert hasattr(getattr(plan_cli.DEFAULTS, group), name), parameter


def test_bad_area_files_exit_2(tmp_path: Path, capsys) -> None:
    (tmp_path / "notjson.geojson").write_text("{oops")
    (tmp_path / "noarea.geojson").write_text(
        json.dumps({"type": "FeatureCollection", "features": []})
    )
    for name in ("notjson.geojson", "noarea.geojson", "missing.geojson"):
        assert main([str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert name in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["noarea.geojson", "notjson.geojson"]


def test_unwritable_output_exits_2(tmp_path: Path, paper_scene_path: Path, capsys) -> None:
    assert main([str(paper_scene_path), "-o", str(tmp_path / "no" / "such" / "x.plan")]) == 2
    assert "cannot write" in capsys.readouterr().err
    (tmp_path / "taken.plan").mkdir()  # a directory where the file should go
    assert (
        main(
            [
                str(paper_scene_path),
                "-o",
                str(tmp_path / "taken.plan"),
                "--cell-size",
                "50",
                "--max-items",
                "2000",
            ]
        )
        == 2
    )
    assert "it is a directory" in capsys.readouterr().err
    (tmp_path / "taken_3.plan").mkdir()  # the third sortie's name: nothing may be written at all
    assert (
        main(
            [
                str(paper_scene_path),
                "-o",
                str(tmp_path / "taken.plan"),
                "--cell-size",
                "50",
                "--clearance",
                "0",
                "--max-items",
                "100",
            ]
        )
        == 2
    )
    assert "taken_3.plan: cannot write: it is a directory" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.plan", "taken_3.plan"]


def test_existing_output_is_replaced(tmp_path: Path, paper_scene_path: Path) -> None:
    out = tmp_path / "m.plan"
    base = [str(paper_scene_path), "-o", str(out), "--cell-size", "50", "--max-items", "2000"]
    assert main(base + ["--altitude", "40"]) == 0
    assert json.loads(out.read_text())["mission"]["items"][0]["params"][6] == 40.0
    assert main(base + ["--altitude", "25"]) == 0
    assert json.loads(out.read_text())["mission"]["items"][0]["params"][6] == 25.0
    assert [p.name for p in tmp_path.iterdir()] == ["m.plan"]  # no temporary file left


def test_default_output_beside_the_input(tmp_path: Path, paper_scene_path: Path, capsys) -> None:
    area = tmp_path / "field.geojson"
    area.write_text(paper_scene_path.read_text())
    assert main([str(area), "--cell-size", "50", "--max-items", "2000", "--end", "land"]) == 0
    summary = capsys.readouterr().out
    assert "1 sortie(s)" in summary and "field.plan" in summary
    plan = json.loads((tmp_path / "field.plan").read_text())
    assert plan["mission"]["items"][-1]["command"] == 21  # land where the trajectory ends


def test_json_report_is_compare_report_plus_mission(
    tmp_path: Path, paper_scene_path: Path, capsys
) -> None:
    assert (
        main(
            [str(paper_scene_path), "-o", str(tmp_path / "m.plan"), "--cell-size", "50", "--json"]
            + ["--coverage", "cells"]  # compare tabulates the cells mode
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    for key in (
        "cell_size_m",
        "planner",
        "cells",
        "nodes",
        "global",
        "complete",
        "grid",
        "timing_s",
    ):
        assert key in report
    m = report["mission"]
    assert m["items"] == sum(s["items"] for s in m["sorties"])
    assert m["beacon"]["count"] == sum(len(s["beacon_positions"]) for s in m["sorties"])
    assert all(s["time_s"] > s["length_m"] / m["speed_m_s"] for s in m["sorties"])


def test_home_point_from_the_scene(tmp_path: Path, paper_scene_path: Path) -> None:
    """A home in a mixed cell near an obstacle: takeoff there, every leg still obstacle-free."""
    doc = json.loads(paper_scene_path.read_text())
    scene = Scene(paper_scene_path)
    obstacle = scene.obstacles[0]
    # a free point 3 m outside the first obstacle
    ring = shapely.get_exterior_ring(obstacle.buffer(3.0))
    x, y = shapely.get_coordinates(ring)[0]
    inverse = Transformer.from_crs(scene._fwd.target_crs, "EPSG:4326", always_xy=True)
    lon, lat = inverse.transform(x, y)
    doc["features"].append(
        {
            "type": "Feature",
            "properties": {"role": "home"},
            "geometry": {"type": "Point", "coordinates": [lon, lat]},
        }
    )
    area = tmp_path / "homed.geojson"
    area.write_text(json.dumps(doc))
    assert main([str(area), "--cell-size", "50", "--max-items", "2000", "--clearance", "0"]) == 0
    plan = json.loads((tmp_path / "homed.plan").read_text())
    home = plan["mission"]["plannedHomePosition"]
    assert home[:2] == pytest.approx([lat, lon], abs=1e-9)
    assert plan["mission"]["items"][0]["params"][4:6] == pytest.approx([lat, lon], abs=1e-9)
    check_legs_free(scene, plan)


def test_endurance_splits_the_paper_mission(tmp_path: Path, paper_scene_path: Path) -> None:
    out, rep = tmp_path / "e.plan", tmp_path / "r.json"
    assert (
        main(
            [
                str(paper_scene_path),
                "-o",
                str(out),
                "--cell-size",
                "50",
                "--max-items",
                "2000",
                "--endurance",
                "25",
                "--clearance",
                "0",
                "--report",
                str(rep),
            ]
        )
        == 0
    )
    report = json.loads(rep.read_text())
    sorties = report["mission"]["sorties"]
    assert len(sorties) >= 7 and all(s["time_s"] <= 25 * 60 for s in sorties)
    scene = Scene(paper_scene_path)
    for path in _files(report, ".plan"):
        check_legs_free(scene, json.loads(path.read_text()))
    assert_every_empty_cell_has_a_beacon(report["source"], 50.0, sorties)


def test_no_fence_keeps_empty_fence_and_rally_sections(
    tmp_path: Path, paper_scene_path: Path
) -> None:
    out = tmp_path / "nf.plan"
    assert (
        main(
            [
                str(paper_scene_path),
                "-o",
                str(out),
                "--cell-size",
                "50",
                "--no-fence",
                "--max-items",
                "2000",
            ]
        )
        == 0
    )
    plan = json.loads(out.read_text())
    assert plan["geoFence"] == {"version": 2, "circles": [], "polygons": []}
    assert plan["rallyPoints"] == {"version": 2, "points": []}
    with offline_mission_raw() as mission_raw:
        assert len(import_plan(mission_raw, out).geofence_items) == 0


@pytest.mark.parametrize("coverage", ["transects", "cells"])
def test_summary_says_how_far_from_the_bound(
    tmp_path: Path, paper_scene_path: Path, capsys, coverage: str
) -> None:
    """The summary's trajectory line puts the plan beside what no plan beats, with the report's
    own numbers: the sweep limit for transects, the certified lower bound for the global walk."""
    out, report = tmp_path / "m.plan", tmp_path / "m.json"
    argv = [str(paper_scene_path), "-o", str(out), "--cell-size", "50", "--coverage", coverage]
    assert main([*argv, "--report", str(report)]) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if s.startswith("trajectory:"))
    data = json.loads(report.read_text())
    if coverage == "transects":
        t = data["transects"]
        ratio = data["complete"]["length_m"] / t["sweep_limit_m"]  # the trajectory's own length
        assert t["length_over_sweep_limit"] == pytest.approx(ratio, rel=1e-9)
        assert f"({ratio:.3f} x the sweep limit area / r)" in line
    else:
        g = data["global"]
        assert g["length_m"] >= g["certified_lower_bound_m"] >= g["lower_bound_m"]
        gap = 100.0 * (g["length_m"] / g["certified_lower_bound_m"] - 1.0)
        assert g["gap_to_bound_pct"] == pytest.approx(gap, rel=1e-9)
        assert f"{gap:.1f} % above its certified lower bound" in line


def test_a_sortie_longer_than_a_battery_is_noted(
    tmp_path: Path, paper_scene_path: Path, capsys
) -> None:
    """The transects default fits the paper scene into one sortie of hours: plan says so and
    names --endurance; with it, every sortie fits and nothing is said."""
    out = tmp_path / "m.plan"
    assert main([str(paper_scene_path), "-o", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    longest = max(s["time_s"] for s in json.loads(captured.out)["mission"]["sorties"])
    assert longest > 30 * 60 and "--endurance" in captured.err
    assert main([str(paper_scene_path), "-o", str(out), "--json", "--endurance", "25"]) == 0
    captured = capsys.readouterr()
    sorties = json.loads(captured.out)["mission"]["sorties"]
    assert len(sorties) > 1 and max(s["time_s"] for s in sorties) <= 25 * 60
    assert "--endurance" not in captured.err

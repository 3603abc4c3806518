"""mission.plan.plan_mission as a library: the README's example run as written, the defaults it
owns, errors that name the field, and the CLI as a thin layer over it."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from geo.errors import InputError
from geo.scene import load_scene
from mission.cli import main
from mission.firmware import FIRMWARES
from mission.formats.mavsdk_import import import_plan, offline_mission_raw
from mission.plan import (
    BeaconSettings,
    FlightSettings,
    Limits,
    MissionOptions,
    PlanOptions,
    plan_mission,
)
from planning.transits import default_home
from planning.workspace import Workspace
from tests.paths import EXAMPLE, ROOT

FAST = replace(MissionOptions().planning, cell_size=50.0, resolution=25.0)  # plan's defaults


def readme_example() -> str:
    """The first python block under the README's "## As a library", after the Commands table."""
    text = (ROOT / "README.md").read_text()
    assert text.index("## Commands") < text.index("## As a library")
    section = text.split("## As a library", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)[:1]
    return code


def test_readme_example_writes_a_plan_mavsdk_accepts(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "examples").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "examples" / EXAMPLE.name)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(readme_example(), "README.md", "exec"), namespace)
    plan = namespace["plan"]
    written = sorted(tmp_path.glob("*.plan"))
    assert len(written) == len(plan.sorties) >= 1
    firmware = plan.report.mission.firmware
    home_item = FIRMWARES[firmware].uploaded_count(0)  # MAVSDK inserts home as item 0 on ArduPilot
    with offline_mission_raw(firmware) as mission_raw:
        for path, sortie, figures in zip(written, plan.sorties, plan.report.mission.sorties):
            data = import_plan(mission_raw, path)
            assert len(data.mission_items) == len(sortie.mission.items) + home_item
            assert len(data.mission_items) == figures.uploaded_items


def test_the_library_applies_the_cli_defaults() -> None:
    planning = PlanOptions(cell_size=50.0)
    ardupilot = plan_mission(EXAMPLE, MissionOptions(planning=planning))
    m = ardupilot.report.mission
    assert m.beacon.every_m == planning.resolution  # distance mode: one trigger per r metres
    assert m.limits.max_items == 650 and m.limits.endurance_min is None
    assert len(ardupilot.sorties) > 1 and all(f.uploaded_items <= 650 for f in m.sorties)
    # home: planning.transits.default_home, the area's boundary point nearest its centroid
    # (moved into C_free), since the scene has no home point; the walk starts at its cell
    scene = load_scene(EXAMPLE)
    ws = Workspace.from_scene(scene, ardupilot.frame, MissionOptions().clearance)
    centre = default_home(ws)
    home = ardupilot.frame.to_local(np.array([m.home[1]]), np.array([m.home[0]]))
    np.testing.assert_allclose(np.ravel(home), centre, atol=1e-6)
    assert ardupilot.missions[0].items[0].params[4:6] == pytest.approx(m.home, abs=1e-12)
    px4 = plan_mission(scene, MissionOptions(planning=planning, firmware="px4"))
    assert px4.report.mission.limits.max_items == 2000 and len(px4.sorties) == 1
    assert px4.report.mission.items > 650


def test_options_are_checked_before_the_scene_is_read(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-area.geojson"
    for options, message in [
        (
            MissionOptions(limits=Limits(max_items=5)),
            "limits.max_items 5: a sortie needs at least 8",
        ),
        (MissionOptions(flight=FlightSettings(altitude=-1)), "flight.altitude -1: must be > 0"),
        (MissionOptions(beacon=BeaconSettings(every=0.0)), "beacon.every 0: must be > 0"),
        (MissionOptions(firmware="inav"), "firmware 'inav': expected one of ardupilot, px4"),
    ]:
        with pytest.raises(InputError, match=f"^{re.escape(message)}"):
            plan_mission(missing, options)
    with pytest.raises(InputError, match="no-such-area.geojson"):
        plan_mission(missing)


def test_the_cli_names_flags_where_the_library_names_fields(tmp_path: Path, capsys) -> None:
    options = MissionOptions(planning=FAST, limits=Limits(max_items=650, endurance_min=0.5))
    with pytest.raises(InputError, match="^limits.max_items 650 / limits.endurance_min 0.5: "):
        plan_mission(EXAMPLE, options)
    assert (
        main(
            [
                str(EXAMPLE),
                "-o",
                str(tmp_path / "x.plan"),
                "--resolution",
                "25",
                "--cell-size",
                "50",
                "--endurance",
                "0.5",
            ]
        )
        == 2
    )
    assert capsys.readouterr().err.startswith(
        "mission-gen plan: error: --max-items 650 / --endurance 0.5: no sortie can fly"
    )
    assert list(tmp_path.iterdir()) == []  # no partial output


def test_the_cli_prints_the_library_report(tmp_path: Path, capsys) -> None:
    """`plan --json` is plan_mission + write: the same report, the same files."""
    base = tmp_path / "lib" / "m"
    base.parent.mkdir()
    # cells + greedy: deterministic (fast-tsp's search, in best and in the transects' lane
    # order, is time-budgeted, so its tour may vary from run to run)
    planning = replace(FAST, planner="greedy", coverage="cells")
    options = MissionOptions(planning=planning, flight=FlightSettings(altitude=42.0), fence=False)
    library = plan_mission(EXAMPLE, options).write(base, ("plan", "waypoints")).to_json()
    out = tmp_path / "cli" / "m.plan"
    out.parent.mkdir()
    assert (
        main(
            [
                str(EXAMPLE),
                "-o",
                str(out),
                "--cell-size",
                "50",
                "--resolution",
                "25",
                "--altitude",
                "42",
                "--no-fence",
                "--planner",
                "greedy",
                "--coverage",
                "cells",
                "--format",
                "plan",
                "waypoints",
                "--json",
            ]
        )
        == 0
    )
    cli = json.loads(capsys.readouterr().out)
    for report in (library, cli):
        report.pop("timing_s")
        report["mission"].pop("timing_s")
        for sortie in report["mission"]["sorties"]:
            sortie["files"] = [Path(f).name for f in sortie["files"]]
    assert json.loads(json.dumps(library)) == cli
    assert cli["mission"]["altitude_m"] == 42.0 and cli["mission"]["fence"]["polygons"] == 0
    for name in {f for s in cli["mission"]["sorties"] for f in s["files"]}:
        assert (base.parent / name).read_bytes() == (out.parent / name).read_bytes()

"""`plan --map`, `--dry-run` and the GeoJSON picture, on the paper scenario at 50 m cells."""

import json
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import shape

from mission.cli import main
from mission.plan import MissionOptions, PlanOptions, plan_mission
from mission.render.picture import picture
from tests.geojson_util import write_scene
from tests.paths import ROOT

# the cells mode's picture (global trajectory, backtracks): DFS has backtracks at 50 m (best may
# have none), so the double lines are drawn; the paper's skipped mixed cells leave nodes
# unlocalized, so both node colours are drawn
FAST = ["--cell-size", "50", "--planner", "dfs", "--coverage", "cells", "--mixed", "skip"]


@pytest.fixture(scope="module")
def paper_plan(paper_scene_path):
    """The plan FAST asks `plan` for: its defaults but FAST's options."""
    planning = replace(
        MissionOptions().planning, cell_size=50.0, planner="dfs", coverage="cells", mixed="skip"
    )
    return plan_mission(paper_scene_path, MissionOptions(planning=planning))


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main([*args])
    out, err = capsys.readouterr()
    return code, out, err


def test_png_opens_and_is_not_blank(tmp_path, paper_scene_path, paper_plan, capsys):
    from matplotlib.image import imread

    png = tmp_path / "map.png"
    code, out, _ = _run(
        capsys, str(paper_scene_path), *FAST, "-o", str(tmp_path / "p.plan"), "--dry-run",
        "--map", str(png),
    )  # fmt: skip
    assert code == 0 and "sortie 1:" in out
    loc = paper_plan.report.localization  # the same plan through the library
    assert f"localization: {loc.localized} of {loc.useful} useful nodes localized" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.png"]  # dry run: no .plan
    assert png.stat().st_size > 50_000
    pixels = imread(png)
    height, width = pixels.shape[:2]
    assert width > 800 and height > 600
    colours = np.unique(pixels.reshape(-1, pixels.shape[2]), axis=0)
    assert len(colours) > 50 and pixels[..., :3].std() > 0.1


def test_svg_parses_and_draws_every_cell(tmp_path, paper_scene_path, paper_plan, capsys):
    svg = tmp_path / "map.svg"
    code, _, _ = _run(capsys, str(paper_scene_path), *FAST, "--dry-run", "--map", str(svg))
    assert code == 0
    root = ET.parse(svg).getroot()
    assert root.tag.endswith("svg")
    paths = root.iter("{http://www.w3.org/2000/svg}path")
    c = paper_plan.report.planning.cells
    cells = c.empty + c.mixed + c.full
    assert sum(1 for _ in paths) > cells  # one path per cell, and the rest on top


def test_pdf_is_written(tmp_path, paper_scene_path, capsys):
    pdf = tmp_path / "map.pdf"
    assert _run(capsys, str(paper_scene_path), *FAST, "--dry-run", "--map", str(pdf))[0] == 0
    assert pdf.read_bytes().startswith(b"%PDF")


@pytest.mark.parametrize("name", ["map.jpg", "map"])
def test_unknown_picture_format_is_refused_before_planning(
    tmp_path, paper_scene_path, capsys, name
):
    code, out, err = _run(
        capsys, str(paper_scene_path), *FAST, "-o", str(tmp_path / "p.plan"),
        "--map", str(tmp_path / name),
    )  # fmt: skip
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "--map" in err and ".png" in err
    assert name in err
    assert list(tmp_path.iterdir()) == []


def test_dry_run_writes_only_the_report_and_prints_json(tmp_path, paper_scene_path, capsys):
    report = tmp_path / "r.json"
    code, out, _ = _run(
        capsys, str(paper_scene_path), *FAST, "-o", str(tmp_path / "p.plan"),
        "--format", "plan", "geojson", "--dry-run", "--json", "--report", str(report),
    )  # fmt: skip
    assert code == 0
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
    printed = json.loads(out)
    assert printed["mission"]["sorties"] and printed == json.loads(report.read_text())
    assert all(s["files"] == [] for s in printed["mission"]["sorties"])


def test_backtracks_are_the_moves_into_visited_cells(paper_plan):
    pic = picture(paper_plan)
    counted = paper_plan.report.planning.data["global"]["backtracks"]
    assert counted > 0 and int(pic.backtracks.sum()) == counted
    walk = paper_plan.result.walk
    revisits = [k for k in range(1, len(walk)) if walk[k] in set(walk[:k].tolist())]
    assert np.flatnonzero(pic.backtracks).tolist() == [k - 1 for k in revisits]
    assert not pic.joins.any()  # one component at 50 m: every move is an edge of G


def test_nodes_coloured_as_the_report_counts(paper_plan):
    pic = picture(paper_plan)
    loc = paper_plan.report.localization
    assert len(pic.useful) == loc.useful and int(pic.localized.sum()) == loc.localized
    assert len(pic.useless) + len(pic.useful) == loc.nodes
    assert 0 < loc.localized < loc.useful  # both colours are drawn


def test_geojson_holds_the_whole_picture(tmp_path, paper_scene_path, capsys):
    report = tmp_path / "r.json"
    code, _, _ = _run(
        capsys, str(paper_scene_path), *FAST, "-o", str(tmp_path / "p.plan"),
        "--format", "geojson", "--report", str(report),
    )  # fmt: skip
    assert code == 0
    doc = json.loads((tmp_path / "p.mission.geojson").read_text())
    rep = json.loads(report.read_text())
    kinds = Counter(f["properties"]["kind"] for f in doc["features"])
    expected = {"area", "obstacle", "clearance", "fence", "cell", "graph", "global", "backtrack",
                "first", "last", "complete", "path", "beacon", "home", "node"}  # fmt: skip
    assert set(kinds) == expected
    states = Counter(
        f["properties"]["state"] for f in doc["features"] if f["properties"]["kind"] == "cell"
    )
    assert states == {k: v for k, v in rep["cells"].items() if v}
    assert kinds["path"] == len(rep["mission"]["sorties"])
    assert kinds["beacon"] == rep["mission"]["beacon"]["count"]
    nodes = [f["properties"] for f in doc["features"] if f["properties"]["kind"] == "node"]
    assert len(nodes) == rep["localization"]["nodes"]
    assert sum(n["localized"] for n in nodes) == rep["localization"]["localized"]
    shapes = {f["properties"]["kind"]: shape(f["geometry"]) for f in doc["features"]}
    assert all(s.is_valid and not s.is_empty for s in shapes.values())
    # WGS84: the area lies where the input says, the complete trajectory inside it
    source = json.loads(Path(paper_scene_path).read_text())
    area_in = next(
        shape(f["geometry"]) for f in source["features"] if f["properties"].get("role") == "area"
    )
    assert shapely.equals_exact(shapes["area"].normalize(), area_in.normalize(), 1e-7)
    assert shapes["area"].buffer(1e-7).covers(shapes["complete"])


def test_readme_shows_the_paper_figure():
    from matplotlib.image import imread

    readme = (ROOT / "README.md").read_text()
    figure = "docs/paper_fig2_25m.png"
    assert f"]({figure})" in readme
    png = ROOT / figure
    assert 50_000 < png.stat().st_size < 300_000
    pixels = imread(png)
    assert pixels.shape[1] > 800 and pixels[..., :3].std() > 0.1


def test_a_bare_square_of_one_cell(tmp_path, capsys):
    """No obstacle, no node, no clearance, one empty cell: every layer that is empty is left out
    of the GeoJSON, and the picture still draws."""
    area = write_scene(tmp_path / "square.geojson", shapely.box(0, 0, 30, 30))
    code, _, err = _run(
        capsys, str(area), "--cell-size", "30", "--clearance", "0", "-o", str(tmp_path / "s.plan"),
        "--format", "geojson", "--map", str(tmp_path / "s.png"),
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads((tmp_path / "s.mission.geojson").read_text())
    kinds = Counter(f["properties"]["kind"] for f in doc["features"])
    assert kinds["cell"] == 1 and kinds["global"] == 1
    assert not {"obstacle", "clearance", "graph", "backtrack", "node"} & set(kinds)
    assert all(shape(f["geometry"]).is_valid for f in doc["features"])
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_a_fence_per_sortie_is_drawn_and_written_with_its_sorties(tmp_path, capsys):
    from tests.test_fence import AREA, scattered_triangles

    scene = write_scene(tmp_path / "triangles.geojson", AREA, scattered_triangles())
    code, _, err = _run(
        capsys, str(scene), "--cell-size", "25", "--resolution", "25", "-o",
        str(tmp_path / "m.plan"), "--format", "geojson", "--map", str(tmp_path / "m.png"),
        "--report", str(tmp_path / "r.json"),
    )  # fmt: skip
    assert code == 0, err
    sorties = len(json.loads((tmp_path / "r.json").read_text())["mission"]["sorties"])
    doc = json.loads((tmp_path / "m.mission.geojson").read_text())
    fences = [f["properties"] for f in doc["features"] if f["properties"]["kind"] == "fence"]
    inclusions = [f["sorties"] for f in fences if f["inclusion"]]
    assert sorties >= 2 and len(inclusions) >= 2  # the area's fence does not fit one sortie
    assert sorted(k for ks in inclusions for k in ks) == list(range(1, sorties + 1))
    assert (tmp_path / "m.png").stat().st_size > 50_000


def test_a_turned_grid_is_drawn_north_up():
    """With --grid-angle the plan's frame is turned; the picture is turned back to east/north,
    so the area lies where an unturned frame puts it (and the grid cells are drawn askew)."""
    from geo.frame import LocalFrame
    from geo.scene import load_scene
    from mission.render.picture import east_north
    from tests.paths import TURNED

    planning = PlanOptions(cell_size=50.0, planner="dfs", backtrack="shortest")
    plan = plan_mission(TURNED, MissionOptions(planning=planning, grid_angle=20.0))
    assert plan.frame.rotation == 20.0
    pic = east_north(picture(plan), plan.frame)
    level = LocalFrame(lat0=plan.frame.lat0, lon0=plan.frame.lon0)
    area = level.geometry_to_local(load_scene(TURNED).area)
    assert shapely.symmetric_difference(pic.area, area).area < 1e-6 * area.area
    south_edge = pic.cells["empty"][0, 1] - pic.cells["empty"][0, 0]  # south-west -> south-east
    assert np.degrees(np.arctan2(south_edge[1], south_edge[0])) == pytest.approx(20.0)

"""Issue 8's must-show checks on real maps: the Mumbai OpenStreetMap quarter plans at 10 and 5 m
cells with a 3 m clearance, and what is written keeps it.

Every check reads the written .plan files back and projects them, and the buildings, with this
module's own pyproj frame, so none of it trusts the planner's geometry.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pyproj
import pytest
import shapely
from shapely.geometry import shape

from geo.scene import load_scene
from mission.cli import main
from mission.formats import read_mission
from mission.logs.replay import audit
from mission.logs.tlog import read_tlog
from tests.geojson_util import feature, write_scene
from tests.paths import EXAMPLE, MUMBAI

CLEARANCE = 3.0
MARGIN = 30.0  # --area-from-bounds
# ArduPilot's fence storage (AC_PolyFence_loader::fence_storage_space_required): 4 header bytes,
# an end marker, a type and a count byte a polygon, 8 bytes a vertex, in 560 bytes.
FENCE_BYTES = 560
TAKEOFF, WAYPOINT, RTL = 22, 16, 20
FENCE_MARGIN = 2.0  # ArduPilot's FENCE_MARGIN default: what the fence keeps from the path


class Frame:
    """An azimuthal equidistant frame on the buildings' lon/lat bounding box centre."""

    def __init__(self, lon0: float, lat0: float) -> None:
        aeqd = pyproj.CRS.from_proj4(
            f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m"
        )
        self.fwd = pyproj.Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)

    def xy(self, lon_lat: np.ndarray) -> np.ndarray:
        return np.column_stack(self.fwd.transform(lon_lat[:, 0], lon_lat[:, 1]))

    def polygon(self, ring_lat_lon: list) -> shapely.Polygon:
        return shapely.Polygon(self.xy(np.asarray(ring_lat_lon, dtype=float)[:, ::-1]))


@pytest.fixture(scope="module")
def city() -> tuple[Frame, np.ndarray, shapely.Polygon]:
    """The buildings and the area (their bounding box grown by 30 m) in the test's own frame."""
    doc = json.loads(MUMBAI.read_text())
    lonlat = [shape(f["geometry"]) for f in doc["features"]]
    x0, y0, x1, y1 = shapely.union_all([g.envelope for g in lonlat]).bounds
    frame = Frame((x0 + x1) / 2, (y0 + y1) / 2)
    buildings = np.array([shapely.transform(g, frame.xy) for g in lonlat], dtype=object)
    bx0, by0, bx1, by1 = shapely.union_all(buildings).bounds
    area = shapely.box(bx0 - MARGIN, by0 - MARGIN, bx1 + MARGIN, by1 + MARGIN)
    return frame, buildings, area


def plan_json(*argv: str) -> dict:
    """`mission-gen plan ... --json` (exit 0), its report."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["plan", *argv, "--json"]) == 0
    return json.loads(out.getvalue())


_PLANNED: dict[str, tuple[Path, dict]] = {}


def plan_mumbai(cell: str, tmp_path_factory) -> tuple[Path, dict]:
    """The Mumbai quarter planned at `cell` m cells, --clearance 3, once per module."""
    if cell not in _PLANNED:
        out = tmp_path_factory.mktemp(f"mumbai{cell}") / "mumbai.plan"
        _PLANNED[cell] = (
            out,
            plan_json(
                str(MUMBAI),
                "--area-from-bounds",
                f"{MARGIN:g}",
                "--cell-size",
                cell,
                "--clearance",
                f"{CLEARANCE:g}",
                "-o",
                str(out),
            ),
        )
    return _PLANNED[cell]


@pytest.fixture(scope="module", params=["10", "5"])
def mumbai(request, tmp_path_factory) -> tuple[Path, dict]:
    return plan_mumbai(request.param, tmp_path_factory)


def sortie_file(path: Path, frame: Frame) -> tuple[np.ndarray, shapely.Polygon | None, list, int]:
    """A written sortie: the flown polyline (home, every positioned item, home again after RTL),
    its inclusion and exclusion polygons, and the fence's bytes in ArduPilot's storage."""
    doc = json.loads(path.read_text())
    home = doc["mission"]["plannedHomePosition"][1::-1]
    items = doc["mission"]["items"]
    flown = [
        it["params"][5:3:-1]
        for it in items
        if it["command"] in (TAKEOFF, WAYPOINT) and it["params"][4] != 0
    ]
    lon_lat = np.array([home, *flown, *([home] if items[-1]["command"] == RTL else [])])
    polygons = doc["geoFence"]["polygons"]
    inclusion = [frame.polygon(p["polygon"]) for p in polygons if p["inclusion"]]
    exclusion = [frame.polygon(p["polygon"]) for p in polygons if not p["inclusion"]]
    storage = 4 + 1 + sum(2 + 8 * len(p["polygon"]) for p in polygons)
    assert len(inclusion) <= 1
    return frame.xy(lon_lat), (inclusion or [None])[0], exclusion, storage


def _legs(path: np.ndarray) -> np.ndarray:
    return shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))


def test_mumbai_keeps_the_clearance_and_each_sortie_fence_fits(mumbai, city) -> None:
    """Every leg of every written sortie at least 3 m from every building and 3 m inside the area;
    every sortie's fence in ArduPilot's storage, its path (home to home) FENCE_MARGIN inside the
    inclusion polygon and as far from every exclusion polygon (to a centimetre), each building
    that reaches into the inclusion polygon covered by an exclusion polygon."""
    _, report = mumbai
    frame, buildings, area = city
    union = shapely.union_all(buildings)
    files = [Path(s["files"][0]) for s in report["mission"]["sorties"]]
    assert len(files) > 1
    for f in files:
        path, inclusion, exclusion, storage = sortie_file(f, frame)
        legs = _legs(path)
        assert float(shapely.distance(legs, union).min()) >= CLEARANCE - 1e-3, f
        assert area.covers(legs).all(), f
        assert float(shapely.distance(legs, area.exterior).min()) >= CLEARANCE - 1e-3, f
        assert storage <= FENCE_BYTES, f
        line = shapely.LineString(path)
        assert inclusion is not None and inclusion.covers(line.buffer(FENCE_MARGIN - 0.01)), f
        assert all(e.distance(line) >= FENCE_MARGIN - 0.01 for e in exclusion), f
        for b in buildings[shapely.intersects(buildings, inclusion)]:
            assert any(e.covers(b) for e in exclusion), f


def test_mumbai_pockets_are_listed_where_c_free_cannot_reach(mumbai, city) -> None:
    """Each listed pocket lies in the area, in another part of C_free (the area less 3 m, the
    buildings grown by 3 m) than home, and no written leg comes near it."""
    _, report = mumbai
    frame, buildings, area = city
    free = shapely.difference(
        area.buffer(-CLEARANCE), shapely.union_all(buildings).buffer(CLEARANCE)
    )
    files = [Path(s["files"][0]) for s in report["mission"]["sorties"]]
    flown = [sortie_file(f, frame)[0] for f in files]
    home = shapely.Point(flown[0][0])
    reached = [part for part in shapely.get_parts(free) if part.distance(home) < 1.0]
    assert len(reached) == 1
    legs = np.concatenate([_legs(p) for p in flown])
    for pocket in report["components"]["pockets"]:
        at = shapely.Point(frame.xy(np.array([pocket["lat_lon"][::-1]]))[0])
        assert pocket["reason"] == "unreachable" and area.contains(at)
        assert not reached[0].covers(at)
        assert float(shapely.distance(legs, at).min()) > 1.0
    cells = report["cell_size_m"]
    assert report["components"]["pockets"] or cells == 10.0  # at 5 m, a walled-in yard is left out


def _fly_and_audit(plan_file: Path, scene, tmp_path: Path) -> dict:
    """The kinematic vehicle flies the sortie in calm air (`simulate`); replay's audit at zero
    tolerance of the log against the scene and the sortie."""
    tlog = tmp_path / plan_file.with_suffix(".tlog").name
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["simulate", str(plan_file), "--tlog", str(tlog)]) == 0
    return audit(read_tlog(tlog), scene, read_mission(plan_file), 0.0, CLEARANCE)


def _assert_clean(r: dict) -> None:
    assert r["area"]["inside_obstacles"]["episodes"] == 0 and r["violations"] == []
    assert r["area"]["min_obstacle_distance_m"] >= CLEARANCE - 0.5  # corner cutting included


def test_flown_mumbai_sorties_replay_without_touching_a_building(
    tmp_path_factory, tmp_path
) -> None:
    """Three sorties of the 10 m plan (all of them take minutes): the first, the one whose fence
    has the most exclusion polygons, the last."""
    _, report = plan_mumbai("10", tmp_path_factory)
    sorties = report["mission"]["sorties"]
    most = max(range(len(sorties)), key=lambda k: sorties[k]["fence"]["polygons"])
    scene = load_scene(MUMBAI, area_from_bounds=MARGIN)
    for k in sorted({0, most, len(sorties) - 1}):
        _assert_clean(_fly_and_audit(Path(sorties[k]["files"][0]), scene, tmp_path))


def test_flown_paper_mission_replays_without_touching_an_obstacle(tmp_path: Path) -> None:
    out = tmp_path / "paper.plan"
    report = plan_json(
        str(EXAMPLE), "--cell-size", "25", "--clearance", f"{CLEARANCE:g}", "-o", str(out)
    )
    scene = load_scene(EXAMPLE)
    for sortie in report["mission"]["sorties"]:
        _assert_clean(_fly_and_audit(Path(sortie["files"][0]), scene, tmp_path))


def test_a_home_kilometres_away_is_refused_in_one_line(tmp_path: Path, capsys) -> None:
    """A home 5 km from the field: almost surely a wrong file."""
    path = write_scene(
        tmp_path / "field.geojson",
        shapely.box(-150, -100, 150, 100),
        [shapely.box(-45, -100, -35, 55)],
    )
    doc = json.loads(path.read_text())
    lon, lat = pyproj.Geod(ellps="WGS84").fwd(120.12, 36.0, 90.0, 5000.0)[:2]
    doc["features"].append(feature({"type": "Point", "coordinates": [lon, lat]}, role="home"))
    path.write_text(json.dumps(doc))
    out = tmp_path / "field.plan"
    assert main(["plan", str(path), "--cell-size", "25", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "field.geojson" in err and "the home point" in err
    assert not out.exists()

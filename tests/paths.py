"""Every data file the tests read: all of them inside the repository, one copy each."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
EXAMPLE = EXAMPLES / "paper_fig2.geojson"
TURNED = EXAMPLES / "paper_fig2_turned20.geojson"  # EXAMPLE turned 20 degrees (test_grid_angle)
MUMBAI = EXAMPLES / "mumbai_buildings.geojson"  # 147 real OpenStreetMap building footprints
DATA = ROOT / "tests" / "data"
ARDUPILOT_TLOG = DATA / "arducopter_flight.tlog"  # a real ArduPilot flight (see data/README.md)
MISSION_PLANNER_FILE = DATA / "mission_planner_mission.waypoints"  # written by Mission Planner
GEOJSONIO = DATA / "geojsonio_export.geojson"  # synthetic, shaped like a geojson.io export
OVERTURE = DATA / "overture_buildings.geojson"  # synthetic, shaped like an Overture export
BAD_INPUTS = DATA / "bad"  # small broken inputs of every kind (see bad/README.md)
EXAMPLE_README = EXAMPLES / "README.md"  # the scenario's independent reference cell counts

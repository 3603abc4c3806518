"""Mission file formats: .plan, .waypoints, GeoJSON.

`read_mission(path)` is what `simulate` and `upload` call: it reads any .plan or QGC WPL 110 file
that QGroundControl, MAVProxy, Mission Planner or mission-gen writes, and returns a Mission with
home separate from the items.
"""

from __future__ import annotations

from pathlib import Path

from geo.errors import InputError, read_text
from mission.model import Mission


def read_mission(path: str | Path) -> Mission:
    """Read a .plan (JSON) or .waypoints (QGC WPL 110) file, whichever its content is."""
    from mission.formats.plan import parse_plan
    from mission.formats.waypoints import parse_waypoints

    path = Path(path)
    text = read_text(
        path, "a mission file", encoding="utf-8-sig"
    )  # Mission Planner may write a BOM
    head = text.lstrip()
    if head.startswith("{"):
        return parse_plan(text, str(path))
    if head.startswith("QGC WPL"):
        return parse_waypoints(text, str(path))
    raise InputError(f"{path}: not a mission file (neither a QGroundControl .plan nor QGC WPL 110)")

"""Mission file formats: .plan, .waypoints, GeoJSON.

`read_mission(path)` is what `simulate` and `upload` call: it reads any .plan or QGC WPL 110 file
that QGroundControl, MAVProxy, Mission Planner or mission-gen writes, and returns a Mission with
home separate from the items.
"""

from __future__ import annotations

from pathlib import Path

from geo.errors import InputError
from mission.model import Mission


def read_mission(path: str | Path) -> Mission:
    """Read a .plan (JSON) or .waypoints (QGC WPL 110) file, whichever its content is."""
    from mission.formats.plan import parse_plan
    from mission.formats.waypoints import parse_waypoints

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a mission file: not UTF-8 text") from None
    head = text.lstrip()
    if head.startswith("{"):
        return parse_plan(text, str(path))
    if head.startswith("QGC WPL"):
        return parse_waypoints(text, str(path))
    raise InputError(f"{path}: not a mission file (neither a QGroundControl .plan nor QGC WPL 110)")

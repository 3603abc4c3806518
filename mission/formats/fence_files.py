"""The geofence and rally points as Mission Planner keeps them: in files of their own beside the
.waypoints, which carries neither.

Fence: BASE.fence.waypoints, QGC WPL 110 lines of fence items, the list Mission Planner holds
and draws in its Fence mode (ExtLibs/ArduPilot/WPOverlay.cs: FENCE_POLYGON_VERTEX_INCLUSION /
EXCLUSION, param1 the polygon's vertex count; FENCE_RETURN_POINT) and MAVProxy's `fence load`
uploads (pymavlink mavwp.MissionItemProtocol_Fence). Line 0 is the fence return point at home:
Mission Planner's reader takes line 0 as the home slot (ExtLibs/Utilities/WaypointFile.cs adds a
blank one when the first line is not seq 0), and MAVProxy uploads it as the fence item it is.
Mission Planner's older `.fen` (GCSViews/FlightPlanner.cs) holds one inclusion polygon only,
so it could not carry the obstacles' exclusion polygons.

Rally: BASE.ral, Mission Planner's rally file (GCSViews/FlightPlanner.cs, "Rally (*.ral)"): a
comment line, then `RALLY lat lon alt break_alt land_dir flags` a point, the altitude above home.
Mission Planner splits on tabs and spaces; pymavlink's MissionItemProtocol_Rally (MAVProxy's
`rally load`) knows the format only by `RALLY ` with a space, so a space follows RALLY and tabs
the rest, as pymavlink's own MAVRallyLoader.save writes it.
"""

from __future__ import annotations

import mission.commands as cmd
from mission.commands import FRAME_GLOBAL
from mission.formats.waypoints import HEADER, item_line
from mission.model import Mission

GROUND_STATION = "mission-gen"


def dumps_fence(mission: Mission) -> str | None:
    """The fence file of a mission; None when it has no fence (nothing to write)."""
    if not mission.fence:
        return None
    lat, lon, _alt = mission.home
    lines = [
        HEADER,
        item_line(
            0,
            0,
            FRAME_GLOBAL,
            cmd.NAV_FENCE_RETURN_POINT,
            (0, 0, 0, 0, lat, lon, 0),
            False,
        ),
    ]
    for polygon in mission.fence:
        command = _VERTEX[polygon.inclusion]
        n = len(polygon.vertices)
        for v_lat, v_lon in polygon.vertices:
            params = (n, 0, 0, 0, v_lat, v_lon, 0)
            lines.append(item_line(len(lines) - 1, 0, FRAME_GLOBAL, command, params, False))
    return "\n".join(lines) + "\n"


_VERTEX = {
    True: cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    False: cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
}


def dumps_rally(mission: Mission) -> str | None:
    """The rally file of a mission; None when it has no rally point (Mission Planner's own
    save refuses an empty one, and pymavlink cannot tell an empty file's format)."""
    if not mission.rally:
        return None
    lines = [f"# saved by {GROUND_STATION}"]
    lines += [f"RALLY {lat:.8f}\t{lon:.8f}\t{alt:.2f}\t0\t0\t0" for lat, lon, alt in mission.rally]
    return "\n".join(lines) + "\n"

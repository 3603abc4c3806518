"""QGC WPL 110 (.waypoints): the text format of QGroundControl, MAVProxy and Mission Planner.

Written with tabs, LF endings and 8 decimals (about 1 mm), home on line 0 as every ground station
expects; read through pymavlink's MAVWPLoader (any whitespace), taking home from line 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator

from geo.errors import InputError
from mission.commands import FRAME_GLOBAL, GLOBAL_FRAMES
from mission.formats._checks import check_count, check_position
from mission.model import Mission, MissionItem

HEADER = "QGC WPL 110"
_NAV_WAYPOINT = 16


def item_line(
    seq: int, current: int, frame: int, command: int, params: Iterable[float], auto: bool
) -> str:
    """One QGC WPL 110 line: seq, current, frame, command, p1..p7, autocontinue, tab-separated."""
    fields = [str(seq), str(current), str(frame), str(command)]
    fields += [_number(p) for p in params]
    fields.append("1" if auto else "0")
    return "\t".join(fields)


def _number(value: float) -> str:
    """A param with 8 decimals; NaN spelled `NaN`, the .NET symbol Mission Planner's reader
    parses (ExtLibs/Utilities/WaypointFile.cs: double.Parse with InvariantCulture) and Python's
    float(), which pymavlink's reader uses, takes too."""
    return "NaN" if math.isnan(value) else f"{float(value):.8f}"


def dumps_waypoints(mission: Mission) -> str:
    """The .waypoints text: line 0 is home (frame 0, AMSL), then the items from seq 1."""
    lat, lon, alt = mission.home
    lines = [
        HEADER,
        item_line(0, 1, FRAME_GLOBAL, _NAV_WAYPOINT, (0, 0, 0, 0, lat, lon, alt), True),
    ]
    for seq, it in enumerate(mission.items, start=1):
        lines.append(item_line(seq, 0, it.frame, it.command, it.params, it.autocontinue))
    return "\n".join(lines) + "\n"


class _Counted:
    """A line iterator that remembers the line number, so a parse error can name its line."""

    def __init__(self, lines: Iterable[str], first: int) -> None:
        self._lines = iter(lines)
        self.number = first - 1

    def __iter__(self) -> Iterator[str]:
        for line in self._lines:
            self.number += 1
            yield line


def parse_waypoints(text: str, source: str) -> Mission:
    """A Mission from QGC WPL 110 text; home is line 0, the items are lines 1..N."""
    from mission.mavlink_env import mavutil

    mavutil()  # mavwp builds MISSION_ITEMs with the MAVLink 2 dialect
    from pymavlink import mavwp

    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise InputError(f"{source}: not a QGC WPL 110 file (first line is {first!r})")
    check_count(source, sum(1 for line in lines[2:] if line.strip()))  # header, home: no items
    loader = mavwp.MAVWPLoader()
    counted = _Counted(lines[1:], first=2)
    try:
        # MAVWPLoader.load() opens the file itself; its line parser is what we want to share.
        loader._read_waypoints_v110(counted)
    except (mavwp.MAVWPError, ValueError, OverflowError) as exc:
        reason = getattr(exc, "message", None) or str(exc)
        raise InputError(f"{source}: line {counted.number}: {reason}") from None
    if loader.count() == 0:
        raise InputError(f"{source}: no home line (line 0) and no items")
    wps = [loader.wp(i) for i in range(loader.count())]
    home = wps[0]
    check_position(f"{source}: item 0 (home)", home.x, home.y, home.z)
    items = []
    for w in wps[1:]:  # MAVWPLoader renumbers seq in file order, as ground stations do
        params = (w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z)
        if w.frame in GLOBAL_FRAMES:
            check_position(f"{source}: item {w.seq}", w.x, w.y, w.z)
        values = tuple(float(p) for p in params)
        items.append(MissionItem(w.command, w.frame, values, bool(w.autocontinue)))  # type: ignore[arg-type]
    home_t = (float(home.x), float(home.y), float(home.z))
    return Mission(items=tuple(items), home=home_t, source=source)

"""QGroundControl .plan (JSON): write what QGC and MAVSDK accept, read any QGC-written plan.

Facts that matter (QGroundControl `src/MissionManager/PlanMasterController.cc`, MAVSDK
`mission_raw/mission_import.cpp`): `version` 1 and mission `version` 2 are
integers; `geoFence` and `rallyPoints` are always present; home is `plannedHomePosition`, never an
item; JSON has no NaN (MAVSDK refuses the `NaN` token), QGC's own spelling of NaN is `null`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from geo.errors import InputError, parse_json
from mission import commands as cmd
from mission.commands import GLOBAL_FRAMES
from mission.firmware import FIRMWARES
from mission.formats._checks import check_count, check_position
from mission.model import FencePolygon, ItemTable, Mission, MissionItem

GROUND_STATION = "mission-gen"
_FIRMWARE_BY_AUTOPILOT = {fw.mav_autopilot: name for name, fw in FIRMWARES.items()}
# Compact characters above which a .plan is written compact: about 550 items, 300 kB indented;
# a plan of a large area is hundreds of such sorties, and compact is a third of the size.
COMPACT_ABOVE = 100_000
MAX_SPEED_M_S = 100.0  # no multirotor or small plane cruises faster; 1e308 overflows the vehicle
# QGroundControl's AltMode (QGroundControlQmlGlobal.h) of each frame with an altitude:
# Mixed 0 (globalPlanAltitudeMode only), Relative 1, Absolute 2, TerrainFrame 4.
_ALT_MODE_MIXED = 0
_ALT_MODES = {
    **dict.fromkeys((cmd.FRAME_GLOBAL_RELATIVE_ALT, cmd.FRAME_GLOBAL_RELATIVE_ALT_INT), 1),
    **dict.fromkeys(cmd.AMSL_FRAMES, 2),
    **dict.fromkeys(cmd.TERRAIN_FRAMES, 4),
}
_REST = [0, 1, 2, 3, 6]  # the params but latitude and longitude (MissionItem's 4 and 5)


def _param(value: float) -> float | None:
    """A param as JSON: NaN becomes null, as QGC writes it."""
    return None if math.isnan(value) else float(value)


def _item_json(item: MissionItem, jump_id: int) -> dict[str, Any]:
    """A SimpleItem as QGroundControl saves it (SimpleMissionItem::save): an item with an
    altitude also carries AltitudeMode, Altitude and AMSLAltAboveTerrain (all three, which its
    load requires together); the last is NaN (null) unless QGC computed it from terrain."""
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": int(item.command),
        "frame": int(item.frame),
        "autoContinue": bool(item.autocontinue),
        "doJumpId": jump_id,
        "params": [_param(p) for p in item.params],
    }
    mode = _ALT_MODES.get(item.frame)
    if mode is not None:
        out.update(AltitudeMode=mode, Altitude=_param(item.alt), AMSLAltAboveTerrain=None)
    return out


def _plan_altitude_mode(items: Sequence[MissionItem]) -> int:
    """globalPlanAltitudeMode: the one mode every item with an altitude shares, else Mixed."""
    frames = set(np.unique(ItemTable.of(items).frame).tolist())  # a few, however many items
    modes = {_ALT_MODES[f] for f in frames if f in _ALT_MODES}
    return modes.pop() if len(modes) == 1 else _ALT_MODE_MIXED


def plan_document(mission: Mission, items: bool = True) -> dict[str, Any]:
    """The .plan JSON document of a mission (with `items` False, its item list left empty)."""
    return {
        "fileType": "Plan",
        "groundStation": GROUND_STATION,
        "version": 1,
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARES[mission.firmware].mav_autopilot,
            "vehicleType": int(mission.vehicle_type),
            "cruiseSpeed": float(mission.cruise_speed),
            "hoverSpeed": float(mission.hover_speed),
            "globalPlanAltitudeMode": _plan_altitude_mode(mission.items),
            "plannedHomePosition": [float(v) for v in mission.home],
            "items": [_item_json(it, i + 1) for i, it in enumerate(mission.items)] if items else [],
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [
                {
                    "version": 1,
                    "inclusion": bool(p.inclusion),
                    "polygon": [[float(lat), float(lon)] for lat, lon in p.vertices],
                }
                for p in mission.fence
            ],
        },
        "rallyPoints": {"version": 2, "points": [[float(v) for v in p] for p in mission.rally]},
    }


def _param_text(value: float) -> str:
    """A param as compact JSON writes it (float repr; NaN as null, infinity refused)."""
    if math.isnan(value):
        return "null"
    if math.isinf(value):
        raise ValueError(f"infinite value {value}")
    return repr(float(value))


def _kind_text(command: int, frame: int, autocontinue: bool, rest: list[float]) -> str:
    """The compact JSON of _item_json's object for every item of one kind (its command, frame,
    autoContinue and params but latitude and longitude: `rest`), with %d for its doJumpId and %s
    for its latitude and longitude."""
    p = [_param_text(v) for v in rest]
    text = (
        f'{{"type":"SimpleItem","command":{command},"frame":{frame},'
        f'"autoContinue":{"true" if autocontinue else "false"},"doJumpId":%d,'
        f'"params":[{p[0]},{p[1]},{p[2]},{p[3]},%s,%s,{p[4]}]'
    )
    mode = _ALT_MODES.get(frame)
    if mode is not None:
        text += f',"AltitudeMode":{mode},"Altitude":{p[4]},"AMSLAltAboveTerrain":null'
    return text + "}"


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(rows, axis=0, return_inverse=True) through lexsort: unique sorts rows as raw
    bytes, many times slower."""
    order = np.lexsort(rows.T[::-1])
    ranked = rows[order]
    new = np.r_[True, (ranked[1:] != ranked[:-1]).any(axis=1)]
    of_row = np.empty(len(rows), dtype=np.int64)
    of_row[order] = np.cumsum(new) - 1
    return ranked[new], of_row


def _columns(items: Sequence[MissionItem]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) int command, frame and autoContinue, (n, 7) float params: the items' table."""
    table = ItemTable.of(items)
    heads = (table.command, table.frame, table.autocontinue.astype(np.int64))
    return np.column_stack(heads), table.params


def _coordinates(values: np.ndarray) -> list[float | str]:
    """A column of latitudes or longitudes for %s: floats (str is repr), NaN as null; an
    infinite value is refused."""
    out: list[float | str] = values.tolist()
    for k in np.flatnonzero(~np.isfinite(values)).tolist():
        out[k] = _param_text(out[k])  # type: ignore[arg-type]
    return out


def _items_text(items: Sequence[MissionItem]) -> str:
    """The items of _item_json as compact JSON, without the dicts and the encoder: the items
    of one kind (command, frame, autoContinue and the bits of every param but the position)
    share one text, so a float repr per latitude and longitude is nearly all the work."""
    if not items:
        return ""
    heads, params = _columns(items)
    kinds, of_item = _unique_rows(np.column_stack([heads, params[:, _REST].view(np.int64)]))
    rest = np.ascontiguousarray(kinds[:, 3:]).view(float).tolist()
    texts = [_kind_text(c, f, bool(a), r) for (c, f, a), r in zip(kinds[:, :3].tolist(), rest)]
    values: list[Any] = [0] * (3 * len(items))  # per item: doJumpId, latitude, longitude
    values[0::3] = range(1, len(items) + 1)
    values[1::3], values[2::3] = _coordinates(params[:, 4]), _coordinates(params[:, 5])
    return ",".join(np.array(texts, dtype=object)[of_item].tolist()) % tuple(values)


def compact_plan(mission: Mission) -> str:
    """json.dumps(plan_document(mission), separators=(",", ":"), allow_nan=False), with the
    items (nearly all of a big plan) written by _items_text: half the time of a per-item text."""
    doc = plan_document(mission, items=False)
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
    head, tail = text.split('"items":[]', 1)
    return f'{head}"items":[{_items_text(mission.items)}]{tail}'


def dumps_plan(mission: Mission) -> str:
    """The .plan text; allow_nan=False guarantees no NaN / Infinity token ever reaches a file.

    Indented as QGroundControl saves it up to COMPACT_ABOVE characters, compact above: Python
    indents only with its pure-Python encoder, a good part of a big plan's time, and QGC and
    MAVSDK parse either (any JSON whitespace)."""
    try:
        text = compact_plan(mission)
        if len(text) <= COMPACT_ABOVE:
            text = json.dumps(plan_document(mission), indent=4, allow_nan=False)
        return text + "\n"
    except ValueError:
        where = mission.source or "mission"
        raise InputError(f"{where}: a value is infinite; cannot write a .plan") from None


# --- reading -------------------------------------------------------------------------------


_JSON_NAMES = {int: "an integer", list: "an array", dict: "an object"}


def _require(where: str, obj: Any, key: str, kind: type) -> Any:
    value = obj.get(key) if isinstance(obj, dict) else None
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise InputError(f"{where}: '{key}' is missing or not {_JSON_NAMES[kind]}")
    return value


def _number(where: str, value: Any) -> float:
    """A JSON number or null (QGC's NaN) as a float."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}: {value!r:.40} is not a number")
    try:
        return float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise InputError(f"{where}: {str(value)[:20]}... is too large for a number") from None


def _whole(where: str, obj: dict[str, Any], key: str, default: int) -> int:
    """An optional integer member (a MAV_AUTOPILOT or MAV_TYPE number): QGC writes numbers."""
    value = obj.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{where}: '{key}' {value!r:.40} is not an integer (a MAVLink enum value)")
    return value


def _speed(where: str, obj: dict[str, Any], key: str, default: float) -> float:
    """cruiseSpeed / hoverSpeed: what the vehicle flies at when no DO_CHANGE_SPEED says."""
    value = _number(f"{where}: {key}", obj.get(key, default))
    if not 0 < value <= MAX_SPEED_M_S:
        raise InputError(f"{where}: {key} {value:g} m/s is not in (0, {MAX_SPEED_M_S:g}]")
    return value


def _simple_item(where: str, obj: Any) -> MissionItem:
    if not isinstance(obj, dict):
        raise InputError(f"{where}: not a JSON object")
    command = _require(where, obj, "command", int)
    frame = _require(where, obj, "frame", int)
    params = _require(where, obj, "params", list)
    if len(params) != 7:
        raise InputError(f"{where}: 'params' has {len(params)} values, a SimpleItem needs 7")
    values = tuple(_number(f"{where}: param {k + 1}", p) for k, p in enumerate(params))
    if frame in GLOBAL_FRAMES:
        check_position(where, values[4], values[5], values[6])
    auto = bool(obj.get("autoContinue", True))
    return MissionItem(command, frame, values, auto)  # type: ignore[arg-type]


def _items(where: str, raw: list[Any]) -> list[MissionItem]:
    """SimpleItems, and the generated items of transect complex items (survey, corridor scan)."""
    items: list[MissionItem] = []
    for i, obj in enumerate(raw):
        at = f"{where} item {i}"
        kind = obj.get("type") if isinstance(obj, dict) else None
        if kind == "SimpleItem":
            items.append(_simple_item(at, obj))
        elif kind == "ComplexItem":
            transect = obj.get("TransectStyleComplexItem")
            sub = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(sub, list):
                what = obj.get("complexItemType", "?")
                raise InputError(f"{at}: complex item {what!r} has no generated items")
            items.extend(_simple_item(f"{at} sub-item {k}", s) for k, s in enumerate(sub))
        else:
            raise InputError(f"{at}: item type {kind!r} is not SimpleItem or ComplexItem")
    return items


def _members(where: str, section: Any, name: str, key: str) -> list[Any]:
    """The list `key` of an optional section (geoFence, rallyPoints): absent is empty."""
    values = section.get(key, []) if isinstance(section, dict) else []
    if not isinstance(values, list):
        raise InputError(f"{where}: {name} '{key}' is not an array")
    return values


def _fence(where: str, doc: dict[str, Any]) -> tuple[FencePolygon, ...]:
    fence = doc.get("geoFence") or {}
    polygons = []
    for i, poly in enumerate(_members(where, fence, "geoFence", "polygons")):
        at = f"{where}: geoFence polygon {i}"
        vertices = _require(at, poly, "polygon", list)
        pairs = []
        for k, v in enumerate(vertices):
            if not isinstance(v, list) or len(v) < 2:
                raise InputError(f"{at}: vertex {k} is not [lat, lon]")
            lat, lon = _number(f"{at}: vertex {k}", v[0]), _number(f"{at}: vertex {k}", v[1])
            check_position(f"{at}: vertex {k}", lat, lon, 0.0)
            pairs.append((lat, lon))
        polygons.append(FencePolygon(tuple(pairs), bool(poly.get("inclusion", True))))
    return tuple(polygons)


def _rally(where: str, doc: dict[str, Any]) -> tuple[tuple[float, float, float], ...]:
    rally = doc.get("rallyPoints") or {}
    points = []
    for i, p in enumerate(_members(where, rally, "rallyPoints", "points")):
        at = f"{where}: rally point {i}"
        if not isinstance(p, list) or len(p) != 3:
            raise InputError(f"{at}: not [lat, lon, alt]")
        lat, lon, alt = (_number(at, v) for v in p)
        check_position(at, lat, lon, alt)
        points.append((lat, lon, alt))
    return tuple(points)


def parse_plan(text: str, source: str) -> Mission:
    """A Mission from .plan text; InputError naming the file and the item on anything wrong."""
    doc = parse_json(text, source, "a .plan: invalid JSON")
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise InputError(f"{source}: not a QGroundControl .plan (fileType is not 'Plan')")
    if _require(source, doc, "version", int) != 1:
        raise InputError(f"{source}: .plan version {doc['version']} is not supported (expected 1)")
    mission = _require(source, doc, "mission", dict)
    where = f"{source}: mission"
    if _require(where, mission, "version", int) != 2:
        raise InputError(f"{where}: version {mission['version']} is not supported (expected 2)")
    home = _require(where, mission, "plannedHomePosition", list)
    if len(home) != 3:
        raise InputError(f"{where}: plannedHomePosition is not [lat, lon, alt]")
    home_t = tuple(_number(f"{where}: plannedHomePosition", v) for v in home)
    check_position(f"{where}: plannedHomePosition", *home_t)
    autopilot = _whole(where, mission, "firmwareType", FIRMWARES["ardupilot"].mav_autopilot)
    vehicle = _whole(where, mission, "vehicleType", Mission.vehicle_type)
    raw_items = _require(where, mission, "items", list)
    check_count(where, len(raw_items))
    items = _items(where, raw_items)
    check_count(where, len(items))
    return Mission(
        items=tuple(items),
        home=home_t,  # type: ignore[arg-type]
        firmware=_FIRMWARE_BY_AUTOPILOT.get(autopilot, "ardupilot"),
        vehicle_type=vehicle,
        cruise_speed=_speed(where, mission, "cruiseSpeed", Mission.cruise_speed),
        hover_speed=_speed(where, mission, "hoverSpeed", Mission.hover_speed),
        fence=_fence(source, doc),
        rally=_rally(source, doc),
        source=source,
    )

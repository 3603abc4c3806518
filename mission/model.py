"""Mission data as immutable values: what every writer, reader, vehicle and uploader shares.

Coordinates follow MAVLink: params[4] = x = latitude, params[5] = y = longitude (plain degrees),
params[6] = z = altitude in metres in the item's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mission.commands import TYPE_QUADROTOR


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item (MISSION_ITEM_INT semantics, degrees rather than 1e7 integers)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: bool = True

    @property
    def lat(self) -> float:
        return self.params[4]

    @property
    def lon(self) -> float:
        return self.params[5]

    @property
    def alt(self) -> float:
        return self.params[6]


@dataclass(frozen=True)
class FencePolygon:
    """A geofence polygon: vertices as (lat, lon), inclusion or exclusion."""

    vertices: tuple[tuple[float, float], ...]
    inclusion: bool


@dataclass(frozen=True)
class Mission:
    """A whole mission as a ground station holds it: home, items, geofence and rally points."""

    items: tuple[MissionItem, ...]
    home: tuple[float, float, float]  # lat, lon, altitude AMSL (m)
    firmware: str = "ardupilot"  # 'ardupilot' or 'px4'
    vehicle_type: int = TYPE_QUADROTOR
    cruise_speed: float = 5.0
    hover_speed: float = 5.0
    fence: tuple[FencePolygon, ...] = ()
    rally: tuple[tuple[float, float, float], ...] = ()  # lat, lon, relative alt
    source: str = field(default="", compare=False)

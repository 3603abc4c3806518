"""Mission data as immutable values: what every writer, reader, vehicle and uploader shares.

Coordinates follow MAVLink: params[4] = x = latitude, params[5] = y = longitude (plain degrees),
params[6] = z = altitude in metres in the item's frame.
"""

from __future__ import annotations

import gc
from collections import deque
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import repeat

from mission.commands import TYPE_QUADROTOR


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One MAVLink mission item (MISSION_ITEM_INT semantics, degrees rather than 1e7 integers).
    Slots: a big plan holds hundreds of thousands, smaller and faster to build."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: bool = True

    @classmethod
    def many(
        cls, command: int, frame: int, params: Iterable[tuple[float, ...]]
    ) -> list[MissionItem]:
        """Items of one command and frame, one per params tuple, autocontinue on. Why: built
        field by field in C loops (map over the slots' setters), not through the frozen
        __init__'s object.__setattr__ per field, and without the garbage collector walking the
        heap again and again for new objects that form no cycle: three times as fast."""
        with _gc_paused():
            params = list(params)
            n = len(params)
            items = list(map(object.__new__, repeat(cls, n)))
            run = deque(maxlen=0).extend  # drains a map without keeping its results
            run(map(cls.command.__set__, items, repeat(command, n)))  # type: ignore[attr-defined]
            run(map(cls.frame.__set__, items, repeat(frame, n)))  # type: ignore[attr-defined]
            run(map(cls.params.__set__, items, params))  # type: ignore[attr-defined]
            run(map(cls.autocontinue.__set__, items, repeat(True, n)))  # type: ignore[attr-defined]
        return items

    @property
    def lat(self) -> float:
        return self.params[4]

    @property
    def lon(self) -> float:
        return self.params[5]

    @property
    def alt(self) -> float:
        return self.params[6]


@contextmanager
def _gc_paused() -> Iterator[None]:
    """The cyclic garbage collector off while many objects that form no cycle are made (each
    collection walks the young objects, a full one the whole heap), back on as it was."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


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

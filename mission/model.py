"""Mission data as immutable values: what every writer, reader, vehicle and uploader shares.

Coordinates follow MAVLink: params[4] = x = latitude, params[5] = y = longitude (plain degrees),
params[6] = z = altitude in metres in the item's frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import chain
from operator import attrgetter
from typing import overload

import numpy as np

from mission.commands import TYPE_QUADROTOR


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One MAVLink mission item (MISSION_ITEM_INT semantics, degrees rather than 1e7 integers).
    A planned mission holds its items as an ItemTable, which gives them out as these."""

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


class ItemTable(Sequence[MissionItem]):
    """A mission's items as columns: command, frame, params (n, 7), autoContinue. Why: a
    10^6-cell plan holds 3.9 million items, 216 bytes each as objects (a 7-tuple and its floats)
    and 63 here; writers read the columns whole. Indexing and iteration give MissionItems, and it
    equals any sequence of the same items (a tuple of them included), as a tuple would."""

    __slots__ = ("autocontinue", "command", "frame", "params")

    def __init__(
        self, command: np.ndarray, frame: np.ndarray, params: np.ndarray, autocontinue: np.ndarray
    ) -> None:
        columns = (
            np.asarray(command, dtype=np.int64),
            np.asarray(frame, dtype=np.int64),
            np.asarray(params, dtype=float).reshape(-1, 7),
            np.asarray(autocontinue, dtype=bool),
        )
        if len({len(c) for c in columns}) != 1:
            raise ValueError("ItemTable: columns of different lengths")
        for name, column in zip(("command", "frame", "params", "autocontinue"), columns):
            column.flags.writeable = False  # immutable, as a tuple of items
            object.__setattr__(self, name, column)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("ItemTable is immutable")

    def __reduce__(self) -> tuple[type, tuple[np.ndarray, ...]]:
        return ItemTable, (self.command, self.frame, self.params, self.autocontinue)

    @classmethod
    def of(cls, items: Iterable[MissionItem]) -> ItemTable:
        """The items as a table (a table as it is): iterators into numpy, several times faster
        than arrays of tuples."""
        if isinstance(items, ItemTable):
            return items
        items = list(items)
        n = len(items)
        command, frame, auto = (
            np.fromiter(map(attrgetter(a), items), np.int64, n)
            for a in ("command", "frame", "autocontinue")
        )
        params = np.fromiter(chain.from_iterable(map(attrgetter("params"), items)), float, 7 * n)
        return cls(command, frame, params, auto.astype(bool))

    def __len__(self) -> int:
        return len(self.command)

    @overload
    def __getitem__(self, k: int) -> MissionItem: ...

    @overload
    def __getitem__(self, k: slice) -> ItemTable: ...

    def __getitem__(self, k: int | slice) -> MissionItem | ItemTable:
        if isinstance(k, slice):
            return ItemTable(self.command[k], self.frame[k], self.params[k], self.autocontinue[k])
        return MissionItem(
            int(self.command[k]),
            int(self.frame[k]),
            tuple(self.params[k].tolist()),  # type: ignore[arg-type]
            bool(self.autocontinue[k]),
        )

    def __iter__(self) -> Iterator[MissionItem]:
        columns = (self.command.tolist(), self.frame.tolist(), self.params.tolist())
        for c, f, p, a in zip(*columns, self.autocontinue.tolist()):
            yield MissionItem(c, f, tuple(p), a)

    def __eq__(self, other: object) -> bool:
        """Column by column, NaN equal to NaN (an unset yaw is NaN in every item)."""
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        if not isinstance(other, ItemTable) and not all(
            isinstance(it, MissionItem) for it in other
        ):
            return False
        other = ItemTable.of(other)
        return len(self) == len(other) and all(
            np.array_equal(a, b, equal_nan=True)
            for a, b in zip(
                (self.command, self.frame, self.params, self.autocontinue),
                (other.command, other.frame, other.params, other.autocontinue),
            )
        )

    def __hash__(self) -> int:
        """Equal tables hash alike: NaN made one bit pattern, -0.0 made 0.0."""
        params = np.where(np.isnan(self.params), np.nan, self.params + 0.0)
        columns = (self.command, self.frame, params, self.autocontinue)
        return hash(tuple(c.tobytes() for c in columns))

    def __repr__(self) -> str:
        return f"ItemTable({len(self)} items)"


@dataclass(frozen=True)
class FencePolygon:
    """A geofence polygon: vertices as (lat, lon), inclusion or exclusion."""

    vertices: tuple[tuple[float, float], ...]
    inclusion: bool


@dataclass(frozen=True)
class Mission:
    """A whole mission as a ground station holds it: home, items, geofence and rally points."""

    items: Sequence[MissionItem]  # a tuple, or an ItemTable (mission.build.items builds one)
    home: tuple[float, float, float]  # lat, lon, altitude AMSL (m)
    firmware: str = "ardupilot"  # 'ardupilot' or 'px4'
    vehicle_type: int = TYPE_QUADROTOR
    cruise_speed: float = 5.0
    hover_speed: float = 5.0
    fence: tuple[FencePolygon, ...] = ()
    rally: tuple[tuple[float, float, float], ...] = ()  # lat, lon, relative alt
    source: str = field(default="", compare=False)

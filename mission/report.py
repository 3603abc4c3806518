"""The report of one plan as typed values, and the one place that turns reports into JSON.

`mission-gen plan --json` prints PlanReport.to_json(): planning.pipeline's report with a
`mission` section. Code reads the fields; only to_json() spells the JSON keys (the field names).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, is_dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # the CLI imports to_jsonable for every command: keep this module light
    from geo.frame import LocalFrame
    from mission.build.sorties import Sortie, SortieContext
    from planning.clearance import Clearance
    from planning.localize import LocalizationReport
    from planning.placement import Placement
    from planning.target import TargetChoice


def to_jsonable(value: Any) -> Any:
    """Reports (their to_json), numpy scalars and arrays, dataclasses, tuples and paths as
    plain JSON values."""
    if callable(getattr(value, "to_json", None)):
        return value.to_json()
    if is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(asdict(value))
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


@dataclass(frozen=True)
class FenceReport:
    """The written fence against the firmware's fence storage (in vertices)."""

    polygons: int
    vertices: int
    storage_vertices: float
    capacity_vertices: float


@dataclass(frozen=True)
class SortieReport:
    """One sortie: its items (and what MAVSDK uploads), length, time and beacons."""

    items: int
    uploaded_items: int  # items + home as item 0 on ArduPilot
    length_m: float
    transit_m: float
    time_s: float
    beacons: int
    beacon_positions: np.ndarray  # (k, 2) lat, lon where the beacon fires
    fence: FenceReport  # this sortie's own geofence
    files: tuple[str, ...] = ()  # filled in by MissionPlan.write


@dataclass(frozen=True)
class BeaconReport:
    mode: str
    command: str | None  # the broadcast command; None when the beacon is off
    every_m: float | None
    hold_s: float
    count: int


@dataclass(frozen=True)
class LimitsReport:
    max_items: int
    endurance_min: float | None  # None: no limit


@dataclass(frozen=True)
class MissionTiming:
    mission: float  # s building the sorties, after planning
    total: float  # s of the whole plan_mission call


@dataclass(frozen=True)
class MissionReport:
    """The `mission` section: the settings used and every sortie's figures."""

    firmware: str
    home: tuple[float, float]  # lat, lon
    altitude_m: float
    speed_m_s: float
    acceleration_m_s2: float
    end: str
    simplify_tolerance_m: float
    beacon: BeaconReport
    fence: FenceReport  # the largest sortie's (every sortie's own: sorties[k].fence)
    limits: LimitsReport
    items: int
    length_m: float
    time_s: float
    sorties: tuple[SortieReport, ...]
    removed_stale_files: tuple[str, ...]  # filled in by MissionPlan.write
    timing_s: MissionTiming
    clearance: Clearance  # what the written paths keep from obstacles and fence

    def to_json(self) -> dict[str, Any]:
        """The fields (and those of the parts) as JSON keys."""
        return to_jsonable(asdict(self))


def mission_report(
    sorties: Sequence[Sortie], ctx: SortieContext, timing: MissionTiming
) -> MissionReport:
    """The mission section of a plan built from `ctx`."""
    from mission.build.fence import fence_report
    from planning.clearance import clearance_report

    per = [
        SortieReport(
            items=len(s.mission.items),
            uploaded_items=ctx.uploaded_count(len(s.mission.items)),
            length_m=s.length_m,
            transit_m=s.transit_m,
            time_s=s.time_s,
            beacons=len(s.beacons),
            beacon_positions=at,
            fence=fence_report(s.mission.fence, ctx.firmware),
        )
        for s, at in zip(sorties, _lat_lon([s.beacons for s in sorties], ctx.frame))
    ]
    flight, beacon, limits = ctx.flight, ctx.beacon, ctx.limits
    command = {"points": beacon.command, "distance": "DO_SET_CAM_TRIGG_DIST"}.get(beacon.mode)
    home = sorties[0].mission.home
    return MissionReport(
        firmware=ctx.firmware,
        home=(home[0], home[1]),
        altitude_m=flight.altitude,
        speed_m_s=flight.speed,
        acceleration_m_s2=limits.acceleration,
        end=flight.end,
        simplify_tolerance_m=flight.simplify_tolerance,
        beacon=BeaconReport(
            mode=beacon.mode,
            command=command,
            every_m=beacon.every,
            hold_s=beacon.hold if beacon.mode == "points" else 0.0,
            count=sum(p.beacons for p in per),
        ),
        fence=max((p.fence for p in per), key=lambda f: f.storage_vertices),
        limits=LimitsReport(
            ctx.max_items, None if math.isinf(limits.endurance_min) else limits.endurance_min
        ),
        items=sum(p.items for p in per),
        length_m=sum(p.length_m for p in per),
        time_s=sum(p.time_s for p in per),
        sorties=tuple(per),
        removed_stale_files=(),
        timing_s=timing,
        clearance=clearance_report([s.path for s in sorties], ctx.workspace),
    )


def _lat_lon(parts: Sequence[np.ndarray], frame: LocalFrame) -> list[np.ndarray]:
    """Each (k, 2) array of local points as (k, 2) lat, lon: all in one projection call."""
    xy = np.vstack([np.empty((0, 2)), *parts])
    lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
    cuts = np.cumsum([len(p) for p in parts])[:-1]
    return np.split(np.column_stack([lat, lon]), cuts)


@dataclass(frozen=True)
class CellCounts:
    empty: int
    mixed: int
    full: int


@dataclass(frozen=True)
class Pocket:
    """A component of empty cells left out of the plan, where a user can find it."""

    cells: int
    area_m2: float
    lat: float
    lon: float
    reason: str


@dataclass(frozen=True)
class PlanningReport:
    """planning.pipeline's report: the figures mission/ uses as fields, and all of it as built.

    The pipeline builds a dict (its keys are the JSON the `compare` command prints);
    from_pipeline is the one place mission/ reads it by key.
    """

    source: str
    cell_size_m: float
    planner: str
    local: str
    resolution_m: float
    cells: CellCounts
    nodes: int
    localizable_nodes: int
    complete_length_m: float
    pockets: tuple[Pocket, ...]
    data: Mapping[str, Any]  # the pipeline's report, pockets with lat/lon: the JSON's top level

    @property
    def method(self) -> str:
        """How the area is covered, as summaries name it: "best + scan r = 5 m" (a global walk
        and a local pattern), or "transects r = 5 m"."""
        how = "transects" if self.data.get("coverage_mode") == "transects" else None
        how = how or f"{self.planner} + {self.local}"
        return f"{how} r = {self.resolution_m:g} m"

    @classmethod
    def from_pipeline(cls, report: Mapping[str, Any], frame: LocalFrame) -> PlanningReport:
        cells, nodes = report["cells"], report["nodes"]
        found = report["components"]["pockets"]
        xy = np.array([p["centroid_local_m"] for p in found], dtype=float).reshape(-1, 2)
        lon, lat = frame.to_wgs84(xy[:, 0], xy[:, 1])
        located = [{**p, "lat_lon": [float(a), float(o)]} for p, a, o in zip(found, lat, lon)]
        pockets = tuple(
            Pocket(p["cells"], p["area_m2"], p["lat_lon"][0], p["lat_lon"][1], p["reason"])
            for p in located
        )
        data = {**report, "components": {**report["components"], "pockets": located}}
        return cls(
            source=report["source"],
            cell_size_m=report["cell_size_m"],
            planner=report["planner"],
            local=report["local"],
            resolution_m=report["resolution_m"],
            cells=CellCounts(cells["empty"], cells["mixed"], cells["full"]),
            nodes=nodes["total"],
            localizable_nodes=nodes["localizable"],
            complete_length_m=report["complete"]["length_m"],
            pockets=pockets,
            data=data,
        )


@dataclass(frozen=True)
class PlanReport:
    """Everything `plan --json` prints: the planning report with the mission and localization
    sections."""

    planning: PlanningReport
    mission: MissionReport
    localization: LocalizationReport | None = None  # measured from the sorties' virtual beacons
    target: TargetChoice | None = None  # the search of MissionOptions.target_share
    placement: Placement | None = None  # the chosen points of placement localize

    def to_json(self) -> dict[str, Any]:
        out = {**to_jsonable(self.planning.data), "mission": self.mission.to_json()}
        parts = {"localization": self.localization, "target": self.target,
                 "placement": self.placement}  # fmt: skip
        return out | {k: v.to_json() for k, v in parts.items() if v is not None}

    def with_files(self, files: Sequence[Sequence[Path]], removed: Sequence[Path]) -> PlanReport:
        """The report once written: each sortie's files, and the stale files removed."""
        m = self.mission
        sorties = tuple(
            replace(s, files=tuple(str(p) for p in f)) for s, f in zip(m.sorties, files)
        )
        written = replace(m, sorties=sorties, removed_stale_files=tuple(str(p) for p in removed))
        return replace(self, mission=written)

"""The library's entry point: from an area to the missions that cover it.

    from mission.plan import MissionOptions, plan_mission
    plan = plan_mission("area.geojson", MissionOptions(firmware="px4"))
    plan.write("area")  # area.plan, or area_1.plan .. area_n.plan when it takes several sorties

plan_mission is the whole recipe of `mission-gen plan` and the one place its defaults are
applied (home, beacon spacing, mission store per firmware), so the CLI only parses options,
calls it and prints. Bad options raise geo.errors.InputError naming the field, e.g.
`limits.max_items 5: a sortie needs at least 8 items`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import Scene, load_scene
from mission.build.beacon import BeaconSettings
from mission.build.items import FlightSettings
from mission.build.sorties import (
    DEFAULT_MAX_ITEMS,
    Limits,
    Sortie,
    SortieContext,
    build_sorties,
    check_settings,
)
from mission.formats.geojson import dumps_paths
from mission.formats.outputs import output_paths, stale_files, write_all
from mission.formats.plan import dumps_plan
from mission.formats.waypoints import dumps_waypoints
from mission.localize import located, plan_beacons
from mission.model import Mission
from mission.report import MissionTiming, PlanningReport, PlanReport, mission_report
from planning.localize import LocalizeSettings
from planning.pipeline import PlanOptions, PlanResult, plan
from planning.trajectory import Trajectory
from planning.transits import default_home
from planning.workspace import Workspace

# The options' parts, importable from here with the entry point.
__all__ = [
    "BeaconSettings",
    "FlightSettings",
    "Limits",
    "LocalizeSettings",
    "MissionOptions",
    "MissionPlan",
    "PlanOptions",
    "plan_mission",
]


# The margin from obstacles and fence: ArduPilot's FENCE_MARGIN default (2 m, "distance that
# autopilots should maintain from the fence", libraries/AC_Fence/AC_Fence.h) plus a metre of GPS
# drift. `compare` keeps the paper's 0.
DEFAULT_CLEARANCE_M = 3.0


@dataclass(frozen=True)
class MissionOptions:
    """Everything a user chooses; each field's defaults are those of `mission-gen plan`."""

    planning: PlanOptions = field(default_factory=PlanOptions)
    flight: FlightSettings = field(default_factory=FlightSettings)
    beacon: BeaconSettings = field(default_factory=BeaconSettings)  # every: None = resolution
    limits: Limits = field(default_factory=Limits)  # max_items: None = the firmware's store
    firmware: str = "ardupilot"  # "ardupilot" or "px4"
    fence: bool = True  # the area and its obstacles as geofence
    clearance: float = DEFAULT_CLEARANCE_M  # metres kept from every obstacle and the fence
    localization: LocalizeSettings = field(default_factory=LocalizeSettings)  # the report's model

    def check(self) -> None:
        """Refuse what no mission can be built with, before any planning."""
        check_settings(self.flight, self.beacon, self.limits, self.firmware)
        self.localization.check()
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise InputError(f"clearance {self.clearance}: must be a finite number of metres >= 0")


@dataclass(frozen=True)
class MissionPlan:
    """One plan: its sorties (each a Mission), the complete trajectory, the frame, the report."""

    sorties: tuple[Sortie, ...]
    trajectory: Trajectory  # local metres of `frame`
    frame: LocalFrame
    report: PlanReport

    @property
    def missions(self) -> tuple[Mission, ...]:
        return tuple(s.mission for s in self.sorties)

    def write(
        self, base: str | Path, formats: Sequence[str] = ("plan",), inputs: Iterable[str] = ()
    ) -> PlanReport:
        """Write every file (all or none; never over the area or `inputs`), remove the sortie
        files of an earlier run under `base` that this plan does not rewrite, and return the
        report with both lists. File names: mission.formats.outputs."""
        base = Path(base)
        source = self.report.planning.source
        protected = [*inputs, source] if source else list(inputs)
        outputs = output_paths(base, formats, len(self.sorties), protected)
        dumps = {"plan": dumps_plan, "waypoints": dumps_waypoints}
        files = []
        for fmt, paths in outputs.items():
            if fmt == "geojson":
                props = [
                    {"items": r.items, "length_m": r.length_m, "time_s": r.time_s}
                    for r in self.report.mission.sorties
                ]
                paths_xy, beacons = (
                    [s.path for s in self.sorties],
                    [s.beacons for s in self.sorties],
                )
                files.append((paths[0], dumps_paths(self.frame, paths_xy, beacons, props)))
            else:
                files += [(p, dumps[fmt](s.mission)) for p, s in zip(paths, self.sorties)]
        removed = stale_files(base, outputs)
        write_all(files, removed)
        per_sortie = [
            [paths[min(k, len(paths) - 1)] for paths in outputs.values()]
            for k in range(len(self.sorties))
        ]
        return self.report.with_files(per_sortie, removed)


def _context(
    result: PlanResult, workspace: Workspace, frame: LocalFrame, options: MissionOptions
) -> SortieContext:
    """Every default of a mission, applied (home already is, by plan_mission: the scene's, else
    planning.transits.default_home): the distance-mode beacon spacing to the resolution r (one
    broadcast per r metres, as the local trajectories are spaced), the items per sortie to the
    firmware's store."""
    home = workspace.home or default_home(workspace)
    beacon, limits = options.beacon, options.limits
    if beacon.mode == "distance" and beacon.every is None:
        beacon = replace(beacon, every=options.planning.resolution)
    if limits.max_items is None:
        limits = replace(limits, max_items=DEFAULT_MAX_ITEMS[options.firmware])
    return SortieContext(
        trajectory=result.trajectory,
        workspace=workspace,
        graph=result.graph,
        frame=frame,
        home=(float(home[0]), float(home[1])),
        flight=options.flight,
        beacon=beacon,
        limits=limits,
        firmware=options.firmware,
        fence=options.fence,
    )


def plan_mission(area: Scene | str | Path, options: MissionOptions | None = None) -> MissionPlan:
    """Plan the complete trajectory over `area` (a Scene, or the path of a GeoJSON file) and
    build its sorties: takeoff, the way there, the trajectory with beacon commands, the way
    home; split so that each fits the mission store and the battery. Nothing is written."""
    t0 = time.perf_counter()
    options = options or MissionOptions()
    options.check()
    scene = area if isinstance(area, Scene) else load_scene(area)
    frame = scene.frame()
    workspace = Workspace.from_scene(scene, frame, options.clearance)
    if workspace.home is None:  # a stated, stable home: the planners start at its cell
        workspace = replace(workspace, home=default_home(workspace))
    result = plan(workspace, options.planning, scene.source)
    t1 = time.perf_counter()
    ctx = _context(result, workspace, frame, options)
    sorties = build_sorties(ctx)
    t2 = time.perf_counter()
    beacons = plan_beacons([s.beacons for s in sorties], options.flight.altitude)
    report = PlanReport(
        PlanningReport.from_pipeline(result.report, frame),
        mission_report(sorties, ctx, MissionTiming(mission=t2 - t1, total=t2 - t0)),
        located(workspace, frame, beacons, options.localization),
    )
    return MissionPlan(tuple(sorties), result.trajectory, frame, report)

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
from functools import partial
from pathlib import Path

import numpy as np

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import Scene, load_scene
from mission.build.beacon import BeaconSettings
from mission.build.items import FlightSettings, Route, simplify
from mission.build.sorties import (
    DEFAULT_MAX_ITEMS,
    Limits,
    Sortie,
    SortieContext,
    build_sorties,
    check_settings,
)
from mission.formats.fence_files import dumps_fence, dumps_rally
from mission.formats.geojson import dumps_picture
from mission.formats.outputs import output_paths, stale_files, write_all
from mission.formats.plan import dumps_plan
from mission.formats.waypoints import dumps_waypoints
from mission.localize import located, mission_beacons, plan_beacons
from mission.model import Mission
from mission.render.picture import picture
from mission.report import MissionTiming, PlanningReport, PlanReport, mission_report
from planning.estimate import (
    SizeEstimate,
    SizeLimits,
    check_size,
    check_tolerance,
    estimate,
    sci,
)
from planning.gridangle import Progress, fitted_frame, parse_grid_angle
from planning.localize import LocalizeSettings, localize
from planning.pipeline import PlanOptions, PlanResult, plan
from planning.placement import Placement, horizontal_radius, place, serving_cells
from planning.target import Candidate, candidates, check_share, search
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
    "SizeLimits",
    "plan_mission",
]


# The margin from obstacles and fence: ArduPilot's FENCE_MARGIN default (2 m, "distance that
# autopilots should maintain from the fence", libraries/AC_Fence/AC_Fence.h) plus a metre of GPS
# drift. `compare` keeps the paper's 0.
DEFAULT_CLEARANCE_M = 3.0
# Above 120 m (400 ft) a small drone needs an authorisation almost everywhere (EU 2019/947
# UAS.OPEN.010, FAA 14 CFR 107.51): higher altitudes need allow_high.
ALTITUDE_CEILING_M = 120.0
# The default copter's fastest waypoint speed: ArduPilot's WPNAV_SPEED range is 10..2000 cm/s
# (libraries/AC_WPNav/AC_WPNav.cpp, "@Range: 10 2000").
MAX_SPEED_M_S = 20.0
DEFAULT_MAX_SORTIES = 1000
# DO_SEND_SCRIPT_MESSAGE's id lands in Mission_Command.p1, a uint16_t (libraries/AP_Mission/
# AP_Mission.cpp mission_cmd_from_mavlink_int, AP_Mission.h).
SCRIPT_ID_RANGE = (0, 65535)
# trajectory: the beacon flies the complete trajectory; localize: the virtual beacon points are
# chosen first (planning.placement) and the beacon flies the shortest tour through them.
PLACEMENTS = ("trajectory", "localize")


@dataclass(frozen=True)
class MissionOptions:
    """Everything a user chooses; each field's defaults are those of `mission-gen plan`."""

    # backtracks fly shortest paths (the paper's planners as written: PlanOptions' "parent");
    # transects cover C_free within 1.05 x its sweep limit (bench/coverage.py), cells do not;
    # with cells, mixed cells get clipped SCAN lanes (PlanOptions' "skip" is the paper's)
    planning: PlanOptions = field(
        default_factory=lambda: PlanOptions(
            backtrack="shortest", coverage="transects", mixed="cover"
        )
    )
    flight: FlightSettings = field(default_factory=FlightSettings)
    beacon: BeaconSettings = field(default_factory=BeaconSettings)  # every: None = resolution
    limits: Limits = field(default_factory=Limits)  # max_items: None = the firmware's store
    firmware: str = "ardupilot"  # "ardupilot" or "px4"
    fence: bool = True  # the area and its obstacles as geofence
    clearance: float = DEFAULT_CLEARANCE_M  # metres kept from every obstacle and the fence
    size: SizeLimits = field(default_factory=SizeLimits)  # cells and points one plan may ask for
    max_sorties: int = DEFAULT_MAX_SORTIES  # refused when the flight time alone needs more
    allow_high: bool = False  # altitudes above ALTITUDE_CEILING_M
    home_amsl: float | None = (
        None  # m; None: the scene home's 3rd coordinate, else 0 (DEFAULT_HOME_AMSL_M)
    )
    localization: LocalizeSettings = field(default_factory=LocalizeSettings)  # the report's model
    # degrees counter-clockwise from east of the grid's rows, or "auto": fewest mixed cells
    grid_angle: float | str = 0.0
    # the localizable share to reach: planning.resolution is then the finest r tried
    target_share: float | None = None
    placement: str = "trajectory"  # one of PLACEMENTS

    def check(self) -> None:
        """Refuse what no mission can be built with, before any planning."""
        check_settings(self.flight, self.beacon, self.limits, self.firmware)
        self.localization.check()
        parse_grid_angle(self.grid_angle)
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise InputError(f"clearance {self.clearance}: must be a finite number of metres >= 0")
        self.size.check()
        if self.max_sorties < 1:
            raise InputError(f"max_sorties {self.max_sorties}: must be >= 1")
        low, high = SCRIPT_ID_RANGE
        if not low <= self.beacon.script_id <= high:
            raise InputError(f"beacon.script_id {self.beacon.script_id}: expected {low}..{high}")
        fl = self.flight
        if not math.isfinite(fl.altitude) or (
            fl.altitude > ALTITUDE_CEILING_M and not self.allow_high
        ):
            raise InputError(
                f"flight.altitude {fl.altitude:g}: above the {ALTITUDE_CEILING_M:g} m ceiling of "
                "most drone rules; set allow_high if you are cleared to fly higher"
            )
        if not fl.speed <= MAX_SPEED_M_S:
            raise InputError(
                f"flight.speed {fl.speed:g}: above the {MAX_SPEED_M_S:g} m/s a copter flies "
                "waypoints at (ArduPilot WPNAV_SPEED at most 2000 cm/s)"
            )
        if self.home_amsl is not None and not math.isfinite(self.home_amsl):
            raise InputError(f"home_amsl {self.home_amsl}: must be a finite altitude in metres")
        self._check_localization_plan()

    def _check_localization_plan(self) -> None:
        """target_share and placement need beacons to measure, and exclude each other."""
        if self.placement not in PLACEMENTS:
            raise InputError(
                f"placement {self.placement!r}: expected one of {', '.join(PLACEMENTS)}"
            )
        if self.target_share is not None:
            check_share(self.target_share)
            if self.beacon.mode == "none":
                raise InputError("target_share: needs a beacon; beacon.mode is none")
        if self.placement == "localize":
            if self.beacon.mode != "points":
                raise InputError(
                    f"placement localize: broadcasts at chosen points, so it needs beacon.mode "
                    f"points (not {self.beacon.mode})"
                )
            if self.target_share is not None:
                raise InputError("target_share: placement localize serves every node; use one")
            horizontal_radius(self.localization, self.flight.altitude)


# The home altitude when neither the options nor the scene state one: QGroundControl's own default
# for the planned home (PlannedHomePositionAltitude 0 m in MissionSettings.FactMetaData.json),
# which it replaces by the terrain height only where it has terrain data
# (MissionSettingsItem::_setHomeAltFromTerrain). The CLI warns when it is used.
DEFAULT_HOME_AMSL_M = 0.0


def home_amsl(options: MissionOptions, scene: Scene) -> float | None:
    """The stated home altitude AMSL: the option, else the scene's; None when neither states it."""
    return options.home_amsl if options.home_amsl is not None else scene.home_amsl


@dataclass(frozen=True)
class MissionPlan:
    """One plan: its sorties (each a Mission), the complete trajectory, the frame, the report,
    and the cells, graph, walk and workspace behind them (what a picture draws)."""

    sorties: tuple[Sortie, ...]
    trajectory: Trajectory  # local metres of `frame`
    frame: LocalFrame
    report: PlanReport
    result: PlanResult = field(repr=False)
    workspace: Workspace = field(repr=False)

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
        per_plan = {"fence": dumps_fence, "rally": dumps_rally}  # every sortie has the same
        files = []
        for fmt, paths in outputs.items():
            if fmt in per_plan:
                text = per_plan[fmt](self.sorties[0].mission)
                if text is None:
                    outputs[fmt] = []  # nothing to write: a file of an earlier run is stale
                else:
                    files.append((paths[0], text))
            elif fmt == "geojson":
                props = [
                    {"items": r.items, "length_m": r.length_m, "time_s": r.time_s}
                    for r in self.report.mission.sorties
                ]
                files.append((paths[0], dumps_picture(self.frame, picture(self), props)))
            else:
                # each text made as its file is written: never every sortie's text at once
                files += [(p, partial(dumps[fmt], s.mission)) for p, s in zip(paths, self.sorties)]
        removed = stale_files(base, outputs)
        write_all(files, removed)
        per_sortie = [
            [paths[min(k, len(paths) - 1)] for paths in outputs.values() if paths]
            for k in range(len(self.sorties))
        ]
        return self.report.with_files(per_sortie, removed)


def _context(
    result: PlanResult,
    workspace: Workspace,
    frame: LocalFrame,
    options: MissionOptions,
    placement: Placement | None = None,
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
    route = None
    if placement is not None:  # beacon off on the legs, on at each chosen point
        t = result.trajectory
        route = Route(t.points, t.cells, t.broadcast, placement.beacon)
        route = simplify(route, options.flight.simplify_tolerance, workspace.free)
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
        route=route,
    )


@dataclass(frozen=True)
class MissionEstimate:
    """The plan's size (planning.estimate) and what it means for the mission, before the work."""

    size: SizeEstimate
    time_s: float  # at least: the local trajectories at cruise speed, no transit, no stop
    sorties: int  # at least: that time over the endurance

    def line(self) -> str:
        hours = self.time_s / 3600
        return f"about {hours:.3g} h of flight, at least {self.sorties} sortie(s)"


def estimate_mission(workspace: Workspace, options: MissionOptions) -> MissionEstimate:
    """The figures of the plan from the area's size and the options, and the limits checked."""
    p = options.planning
    x0, y0, x1, y1 = workspace.area.bounds
    size = estimate(
        x1 - x0, y1 - y0, float(workspace.free.area), p.cell_size, p.resolution, p.tolerance
    )
    check_size(size, options.size, workspace.source)
    check_tolerance(p.tolerance, p.cell_size, workspace.source)
    time_s = size.length_m / options.flight.speed
    endurance = options.limits.endurance_s
    sorties = max(1, math.ceil(time_s / endurance)) if math.isfinite(endurance) else 1
    est = MissionEstimate(size, time_s, sorties)
    every = options.beacon.every or p.resolution
    broadcasts = size.length_m / every if options.beacon.mode == "distance" else 0.0
    if broadcasts > options.size.max_points:
        raise InputError(
            f"{workspace.source}: about {sci(broadcasts)} beacon broadcasts, one every "
            f"{every:g} m along {size.length_m / 1000:.3g} km (limit {sci(options.size.max_points)}, "
            "size.max_points); use a larger beacon.every or resolution, or raise the limit"
        )
    if sorties > options.max_sorties:
        raise InputError(
            f"{workspace.source}: {est.line()} at {options.flight.speed:g} m/s with "
            f"{options.limits.endurance_min:g} min per battery (limit {options.max_sorties}, "
            "max_sorties); use larger cells or resolution, or raise the limit"
        )
    return est


def plan_mission(
    area: Scene | str | Path,
    options: MissionOptions | None = None,
    progress: Progress | None = None,
) -> MissionPlan:
    """Plan the complete trajectory over `area` (a Scene, or the path of a GeoJSON file) and
    build its sorties: takeoff, the way there, the trajectory with beacon commands, the way
    home; split so that each fits the mission store and the battery. Nothing is written.
    `progress` wraps the long loops (the grid angle's search, the candidates of a
    target_share search), e.g. with a bar."""
    t0 = time.perf_counter()
    options = options or MissionOptions()
    options.check()
    scene = area if isinstance(area, Scene) else load_scene(area)
    if options.target_share is not None:
        return _plan_to_share(scene, options, options.target_share, progress)
    p = options.planning
    workspace = Workspace.from_scene(scene, scene.frame(), options.clearance)
    estimate_mission(workspace, options)  # before the grid angle's search too
    sizes = [p.cell_size]
    fitted = fitted_frame(scene, workspace, options.grid_angle, sizes, p.tolerance, progress)
    frame, workspace = fitted.frame, fitted.workspace
    if frame.rotation != 0.0:  # a turned grid spans another bounding box
        estimate_mission(workspace, options)
    if workspace.home is None:  # a stated, stable home: the planners start at its cell
        workspace = replace(workspace, home=default_home(workspace))
    result = plan(workspace, p, scene.source)
    placement = None
    if options.placement == "localize":
        placement = place(workspace, options.localization, options.flight.altitude, workspace.home)
        result = replace(result, trajectory=_tour(placement, result))
    t1 = time.perf_counter()
    ctx = _context(result, workspace, frame, options, placement)
    amsl = home_amsl(options, scene)
    amsl = DEFAULT_HOME_AMSL_M if amsl is None else amsl
    sorties = [
        replace(s, mission=replace(s.mission, home=(*s.mission.home[:2], amsl)))
        for s in build_sorties(ctx)
    ]
    t2 = time.perf_counter()
    beacons = plan_beacons([s.beacons for s in sorties], options.flight.altitude)
    report = PlanReport(
        PlanningReport.from_pipeline(fitted.with_grid_angle(result.report), frame),
        mission_report(sorties, ctx, MissionTiming(mission=t2 - t1, total=t2 - t0)),
        located(workspace, frame, beacons, options.localization),
        placement=placement,
    )
    return MissionPlan(tuple(sorties), result.trajectory, frame, report, result, workspace)


def _tour(placement: Placement, result: PlanResult) -> Trajectory:
    """The tour as the plan's trajectory: no leg broadcasts (the beacon fires at the points)."""
    path = placement.path
    cells = serving_cells(result.graph, path)
    return Trajectory(path, np.zeros(len(path) - 1, bool), cells, np.zeros((0, 3), np.int64))


def _share_as_written(plan: MissionPlan, scene: Scene, settings: LocalizeSettings) -> float:
    """The localizable share as `mission-gen localize --mission` measures the written sorties:
    beacons predicted from the items (mission.localize.mission_beacons), the scene's nodes."""
    beacons = [mission_beacons(m, plan.frame) for m in plan.missions]
    report = localize(Workspace.from_scene(scene, plan.frame), np.vstack(beacons), settings)
    return report.localizable_share or 0.0


def _plan_to_share(
    scene: Scene,
    options: MissionOptions,
    target: float,
    progress: Progress | None,
) -> MissionPlan:
    """The shortest plan whose localizable share reaches `target`
    (planning.target.search), each candidate planned and measured as plan_mission does; a
    grid angle "auto" is searched once, for the first candidate (r does not change it)."""
    plans: dict[tuple[float, float | None], MissionPlan] = {}
    p, beacon = options.planning, options.beacon
    angle = options.grid_angle

    def evaluate(r: float, every: float | None) -> Candidate:
        nonlocal angle
        spaced = beacon if every is None else replace(beacon, every=every)
        chosen = replace(
            options,
            planning=replace(p, resolution=r),
            beacon=spaced,
            target_share=None,
            grid_angle=angle,
        )
        plans[r, every] = mission = plan_mission(scene, chosen)
        angle = mission.frame.rotation
        share = _share_as_written(mission, scene, options.localization)
        return Candidate(r, every, mission.report.mission.length_m, share)

    pairs = candidates(p.cell_size, p.resolution, fixed_spacing=beacon.every is not None)
    tried = progress(pairs, "target share", len(pairs)) if progress else pairs
    choice = search(tried, target, evaluate)
    best = plans[choice.chosen.resolution_m, choice.chosen.beacon_every_m]
    return replace(best, report=replace(best.report, target=choice))

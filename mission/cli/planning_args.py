"""The planning options `plan` and `compare` share, and the loading of the scene they name."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any

from geo.errors import InputError
from geo.scene import Scene, load_scene
from mission.cli.common import add_obstacles_argument, non_negative, positive, progress
from mission.plan import DEFAULT_CLEARANCE_M, MissionOptions
from planning.gridangle import FittedFrame, fitted_frame, parse_grid_angle
from planning.mixed import MIXED_MODES
from planning.patterns import PATTERNS, Pattern
from planning.pipeline import BACKTRACKS, COVERAGES, PlanOptions
from planning.routes import PLANNERS, Planner
from planning.workspace import Workspace

DEFAULTS = PlanOptions()
MISSION_DEFAULTS = MissionOptions()  # plan's defaults, where they differ from compare's


def add_planning_arguments(parser: argparse.ArgumentParser, *, several: bool = False) -> None:
    """AREA and the planning options; several=True lets --cell-size and --planner take lists
    (compare: default 50 25 20 m and every planner)."""
    parser.add_argument(
        "area",
        metavar="AREA",
        help="GeoJSON FeatureCollection in WGS84: area, obstacles, nodes, home",
    )
    many = {"nargs": "+"} if several else {}
    parser.add_argument(
        "--cell-size",
        type=positive,
        default=[50.0, 25.0, 20.0] if several else DEFAULTS.cell_size,
        metavar="M",
        help="cell sizes l in metres (default: 50 25 20, the paper's)"
        if several
        else f"cell size l in metres (default {DEFAULTS.cell_size:g})",
        **many,
    )
    parser.add_argument(
        "--planner",
        choices=list(PLANNERS),
        default=list(PLANNERS) if several else DEFAULTS.planner,
        help=("global planners (default: all): " if several else
              f"global planner (default {DEFAULTS.planner}): ") + _docs(PLANNERS),
        **many,
    )  # fmt: skip
    parser.add_argument(
        "--planner-param",
        type=name_value,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a planner parameter (repeatable); "
        + "; ".join(f"{k}: {p.describe()}" for k, p in PLANNERS.items() if p.params),
    )
    parser.add_argument(
        "--backtrack",
        choices=BACKTRACKS,
        default="parent" if several else MISSION_DEFAULTS.planning.backtrack,
        help="how a backtrack flies to the next new cell: parent (the paper's chain of parents"
        + (", default)" if several else ")")
        + " or shortest (a shortest path in the connectivity graph"
        + (")" if several else ", default)"),
    )
    mixed = DEFAULTS.mixed if several else MISSION_DEFAULTS.planning.mixed  # compare: the paper's
    parser.add_argument(
        "--mixed",
        choices=MIXED_MODES,
        default=mixed,
        help=f"mixed cells{'' if several else ' (with --coverage cells)'} (default {mixed}): "
        "skip (the paper's) or cover (SCAN lanes clipped to each mixed cell's free part, joined "
        "through C_free)",
    )
    parser.add_argument(
        "--local",
        choices=list(PATTERNS),
        default=DEFAULTS.local,
        help=f"local trajectory inside each empty cell (default {DEFAULTS.local}): "
        + _docs(PATTERNS),
    )
    parser.add_argument(
        "--resolution",
        type=positive,
        default=DEFAULTS.resolution,
        metavar="R",
        help=f"local trajectory resolution r in metres (default {DEFAULTS.resolution:g})",
    )
    parser.add_argument(
        "--adjacency",
        type=int,
        choices=(4, 8),
        default=DEFAULTS.adjacency,
        help="cell adjacency: 8 with diagonals (the paper's Fig. 1b, default) or 4",
    )
    parser.add_argument(
        "--tolerance",
        type=non_negative,
        default=DEFAULTS.tolerance,
        metavar="M",
        help=f"area boundary tolerance in metres (default {DEFAULTS.tolerance:g})",
    )
    parser.add_argument(
        "--clearance",
        type=non_negative,
        default=0.0 if several else DEFAULT_CLEARANCE_M,
        metavar="M",
        help="grow every obstacle and shrink the area by M metres before planning (default "
        + ("0, the paper's)" if several else f"{DEFAULT_CLEARANCE_M:g})"),
    )
    parser.add_argument(
        "--min-pocket",
        type=non_negative,
        default=DEFAULTS.min_pocket,
        metavar="M2",
        help="smallest component of empty cells worth covering, in square metres (default "
        f"{DEFAULTS.min_pocket:g}: all that C_free reaches); smaller ones are listed as pockets",
    )
    parser.add_argument(
        "--grid-angle",
        type=angle_or_auto,
        default=0.0,
        metavar="DEG|auto",
        help="turn the grid's rows DEG degrees counter-clockwise from east, or auto: the angle "
        "with the fewest mixed cells (default 0, axis-aligned)",
    )
    if not several:  # compare tabulates the paper's cells; transects have no global walk
        parser.add_argument(
            "--coverage",
            choices=COVERAGES,
            default=MISSION_DEFAULTS.planning.coverage,
            help=f"coverage (default {MISSION_DEFAULTS.planning.coverage}): cells: the paper's "
            "global trajectory with a local trajectory in each empty cell; transects: lanes r "
            "apart across the whole free space after the clearance, each flown whole, joined by "
            "shortest paths inside it (--planner, --local and --min-pocket then do nothing: "
            "plan says so on stderr)",
        )
    add_obstacles_argument(parser)
    parser.add_argument(
        "--area-from-bounds",
        type=non_negative,
        metavar="M",
        help="area = bounding box of all inputs grown by M metres; every polygon an obstacle",
    )
    parser.add_argument(
        "--fix-geometry",
        action="store_true",
        help="repair invalid polygons with shapely's make_valid and report what changed",
    )


def _docs(registry: Mapping[str, Planner | Pattern]) -> str:
    """'name: first docstring line' of each entry, escaped for argparse's %-formatting."""
    return "; ".join(f"{k}: {v.doc}" for k, v in registry.items()).replace("%", "%%")


def name_value(text: str) -> tuple[str, str]:
    """argparse type: NAME=VALUE, split at the first '='."""
    name, eq, value = text.partition("=")
    if not (eq and name.strip() and value.strip()):
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name.strip(), value.strip()


def angle_or_auto(text: str) -> float | str:
    """argparse type: degrees (finite) or 'auto'."""
    try:
        return parse_grid_angle(text)
    except InputError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a finite number of degrees or 'auto'"
        ) from None


def planner_params(
    planners: list[str], pairs: list[tuple[str, str]]
) -> tuple[tuple[str, float], ...]:
    """--planner-param pairs as numbers. Each name must be a parameter of one of the chosen
    planners; the pipeline checks each value against the planner that takes it."""
    out = []
    for name, text in pairs:
        try:
            out.append((name, float(text)))  # the pipeline refuses NaN and infinity
        except ValueError:
            problem = "is not a number"
        else:
            if any(name in PLANNERS[p].params for p in planners):
                continue
            problem = f"is not a parameter of {' or '.join(planners)}"
        known = "; ".join(f"{p}: {PLANNERS[p].describe()}" for p in planners)
        raise InputError(f"--planner-param {name}={text}: {problem} (parameters: {known})")
    return tuple(out)


def _first(value: object) -> object:
    return value[0] if isinstance(value, list) else value


def read_scene(args: argparse.Namespace) -> Scene:
    """Read the scene the arguments name; repairs reported on stderr."""
    scene = load_scene(args.area, args.obstacles, args.area_from_bounds, args.fix_geometry)
    for line in scene.repairs:
        print(f"mission-gen: {line}", file=sys.stderr)
    return scene


def plan_options(args: argparse.Namespace) -> PlanOptions:
    """The PlanOptions (with lists of cell sizes or planners, the first of each)."""
    planners = args.planner if isinstance(args.planner, list) else [args.planner]
    params = planner_params(planners, args.planner_param)
    return PlanOptions(
        cell_size=float(_first(args.cell_size)),
        planner=str(_first(args.planner)),
        local=args.local,
        resolution=args.resolution,
        adjacency=args.adjacency,
        tolerance=args.tolerance,
        planner_params=params,
        min_pocket=args.min_pocket,
        backtrack=args.backtrack,
        coverage=getattr(args, "coverage", DEFAULTS.coverage),  # compare: the paper's cells
        mixed=args.mixed,
    )


def grid_angle_line(grid: Mapping[str, Any]) -> str | None:
    """The grid's angle when it is not axis-aligned or was searched (--grid-angle)."""
    search = grid.get("angle_search")
    if search:
        at_0 = search["mixed_at_0"]
        aligned = "no empty cell" if at_0 is None else f"{at_0} mixed cells"
        return (
            f"grid angle: {grid['angle_deg']:g} deg (auto, {search['candidates']} angles tried): "
            f"{search['mixed']} mixed cells against {aligned} axis-aligned"
        )
    return f"grid angle: {grid['angle_deg']:g} deg" if grid.get("angle_deg") else None


def load(args: argparse.Namespace) -> tuple[Scene, FittedFrame, Workspace, PlanOptions]:
    """The scene the arguments name, projected into the frame --grid-angle turns (auto: the
    fewest mixed cells over all the --cell-size values), and the PlanOptions."""
    scene = read_scene(args)
    options = plan_options(args)
    sizes = args.cell_size if isinstance(args.cell_size, list) else [args.cell_size]
    workspace = Workspace.from_scene(scene, scene.frame(), args.clearance)
    fitted = fitted_frame(scene, workspace, args.grid_angle, sizes, options.tolerance, progress)
    return scene, fitted, fitted.workspace, options

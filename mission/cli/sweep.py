"""`mission-gen sweep AREA.geojson --cell-size 10:60:5 ...`: plan every combination, tabulate.

Takes plan's planning options, but sweeps the cells mode unless --coverage transects (what it
varies shapes only that mode's plan); --cell-size, --resolution, --planner, --local and --seed take
lists or ranges A:B:S (B included when it falls on the grid) and every combination is one
plan_mission call (mission.sweep.run): here, in --jobs processes or on a Dask cluster
(--scheduler). Prints the table with the Pareto-optimal rows marked and the `plan` command line
of the shortest plan that reaches --target-share (mission.sweep.choose).
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

from geo.errors import InputError
from mission.cli.common import emit_report, finite, positive, progress_bar
from mission.cli.compare import text_table
from mission.cli.localize import add_radio_arguments
from mission.cli.planning_args import (
    DEFAULTS,
    MISSION_DEFAULTS,
    add_planning_arguments,
    plan_options,
    read_scene,
)
from mission.plan import MissionOptions
from mission.sweep.choose import DEFAULT_TARGET_SHARE, Recommendation, pareto, planned, recommend
from mission.sweep.run import DETERMINISTIC, Axes, Row, run_sweep
from planning.localize import LocalizeSettings
from planning.patterns import PATTERNS
from planning.pipeline import COVERAGES
from planning.routes import PLANNERS

MAX_VALUES = 1000  # values one range may expand to: a typo like 10:60:0.001 is refused
DEFAULT_CELL_SIZES = "20:60:10"
RADIO = LocalizeSettings()  # plan's radio model: the recommendation's figures assume it


def grid(kind: Callable[[str], float], what: str) -> Callable[[str], tuple[float, ...]]:
    """argparse type: one value, or A:B:S = A, A + S, ... up to B (included when on the grid);
    `kind` converts and checks A, B and a single value, `what` says what it accepts."""

    def values(text: str) -> tuple[float, ...]:
        parts = text.split(":")
        if len(parts) not in (1, 3):
            raise argparse.ArgumentTypeError(f"{text!r} is neither a value nor a range A:B:S")
        try:
            ends = [kind(p) for p in parts[:2]]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}") from None
        if len(parts) == 1:
            return (ends[0],)
        a, b = ends
        try:
            s = finite(parts[2])
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: the step S must be a number") from None
        if not s > 0 or (isinstance(a, int) and not s.is_integer()):
            step = "an integer" if isinstance(a, int) else "a number"
            raise argparse.ArgumentTypeError(f"{text!r}: the step S must be {step} > 0")
        if b < a:
            raise argparse.ArgumentTypeError(f"{text!r}: the end B is below the start A")
        count = math.floor((b - a) / s + 1e-9) + 1
        if count > MAX_VALUES:
            raise argparse.ArgumentTypeError(f"{text!r}: {count} values (at most {MAX_VALUES})")
        # rounded to 1e-9: 0.1 steps give 0.3, not 0.30000000000000004
        return tuple(type(a)(round(a + k * s, 9)) for k in range(count))

    return values


CELL_SIZES = grid(positive, "numbers > 0")  # also resolutions
SEEDS = grid(int, "integers")


def share(text: str) -> float:
    """argparse type: a share in (0, 1]."""
    value = positive(text)
    if value > 1:
        raise ValueError(text)
    return value


def jobs(text: str) -> int:
    """argparse type: a number of processes >= 1."""
    value = int(text)
    if value < 1:
        raise ValueError(text)
    return value


class _Flat(argparse.Action):
    """Values of several tokens, each a value or a range, as one list without repeats."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option: Any = None) -> None:
        setattr(namespace, self.dest, list(dict.fromkeys(v for vs in values for v in vs)))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # plan's planning options, then the swept ones in place of their single-valued versions
    parser.conflict_handler = "resolve"
    add_planning_arguments(parser)
    axes = parser.add_argument_group("swept (every combination is planned)")
    axes.add_argument(
        "--cell-size",
        type=CELL_SIZES,
        nargs="+",
        action=_Flat,
        default=list(CELL_SIZES(DEFAULT_CELL_SIZES)),
        metavar="L",
        help=f"cell sizes in metres, values or ranges A:B:S (default {DEFAULT_CELL_SIZES})",
    )
    axes.add_argument(
        "--resolution",
        type=CELL_SIZES,
        nargs="+",
        action=_Flat,
        default=[DEFAULTS.resolution],
        metavar="R",
        help=f"local trajectory resolutions in metres (default {DEFAULTS.resolution:g})",
    )
    axes.add_argument(
        "--planner",
        choices=list(PLANNERS),
        nargs="+",
        default=["greedy"],
        help="global planners (default greedy: reproducible; best's time-budgeted search is not)",
    )
    axes.add_argument(
        "--local",
        choices=list(PATTERNS),
        nargs="+",
        default=[DEFAULTS.local],
        help=f"local patterns (default {DEFAULTS.local})",
    )
    parser.add_argument_group("coverage").add_argument(  # a group takes "resolve"
        "--coverage",
        choices=COVERAGES,
        default="cells",
        help="coverage (default cells, unlike plan: cell sizes, planners and local patterns "
        "only shape the cells mode's plan); transects: as plan's default",
    )
    axes.add_argument(
        "--seed",
        type=SEEDS,
        nargs="+",
        action=_Flat,
        default=[RADIO.seed],
        metavar="S",
        help="seeds of the radio's range noise (default 0; matters with --range-noise)",
    )
    radio = parser.add_argument_group("radio (as `localize` measures it)")
    add_radio_arguments(radio, seed=False)
    out = parser.add_argument_group("run and output")
    out.add_argument(
        "--target-share",
        "--target",
        type=share,
        default=DEFAULT_TARGET_SHARE,
        metavar="S",
        help="recommend the shortest plan whose localizable share reaches S with every seed "
        f"(default {DEFAULT_TARGET_SHARE:g})",
    )
    where = out.add_mutually_exclusive_group()
    where.add_argument(
        "--jobs", type=jobs, default=1, metavar="N", help="plan in N processes (default 1)"
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="plan on this Dask scheduler, e.g. tcp://host:8786 (pip install 'mission-gen[dask]'"
        "; the workers need mission-gen too)",
    )
    out.add_argument(
        "--plot", metavar="FILE", help="draw length and share against cell size (.png, .svg)"
    )
    out.add_argument(
        "--json", action="store_true", help="rows, Pareto flags and the recommendation on stdout"
    )


def run(args: argparse.Namespace) -> int:
    if args.plot:
        from mission.sweep.plot import check_plot_path

        check_plot_path(args.plot)
    scene = read_scene(args)
    axes = Axes(
        tuple(args.cell_size),
        tuple(args.resolution),
        tuple(dict.fromkeys(args.planner)),
        tuple(dict.fromkeys(args.local)),
        tuple(args.seed),
    )
    radio = LocalizeSettings(range_m=args.range, range_noise_m=args.range_noise)
    base = MissionOptions(planning=plan_options(args), clearance=args.clearance, localization=radio)
    unrepeatable = [p for p in axes.planners if p not in DETERMINISTIC]
    if unrepeatable:
        print(
            f"mission-gen sweep: note: {', '.join(unrepeatable)}: fast-tsp's search is bounded by "
            "time and seeded at random, so these rows can differ from run to run",
            file=sys.stderr,
        )
    combinations = axes.combinations(scene, base)
    with progress_bar("sweep", total=len(combinations)) as bar:
        rows = run_sweep(combinations, args.jobs, args.scheduler, bar.update)
    if not any(planned(r) for r in rows):
        raise InputError(rows[0].problem or f"{scene.source}: no combination could be planned")
    front = pareto(rows)
    choice = recommend(rows, args.target_share)
    command = plan_command(args, choice.row) if choice.row else None
    if args.plot:
        from mission.sweep.plot import plot

        plot(rows, args.plot, f"{scene.source}: {len(rows)} combinations", args.target_share)
    if args.json:
        emit_report(report(scene.source, axes, rows, front, choice, command), True)
    else:
        print("\n".join(table(scene.source, rows, front)))
        print()
        print("\n".join(recommendation_lines(args, choice, command)))
    return 0


def plan_command(args: argparse.Namespace, row: Row) -> str:
    """The `plan` command line that builds the plan of `row` (the options that differ from
    plan's defaults, and the swept values)."""
    words = ["mission-gen", "plan", args.area, "--cell-size", f"{row.cell_size:g}"]
    words += ["--resolution", f"{row.resolution:g}", "--planner", row.planner]
    words += ["--local", row.local, "--coverage", args.coverage]  # plan's default differs
    chosen = {
        "--clearance": (args.clearance, MISSION_DEFAULTS.clearance),
        "--backtrack": (args.backtrack, MISSION_DEFAULTS.planning.backtrack),
        "--mixed": (args.mixed, MISSION_DEFAULTS.planning.mixed),
        "--adjacency": (args.adjacency, DEFAULTS.adjacency),
        "--tolerance": (args.tolerance, DEFAULTS.tolerance),
        "--min-pocket": (args.min_pocket, DEFAULTS.min_pocket),
        "--area-from-bounds": (args.area_from_bounds, None),
    }
    for flag, (value, default) in chosen.items():
        if value != default:
            words += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    own = PLANNERS[row.planner].params
    for name, value in args.planner_param:
        if name in own:
            words += ["--planner-param", f"{name}={value}"]
    for path in args.obstacles:
        words += ["--obstacles", path]
    if args.fix_geometry:
        words.append("--fix-geometry")
    return shlex.join(words)


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _num(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(source: str, rows: Sequence[Row], front: Sequence[bool]) -> list[str]:
    """The rows, Pareto-optimal ones marked *, then the combinations that could not be planned."""
    seeds = len({r.seed for r in rows}) > 1
    body = []
    for r, best in zip(rows, front):
        minutes = None if r.time_s is None else r.time_s / 60
        km = None if r.complete_length_m is None else r.complete_length_m / 1000
        body.append(
            ["*" if best else "", f"{r.cell_size:g} m", f"{r.resolution:g} m", r.planner, r.local]
            + ([str(r.seed)] if seeds else [])
            + [_num(km, ".2f"), _num(minutes, ".0f"), _num(r.sorties, "d")]
            + [_pct(r.localizable_share), _num(r.error_mean_m, ".2f")]
        )
    headers = ["", "cell", "r", "planner", "local"] + (["seed"] if seeds else [])
    headers += ["complete km", "flight min", "sorties", "localizable", "error m"]
    title = (
        f"Sweep of {source}: {len(rows)} combinations; * = Pareto-optimal (no other row is as "
        "short and localizes as much)"
    )
    problems = [
        f"cell {r.cell_size:g} m, r {r.resolution:g} m, {r.planner}, {r.local}: {r.problem}"
        for r in rows
        if r.problem
    ]
    return text_table(title, headers, body, left=0) + ([""] + problems if problems else [])


def recommendation_lines(
    args: argparse.Namespace, choice: Recommendation, command: str | None
) -> list[str]:
    """The recommended `plan` command line, or that no combination reaches the target."""
    target = _pct(choice.target_share)
    r = choice.row
    if r is None or command is None:
        return [
            f"No combination reaches a localizable share of {target} "
            f"(the best reaches {_pct(choice.best_share)}): try smaller cells or resolution."
        ]
    lines = [
        f"For a localizable share >= {target}: cell {r.cell_size:g} m, r {r.resolution:g} m, "
        f"{r.planner}, {r.local}: {_pct(r.localizable_share)} over a "
        f"{_num(r.complete_length_m, '.0f')} m complete trajectory in {r.sorties} sortie(s):",
        f"  {command}",
    ]
    if (args.range, args.range_noise) != (RADIO.range_m, RADIO.range_noise_m):
        lines.append(
            f"  (the share is for R = {args.range:g} m with {args.range_noise:g} m range "
            f"noise; plan's report measures R = {RADIO.range_m:g} m without noise)"
        )
    return lines


def report(
    source: str,
    axes: Axes,
    rows: Sequence[Row],
    front: Sequence[bool],
    choice: Recommendation,
    command: str | None,
) -> dict[str, Any]:
    """What --json prints."""
    return {
        "source": source,
        "axes": asdict(axes),
        "rows": [r.to_json() | {"pareto": bool(p)} for r, p in zip(rows, front)],
        "recommendation": {
            "target_share": choice.target_share,
            "best_share": choice.best_share,
            "row": choice.row.to_json() if choice.row else None,
            "command": command,
        },
    }

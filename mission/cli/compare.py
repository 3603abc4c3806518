"""`mission-gen compare`: the paper's Tables 1 and 2 for one area at several cell sizes.

All planners run on the same cells; the tables show the paper's units (eqs. 1-5, every move
counted as l) beside the true metres of the planned polylines; with --paper-reference (the
paper's own scenario, examples/paper_fig2.geojson) the paper's figures in brackets where the cell
size and planner are the paper's, never beside a user's own area. Any registered planner runs at any cell size; each
gets the --planner-param values it takes. Then the local patterns side by side, each built into
its mission as `plan` builds it: length, broadcasts and how well the beacons localize.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from mission.cli.common import emit_report, progress
from mission.cli.localize import add_radio_arguments
from mission.cli.planning_args import add_planning_arguments, grid_angle_line, load
from planning.patterns import PATTERNS, Pattern
from planning.pipeline import PlanOptions, decomposition, plan
from planning.routes import PLANNERS, Planner

if TYPE_CHECKING:
    from geo.scene import Scene
    from mission.report import PlanningReport
    from planning.localize import LocalizationReport

# Table 1: empty, mixed, full, localizable nodes; Table 2: complete length (m) per planner.
PAPER_TABLE1 = {50.0: (69, 30, 1, 199), 25.0: (314, 69, 17, 232), 20.0: (500, 92, 33, 243)}
PAPER_TABLE2 = {
    50.0: {"dfs": 46750, "greedy": 45700, "aca": 45200, "lower": 44800},
    25.0: {"dfs": 63275, "greedy": 62775, "aca": 63325, "lower": 62775},
    20.0: {"dfs": 74680, "greedy": 70480, "aca": 70820, "lower": 69980},
}
PAPER_RESOLUTION = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_planning_arguments(parser, several=True)
    parser.add_argument(
        "--json",
        action="store_true",
        help="a list of one report per (cell size, planner) on stdout",
    )
    parser.add_argument(
        "--paper-reference",
        action="store_true",
        help="the area is the paper's scenario: show the paper's Table 1-2 figures in brackets",
    )
    add_radio_arguments(parser)


def run(args: argparse.Namespace) -> int:
    scene, fitted, workspace, base = load(args)
    reports = []
    for cell_size in progress(args.cell_size, "cell sizes"):
        options = replace(base, cell_size=cell_size)
        cells = decomposition(workspace, options, scene.source)
        for planner in args.planner:
            chosen = _with_planner(options, planner)
            reports.append(
                fitted.with_grid_angle(plan(workspace, chosen, scene.source, cells).report)
            )
    if args.json:
        emit_report(reports, True)
    else:
        angle = grid_angle_line(reports[0]["grid"])
        if angle:
            print(angle.replace("mixed cells", "mixed cells over all cell sizes"))
        print(tables(reports, args.paper_reference))
        print()
        rows = pattern_rows(scene, args, base, fitted.frame.rotation)
        print("\n".join(pattern_table(rows)))
    return 0


def _with_planner(options: PlanOptions, planner: str) -> PlanOptions:
    """The options for one planner: the --planner-param values it takes."""
    own = tuple(kv for kv in options.planner_params if kv[0] in PLANNERS[planner].params)
    return replace(options, planner=planner, planner_params=own)


def pattern_rows(
    scene: Scene, args: argparse.Namespace, base: PlanOptions, grid_angle: float = 0.0
) -> list[PatternRow]:
    """Every registered local pattern at one cell size and planner (plan's defaults if chosen,
    else the first ones) and the resolution, built into its mission as `plan` builds it (with
    compare's clearance and grid angle, already chosen), and its localization."""
    from mission.plan import MissionOptions, plan_mission
    from planning.localize import LocalizeSettings

    def pick(chosen: list[Any], default: Any) -> Any:
        return default if default in chosen else chosen[0]

    radio = LocalizeSettings(range_m=args.range, range_noise_m=args.range_noise, seed=args.seed)
    size = pick(args.cell_size, PlanOptions().cell_size)
    planner = pick(args.planner, PlanOptions().planner)
    options = _with_planner(replace(base, cell_size=size), planner)
    rows = []
    for name in progress(PATTERNS, "local patterns"):
        chosen = MissionOptions(
            planning=replace(options, local=name),
            clearance=args.clearance,
            localization=radio,
            grid_angle=grid_angle,
        )
        report = plan_mission(scene, chosen).report
        assert report.localization is not None  # plan_mission always measures it
        rows.append(PatternRow(name, report.planning, report.mission.length_m,
                               report.mission.beacon.count, report.localization))  # fmt: skip
    return rows


@dataclass(frozen=True)
class PatternRow:
    """One local pattern's mission: what the pattern table prints."""

    local: str
    planning: PlanningReport
    mission_length_m: float
    broadcasts: int
    localization: LocalizationReport


def pattern_table(rows: list[PatternRow]) -> list[str]:
    """The local patterns side by side: lengths, broadcasts, localizable share, mean errors."""
    first, loc = rows[0].planning, rows[0].localization
    noise = loc.settings.range_noise_m

    def pct(share: float | None) -> str:
        return "-" if share is None else f"{100 * share:.1f} %"

    def metres(value: float | None) -> str:
        return "-" if value is None else f"{value:.2f}"

    table = [
        [
            _label(PATTERNS, r.local),
            f"{r.planning.complete_length_m:.0f}",
            f"{r.mission_length_m:.0f}",
            str(r.broadcasts),
            pct(r.localization.localizable_share),
            metres(r.localization.error.mean_m),
            metres(r.localization.centroid_error.mean_m),
        ]
        for r in rows
    ]
    who = f"{loc.useful} useful nodes" if loc.subject == "nodes" else (
        f"{loc.useful} samples of the free area {loc.sample_spacing_m:g} m apart"
    )  # fmt: skip
    title = (
        f"Local patterns at l = {first.cell_size_m:g} m, r = {first.resolution_m:g} m "
        f"({_label(PLANNERS, first.planner)}), each built into its mission: complete trajectory "
        f"and mission length, broadcasts, and over {who} at R = {loc.settings.range_m:g} m"
        + (f" with {noise:g} m range noise" if noise else "")
        + ": localizable share, mean multilateration and centroid error"
    )
    headers = ["pattern", "complete m", "mission m", "broadcasts", "localizable", "error m",
               "centroid m"]  # fmt: skip
    return text_table(title, headers, table, left=0)


def _paper(cell_size: float, resolution: float, reference: bool) -> dict[str, int] | None:
    """The paper's Table 2 row, if it applies (its scenario, its cell sizes, its r); its planners
    and "lower"."""
    return PAPER_TABLE2.get(cell_size) if reference and resolution == PAPER_RESOLUTION else None


def _paper_figure(
    cell_size: float, resolution: float, planner: str, reference: bool
) -> tuple[int, int] | None:
    """The paper's Table 2 length for this planner and its lower bound, where the paper has them."""
    row = _paper(cell_size, resolution, reference)
    return (row[planner], row["lower"]) if row and planner in row else None


def _label(registry: Mapping[str, Planner | Pattern], name: str) -> str:
    """The name tables print: the registry's label (a report may name an unregistered one)."""
    return registry[name].label if name in registry else name


def _planner(report: dict[str, Any]) -> str:
    """The planner's label and the parameters it ran with where they are not its defaults."""
    name, values = report["planner"], report["planner_params"]
    defaults = PLANNERS[name].params if name in PLANNERS else {}
    changed = ", ".join(f"{k}={v:g}" for k, v in values.items() if defaults.get(k) != v)
    return _label(PLANNERS, name) + (f" ({changed})" if changed else "")


def _pct(x: float, base: float) -> str:
    return f"{100.0 * (x - base) / base:.1f} %"


def _bracket(value: object | None) -> str:
    return "" if value is None else f"[{value}]"


def text_table(title: str, headers: list[str], rows: list[list[str]], left: int = 1) -> list[str]:
    """Columns as wide as their widest entry, right-aligned but for column `left`."""
    widths = [max(len(str(x)) for x in col) for col in zip(headers, *rows)]

    def line(cells: list[str]) -> str:
        return "  ".join(
            c.ljust(w) if k == left else c.rjust(w) for k, (c, w) in enumerate(zip(cells, widths))
        ).rstrip()

    return [title, line(headers)] + [line(r) for r in rows]


def _by_size(reports: list[dict[str, Any]]) -> dict[float, list[dict[str, Any]]]:
    groups: dict[float, list[dict[str, Any]]] = {}
    for r in reports:
        groups.setdefault(r["cell_size_m"], []).append(r)
    return groups


def table1(reports: list[dict[str, Any]], reference: bool = False) -> list[str]:
    nodes = reports[0]["nodes"]
    rows = []
    for size, (r, *_) in _by_size(reports).items():
        c, loc = r["cells"], r["nodes"]["localizable"]
        paper = PAPER_TABLE1.get(size, (None,) * 4) if reference else (None,) * 4
        share = f"{100.0 * loc / nodes['useful']:.1f} %" if nodes["useful"] else "-"
        counts = (c["empty"], c["mixed"], c["full"], loc)
        rows.append(
            [f"{size:g} m"] + [f"{v} {_bracket(p)}" for v, p in zip(counts, paper)] + [share]
        )
    title = (
        f"Table 1: cells and localizable nodes ({nodes['total']} nodes: {nodes['useful']} useful, "
        f"{nodes['useless']} useless)" + ("; [the paper's Table 1]" if reference else "")
    )
    return text_table(
        title, ["cell", "empty", "mixed", "full", "localizable", "of useful"], rows, left=0
    )


def table_global(reports: list[dict[str, Any]], reference: bool = False) -> list[str]:
    rows = []
    for size, group in _by_size(reports).items():
        for r in group:
            g = r["global"]
            fig = _paper_figure(size, r["resolution_m"], r["planner"], reference)
            paper_m = None if fig is None else round((fig[0] - fig[1]) / size)
            rows.append(
                [
                    f"{size:g} m",
                    _planner(r),
                    str(g["moves"]),
                    f"{g['backtracks']} {_bracket(paper_m)}",
                    f"{g['paper_length_m']:.0f}",
                    f"{g['length_m']:.1f}",
                ]
            )
        rows.append(
            [
                f"{size:g} m",
                "lower bound",
                "",
                "",
                f"{group[0]['global']['lower_bound_m']:.0f}",
                "(eq. 1)",
            ]
        )
    paper = " [the paper's, from its Table 2]" if reference else ""
    title = (
        f"Global trajectory: moves, backtracks m{paper}, eq. (2) length "
        "(every move = l) and the true centre-to-centre length"
    )
    return text_table(title, ["cell", "planner", "moves", "m", "eq. (2) m", "true m"], rows)


def table2(reports: list[dict[str, Any]], reference: bool = False) -> list[str]:
    res = reports[0]["resolution_m"]
    rows = []
    for size, group in _by_size(reports).items():
        paper = _paper(size, res, reference)
        lower = group[0]["complete"]["paper_lower_bound_m"]
        for r in group:
            c, fig = r["complete"], _paper_figure(size, res, r["planner"], reference)
            p, paper_excess = (None, None) if fig is None else (fig[0], _pct(*fig))
            rows.append(
                [
                    f"{size:g} m",
                    _planner(r),
                    f"{c['paper_length_m']:.0f} {_bracket(p)}",
                    f"{_pct(c['paper_length_m'], lower)} {_bracket(paper_excess)}",
                    f"{c['length_m']:.0f}",
                    f"{c['local_length_m']:.0f}",
                    f"{c['transit_length_m']:.0f}",
                    _pct(c["length_m"], lower),
                ]
            )
        rows.append(
            [
                f"{size:g} m",
                "lower bound",
                f"{lower:.0f} {_bracket(paper and paper['lower'])}",
                "(eq. 5)",
                "",
                "",
                "",
                "",
            ]
        )
    theirs = " [the paper's]" if reference else ""
    title = (
        f"Table 2: complete trajectory, {_label(PATTERNS, reports[0]['local'])} r = {res:g} m. "
        f"Paper's units: eq. (4) and its excess over eq. (5){theirs}; "
        "true metres: the planned polyline, its "
        "local (broadcast) and transit parts, and its excess over eq. (5)"
    )
    headers = [
        "cell",
        "planner",
        "eq. (4) m",
        "excess",
        "true m",
        "local m",
        "transit m",
        "vs eq. (5)",
    ]
    return text_table(title, headers, rows)


def shape_notes(reports: list[dict[str, Any]]) -> list[str]:
    """Where this area disagrees with the paper's finding that greedy backtracks no more than DFS."""
    notes = []
    for size, group in _by_size(reports).items():
        m = {r["planner"]: r["global"]["backtracks"] for r in group}
        if "greedy" in m and "dfs" in m and m["greedy"] > m["dfs"]:
            notes.append(
                f"note: at {size:g} m greedy backtracks more than DFS ({m['greedy']} vs {m['dfs']}); "
                "the paper found greedy <= DFS"
            )
    return notes


def tables(reports: list[dict[str, Any]], reference: bool = False) -> str:
    """The three tables as text (the paper's figures beside ours with `reference`), then where
    the area disagrees with the paper's findings."""
    notes = shape_notes(reports)
    body = table1(reports, reference) + [""] + table_global(reports, reference)
    body += [""] + table2(reports, reference)
    return "\n".join(body + ([""] + notes if notes else []))

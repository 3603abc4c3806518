"""Algorithm 4 end to end: workspace -> cells -> connectivity graph -> global walk -> complete
trajectory, with the report every command prints or writes as JSON."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geo.errors import InputError
from planning import metrics
from planning.cells import Grid, decompose, node_counts
from planning.components import join, select, subgraph
from planning.freepaths import free_paths
from planning.graph import ConnectivityGraph, build_graph
from planning.mixed import MIXED_MODES, extend
from planning.patterns import PATTERNS
from planning.routes import PLANNERS, Number
from planning.routes.shortest import shortest_backtracks
from planning.trajectory import Trajectory, complete_trajectory
from planning.transects import plan_transects
from planning.transits import default_home, entry
from planning.workspace import Workspace

BACKTRACKS = ("parent", "shortest")  # the paper's chain of parents; shortest paths in G
# cells: the paper's global walk with a local pattern per empty cell; transects: lanes r apart
# across all of C_free, each flown whole (planning.transects)
COVERAGES = ("cells", "transects")


@dataclass(frozen=True)
class PlanOptions:
    """What the user chooses: cell size l, planner and its parameters, local pattern and its
    resolution r, ... planner_params are (name, value) pairs, a later pair overriding an earlier
    one; every parameter not named keeps the planner's default (routes.PLANNERS[...].params)."""

    cell_size: float = 25.0
    planner: str = "best"  # the shortest walk we know; the paper's are dfs, greedy, aca
    local: str = "scan"
    resolution: float = 5.0
    adjacency: int = 8
    tolerance: float = 0.01
    planner_params: tuple[tuple[str, float], ...] = ()
    min_pocket: float = 0.0  # m^2: smaller components of empty cells are left out
    backtrack: str = "parent"  # the paper's chain of parents; "shortest": shortest paths in G
    coverage: str = "cells"  # one of COVERAGES
    mixed: str = "skip"  # the paper's; "cover": a clipped local trajectory in mixed cells too


@dataclass(frozen=True)
class Decomposition:
    """Cells and connectivity graph of one cell size, shared by every planner run on it."""

    grid: Grid
    graph: ConnectivityGraph
    timing_s: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanResult:
    """Everything later stages need: the cells, G, the flown walk, the polyline and the report."""

    grid: Grid
    graph: ConnectivityGraph
    walk: np.ndarray  # vertex indices, the flown global walk (components one after another)
    trajectory: Trajectory
    report: dict[str, Any]


def _check(options: PlanOptions, source: str) -> dict[str, Number]:
    """Refuse unknown names and bad values; the planner's parameter values for this plan."""
    names = (
        ("planner", options.planner, PLANNERS),
        ("local pattern", options.local, PATTERNS),
        ("backtrack", options.backtrack, BACKTRACKS),
        ("coverage", options.coverage, COVERAGES),
        ("mixed-cell mode", options.mixed, MIXED_MODES),
    )
    for what, name, known in names:
        if name not in known:
            raise InputError(f"{source}: unknown {what} {name!r} (one of {', '.join(known)})")
    if not options.resolution > 0:
        raise InputError(f"{source}: resolution {options.resolution} m must be > 0")
    try:
        return PLANNERS[options.planner].bind(options.planner_params)
    except ValueError as exc:
        raise InputError(f"{source}: {options.planner} planner: {exc}") from None


def start_vertex(
    graph: ConnectivityGraph, home: tuple[float, float] | None
) -> tuple[int | None, str]:
    """Where the global trajectory starts, and why: home's empty cell; else, when home lies in a
    mixed or full cell or off the cells, the empty cell nearest to it (ties: the nearer centre,
    then the lower cell id); without a home, None (the planner's own start)."""
    if home is None:
        return None, "planner"
    own = int(graph.vertex_of(graph.grid.cell_of(np.array(home)))[0])
    if own >= 0:
        return own, "home"
    offset = np.abs(graph.centres() - home)
    outside = np.maximum(offset - graph.grid.cell_size / 2, 0.0)
    order = np.lexsort((np.hypot(*offset.T), np.hypot(*outside.T)))  # vertices: by cell id
    return int(order[0]), "nearest to home"


def decomposition(workspace: Workspace, options: PlanOptions, source: str = "") -> Decomposition:
    """Cells and connectivity graph; refuses a cell size that leaves no empty cell."""
    source = source or workspace.source
    t0 = time.perf_counter()
    grid = decompose(workspace, options.cell_size, options.tolerance)
    t1 = time.perf_counter()
    graph = build_graph(grid, options.adjacency)
    t2 = time.perf_counter()
    if graph.n == 0:
        raise InputError(
            f"{source}: at {options.cell_size:g} m cells there is no empty cell; use smaller cells"
        )
    return Decomposition(grid, graph, {"decompose": t1 - t0, "graph": t2 - t1})


def plan(
    workspace: Workspace,
    options: PlanOptions,
    source: str = "",
    decomposed: Decomposition | None = None,
) -> PlanResult:
    """Plan one complete trajectory. Pass `decomposed` to reuse the cells of the same cell size."""
    source = source or workspace.source
    params = _check(options, source)
    d = decomposed or decomposition(workspace, options, source)
    grid, graph = d.grid, d.graph
    if options.coverage == "transects":
        return _plan_transects(workspace, options, d, source)
    timing = {"plan": 0.0, "complete": 0.0}
    planned, walk, trajectory, components, start_rule = _plan_components(
        workspace, options, params, graph, source, timing
    )
    t0 = time.perf_counter()
    trajectory, mixed = extend(options.mixed, workspace, grid, trajectory, options.resolution)
    timing["mixed"] = time.perf_counter() - t0
    report = {
        "source": source,
        "cell_size_m": grid.cell_size,
        "adjacency": graph.adjacency,
        "planner": options.planner,
        "planner_params": params,
        "backtrack": options.backtrack,
        "start": {"cell": int(graph.cells[walk[0]]), "rule": start_rule},
        "local": options.local,
        "resolution_m": options.resolution,
        "tolerance_m": options.tolerance,
        "cells": grid.counts(),
        "nodes": node_counts(workspace, grid),
        "coverage_mode": "cells",
        "mixed": mixed,
        "coverage": metrics.coverage_report(workspace, grid, trajectory),
        "components": components,
        "global": metrics.global_report(planned, walk),
        "complete": metrics.complete_report(planned, walk, trajectory, options.resolution),
        "grid": {"origin_local_m": list(grid.origin), "ncols": grid.ncols, "nrows": grid.nrows},
        "timing_s": {**d.timing_s, **timing},
    }
    return PlanResult(grid, planned, walk, trajectory, report)


def _plan_transects(
    ws: Workspace, options: PlanOptions, d: Decomposition, source: str
) -> PlanResult:
    """The transects coverage (planning.transects) in the report's shape: no global walk."""
    planned, trajectory, walk, section, pockets = plan_transects(ws, d.graph, options.resolution)
    legs = trajectory.leg_lengths
    report = {
        "source": source,
        "cell_size_m": d.grid.cell_size,
        "adjacency": d.graph.adjacency,
        "coverage_mode": "transects",
        "planner": "transects",
        "local": "transects",
        "resolution_m": options.resolution,
        "tolerance_m": options.tolerance,
        "cells": d.grid.counts(),
        "nodes": node_counts(ws, d.grid),
        "components": {
            "planned": planned.components()[0],
            "min_pocket_m2": 0.0,
            "join_length_m": 0.0,
            "pockets": [p.report() for p in pockets],
        },
        "transects": section,
        "complete": {
            "length_m": float(legs.sum()),
            "local_length_m": float(legs[trajectory.broadcast].sum()),
            "transit_length_m": float(legs[~trajectory.broadcast].sum()),
            "points": len(trajectory.points),
        },
        "grid": {
            "origin_local_m": list(d.grid.origin),
            "ncols": d.grid.ncols,
            "nrows": d.grid.nrows,
        },
        "timing_s": {**d.timing_s, "transects": section["seconds"]},
    }
    return PlanResult(d.grid, planned, walk, trajectory, report)


def _plan_components(
    ws: Workspace,
    options: PlanOptions,
    params: dict[str, Number],
    graph: ConnectivityGraph,
    source: str,
    timing: dict[str, float],
) -> tuple[ConnectivityGraph, np.ndarray, Trajectory, dict[str, Any], str]:
    """Plan each component worth covering and join them (planning.components): the planned
    graph (pockets left out), the walk on it, the complete trajectory, the report section and
    the start rule of the component flown first. Each component starts at its empty cell
    nearest the scene's home (start_vertex), or where the planner starts by default.
    Adds the planners' and the complete trajectories' seconds to `timing`."""
    count = graph.components()[0]
    home = np.asarray(ws.home or default_home(ws), dtype=float)
    if count == 1 and options.min_pocket <= graph.n * graph.grid.cell_size**2:
        keep, pockets, paths = [np.arange(graph.n)], [], None
    else:
        paths = free_paths(ws.free)
        v = entry(ws, graph, home)[0]
        keep, pockets = select(graph, paths, v, options.min_pocket)
    if not keep:
        raise InputError(
            f"{source}: at {options.cell_size:g} m cells no component of empty cells of at least "
            f"--min-pocket {options.min_pocket:g} m^2 can be reached from home through C_free"
        )
    whole = len(keep) == 1 and not pockets
    planned = graph if whole else subgraph(graph, np.sort(np.concatenate(keep)))
    walks, trajectories, rules = [], [], []
    for members in keep:
        sub = planned if planned.n == len(members) else subgraph(graph, members)
        start, rule = start_vertex(sub, ws.home)
        t0 = time.perf_counter()
        try:
            w = PLANNERS[options.planner](sub, start, **params)
            if options.backtrack == "shortest":
                w = shortest_backtracks(sub, w)
        except ValueError as exc:
            raise InputError(f"{source}: {options.planner} planner: {exc}") from None
        t1 = time.perf_counter()
        trajectories.append(
            complete_trajectory(sub, w, PATTERNS[options.local], options.resolution, ws.home)
        )
        rules.append(rule)
        timing["plan"] += t1 - t0
        timing["complete"] += time.perf_counter() - t1
        walks.append(planned.vertex_of(sub.cells[w]))
    if paths is None:
        trajectory, order = trajectories[0], [0]
    else:
        t0 = time.perf_counter()
        trajectory, order = join(trajectories, home, paths)
        timing["complete"] += time.perf_counter() - t0
    joins = float(trajectory.leg_lengths[~trajectory.broadcast].sum()) - sum(
        float(t.leg_lengths[~t.broadcast].sum()) for t in trajectories
    )
    report = {
        "planned": len(keep),
        "min_pocket_m2": options.min_pocket,
        "join_length_m": joins,
        "pockets": [p.report() for p in pockets],
    }
    walk = np.concatenate([walks[k] for k in order])
    return planned, walk, trajectory, report, rules[order[0]]

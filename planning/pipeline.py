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
from planning.graph import ConnectivityGraph, build_graph
from planning.patterns import PATTERNS
from planning.routes import PLANNERS, Number
from planning.routes.shortest import shortest_backtracks
from planning.trajectory import Trajectory, complete_trajectory
from planning.workspace import Workspace

BACKTRACKS = ("parent", "shortest")  # the paper's chain of parents; shortest paths in G


@dataclass(frozen=True)
class PlanOptions:
    """What the user chooses: cell size l, planner and its parameters, local pattern and its
    resolution r, ... planner_params are (name, value) pairs, a later pair overriding an earlier
    one; every parameter not named keeps the planner's default (routes.PLANNERS[...].params)."""

    cell_size: float = 25.0
    planner: str = "greedy"
    local: str = "scan"
    resolution: float = 5.0
    adjacency: int = 8
    tolerance: float = 0.01
    planner_params: tuple[tuple[str, float], ...] = ()
    backtrack: str = "parent"  # or "shortest": backtracks fly shortest paths in G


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
    walk: np.ndarray  # vertex indices, the flown global walk
    trajectory: Trajectory
    report: dict[str, Any]


def _check(options: PlanOptions, source: str) -> dict[str, Number]:
    """Refuse unknown names and bad values; the planner's parameter values for this plan."""
    if options.planner not in PLANNERS:
        raise InputError(
            f"{source}: unknown planner {options.planner!r} (one of {', '.join(PLANNERS)})"
        )
    if options.local not in PATTERNS:
        raise InputError(
            f"{source}: unknown local pattern {options.local!r} (one of {', '.join(PATTERNS)})"
        )
    if options.backtrack not in BACKTRACKS:
        raise InputError(
            f"{source}: unknown backtrack {options.backtrack!r} (one of {', '.join(BACKTRACKS)})"
        )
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
    """Cells and connectivity graph; refuses a graph the paper's planners cannot traverse."""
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
    graph.require_connected(source)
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
    start, start_rule = start_vertex(graph, workspace.home)
    t0 = time.perf_counter()
    try:
        walk = PLANNERS[options.planner](graph, start, **params)
        if options.backtrack == "shortest":
            walk = shortest_backtracks(graph, walk)
    except ValueError as exc:
        raise InputError(f"{source}: {options.planner} planner: {exc}") from None
    t1 = time.perf_counter()
    pattern = PATTERNS[options.local]
    trajectory = complete_trajectory(graph, walk, pattern, options.resolution, workspace.home)
    t2 = time.perf_counter()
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
        "global": metrics.global_report(graph, walk),
        "complete": metrics.complete_report(graph, walk, trajectory, options.resolution),
        "grid": {"origin_local_m": list(grid.origin), "ncols": grid.ncols, "nrows": grid.nrows},
        "timing_s": {**d.timing_s, "plan": t1 - t0, "complete": t2 - t1},
    }
    return PlanResult(grid, graph, walk, trajectory, report)

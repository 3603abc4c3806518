"""Every combination of the sweep's axes, each one plan_mission call, wherever it runs.

A combination is a small frozen dataclass that carries its Scene (a few kB pickled, so a Dask
worker on another machine needs no copy of the file) and the MissionOptions it varies; plan_row
is a top-level function so that process pools and Dask pickle it by name. Rows come back in the
order of the combinations, whatever order the workers finish in, so --jobs 1, --jobs N and a
Dask cluster print the same table (planners that are themselves deterministic: see DETERMINISTIC).
"""

from __future__ import annotations

import itertools
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from typing import Any

from geo.errors import InputError
from geo.scene import Scene
from mission.plan import MissionOptions, plan_mission
from planning.routes import PLANNERS

# best's fast-tsp search is bounded by wall-clock time and seeded at random inside fast-tsp (it
# takes no seed), so its tour can change from run to run and with the load; these cannot.
DETERMINISTIC = ("greedy", "dfs", "aca")
DASK_CONNECT_S = 20  # how long --scheduler waits for the scheduler to answer


@dataclass(frozen=True)
class Axes:
    """The values swept; every combination of them is planned."""

    cell_sizes: tuple[float, ...]
    resolutions: tuple[float, ...]
    planners: tuple[str, ...]
    locals: tuple[str, ...]
    seeds: tuple[int, ...]

    def combinations(self, scene: Scene, base: MissionOptions) -> list[Combination]:
        """Cell size slowest, seed fastest: the table reads as one block per cell size."""
        grid = itertools.product(
            self.cell_sizes, self.resolutions, self.planners, self.locals, self.seeds
        )
        return [Combination(scene, base, *values) for values in grid]


@dataclass(frozen=True)
class Combination:
    """One plan of the sweep: the base options with the swept values put in."""

    scene: Scene
    base: MissionOptions
    cell_size: float
    resolution: float
    planner: str
    local: str
    seed: int  # the radio model's (shadowing and range noise)

    def options(self) -> MissionOptions:
        """The base options with this combination's values; the planner gets the planner
        parameters it takes (as `compare` gives them)."""
        p = self.base.planning
        own = tuple(kv for kv in p.planner_params if kv[0] in PLANNERS[self.planner].params)
        planning = replace(
            p,
            cell_size=self.cell_size,
            resolution=self.resolution,
            planner=self.planner,
            local=self.local,
            planner_params=own,
        )
        localization = replace(self.base.localization, seed=self.seed)
        return replace(self.base, planning=planning, localization=localization)


@dataclass(frozen=True)
class Row:
    """One combination's figures; `problem` (and no figures) where it cannot be planned."""

    cell_size: float
    resolution: float
    planner: str
    local: str
    seed: int
    complete_length_m: float | None = None
    time_s: float | None = None  # the flight time of all sorties
    sorties: int | None = None
    localizable_share: float | None = None  # of the useful nodes (or area samples)
    error_mean_m: float | None = None  # multilateration, over the localizable nodes
    problem: str | None = None

    @property
    def key(self) -> tuple[float, float, str, str]:
        """The plan this row is of: every swept value but the radio seed."""
        return (self.cell_size, self.resolution, self.planner, self.local)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def plan_row(combination: Combination) -> Row:
    """Plan one combination (top level: pickled by name into worker processes)."""
    c = combination
    values = (c.cell_size, c.resolution, c.planner, c.local, c.seed)
    try:
        plan = plan_mission(c.scene, c.options())
    except InputError as exc:  # e.g. no empty cell at this size, or too many sorties
        return Row(*values, problem=str(exc))
    report = plan.report
    loc = report.localization
    assert loc is not None  # plan_mission always measures it
    return Row(
        *values,
        complete_length_m=report.planning.complete_length_m,
        time_s=report.mission.time_s,
        sorties=len(plan.sorties),
        localizable_share=loc.localizable_share,
        error_mean_m=loc.error.mean_m,
    )


def run_sweep(
    combinations: Sequence[Combination],
    jobs: int = 1,
    scheduler: str | None = None,
    done: Callable[[], object] = lambda: None,
) -> list[Row]:
    """Every combination's row, in their order: here (jobs 1), in `jobs` processes, or on the
    Dask scheduler at `scheduler`. `done` is called as each one finishes (a progress bar)."""
    if scheduler is not None:
        return _on_dask(combinations, scheduler, done)
    if jobs == 1:
        rows = []
        for c in combinations:
            rows.append(plan_row(c))
            done()
        return rows
    # spawn: fresh workers that inherit no threads or state of this process, like Dask's
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(jobs, mp_context=context) as pool:
        futures = {pool.submit(plan_row, c): k for k, c in enumerate(combinations)}
        return _collect(futures, as_completed(futures), done)


def _collect(futures: dict[Any, int], finished: Any, done: Callable[[], object]) -> list[Row]:
    """The rows of `futures` (future -> index) in index order, as `finished` yields them."""
    rows: list[Row | None] = [None] * len(futures)
    for future in finished:
        rows[futures[future]] = future.result()
        done()
    return [r for r in rows if r is not None]


def _on_dask(
    combinations: Sequence[Combination], address: str, done: Callable[[], object]
) -> list[Row]:
    """The sweep on an existing Dask cluster; its workers need mission-gen installed."""
    try:
        import distributed
    except ImportError:
        raise InputError(
            f"--scheduler {address}: needs Dask: pip install 'mission-gen[dask]'"
        ) from None
    from distributed.comm.addressing import parse_address, parse_host_port

    try:  # before a Client: one made of a bad address hangs in its __del__
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as exc:
        raise InputError(f"--scheduler {address}: not a scheduler address: {exc}") from None
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_S, set_as_default=False)
    except OSError as exc:  # refused or timed out
        raise InputError(f"--scheduler {address}: cannot connect: {exc}") from None
    with client:
        futures = client.map(plan_row, combinations, pure=False)
        index = {f: k for k, f in enumerate(futures)}
        return _collect(index, distributed.as_completed(futures, loop=client.loop), done)

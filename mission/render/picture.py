"""What a picture of a plan shows, in local metres: the layers `plan --map` draws and
`--format geojson` writes, taken once from the MissionPlan so the two can never disagree.

Backtracks are the moves of the global walk into a cell visited before (planning.metrics counts
them as moves beyond one per new cell); joins are the moves between components of G, flown
through C_free (planning.components), which are no edge of G. Nodes are coloured by the
localization the report gives (planning.localize, the same settings and virtual beacons), asked
again per node because the report keeps only the counts.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely

from geo.frame import LocalFrame
from mission.localize import plan_beacons
from planning.cells import EMPTY, FULL, MIXED
from planning.localize import LocalizeSettings, localize

if TYPE_CHECKING:
    from mission.plan import MissionPlan


@dataclass(frozen=True)
class FencePolygon:
    """One distinct geofence polygon of the plan and the sorties (from 1) that carry it."""

    vertices: np.ndarray  # (k, 2) local metres
    inclusion: bool
    sorties: tuple[int, ...]


@dataclass(frozen=True)
class Picture:
    """The layers of one plan; segments are (k, 2, 2) arrays of (start, end) points."""

    area: shapely.Geometry
    obstacles: np.ndarray  # shapely polygons, the scene's own
    clearance: shapely.Geometry  # the margin band: scene free space the planner keeps out of
    clearance_m: float
    fence: tuple[FencePolygon, ...]
    cells: dict[str, np.ndarray]  # "empty" / "mixed" / "full": (k, 4, 2) corners, anticlockwise
    edges: np.ndarray  # the connectivity graph, centre to centre
    walk: np.ndarray  # (m, 2) cell centres of the global trajectory, in flying order
    backtracks: np.ndarray  # bool per move of the walk: into a cell visited before
    joins: np.ndarray  # bool per move of the walk: between components, no edge of G
    complete: np.ndarray  # (N, 2) the complete trajectory
    broadcast: np.ndarray  # (N - 1,) bool: leg of a local trajectory
    paths: tuple[np.ndarray, ...]  # each sortie home to home
    beacons: np.ndarray  # (k, 2) virtual beacons, every sortie
    beacon_ids: np.ndarray  # (k, 2) each beacon's sortie (from 1) and index within it
    home: tuple[float, float]
    useless: np.ndarray  # (n - u, 2) the nodes off the scene's free space (in obstacles)
    useful: np.ndarray  # (u, 2) the others
    localized: np.ndarray  # (u,) bool

    @property
    def moves(self) -> np.ndarray:
        """The global trajectory's moves as segments, aligned with backtracks and joins."""
        return np.stack([self.walk[:-1], self.walk[1:]], axis=1)


def _corners(bounds: np.ndarray) -> np.ndarray:
    """(k, 4) xmin, ymin, xmax, ymax as (k, 4, 2) corners: south-west, south-east, ..."""
    b = bounds
    return np.stack([b[:, [0, 1]], b[:, [2, 1]], b[:, [2, 3]], b[:, [0, 3]]], axis=1)


def _walk_moves(plan: MissionPlan) -> tuple[np.ndarray, np.ndarray]:
    """Per move of the global walk: is it a backtrack, is it a join."""
    graph, walk = plan.result.graph, np.asarray(plan.result.walk, dtype=np.int64)
    first = np.full(graph.n, len(walk), dtype=np.int64)
    np.minimum.at(first, walk, np.arange(len(walk)))
    backtracks = first[walk[1:]] < np.arange(1, len(walk))
    sources = np.repeat(np.arange(graph.n), graph.degree)
    edge_keys = np.sort(sources * graph.n + graph.indices)
    keys = walk[:-1] * graph.n + walk[1:]
    pos = np.minimum(np.searchsorted(edge_keys, keys), max(len(edge_keys) - 1, 0))
    is_edge = (edge_keys[pos] == keys) if len(edge_keys) else np.zeros(len(keys), bool)
    return backtracks, ~is_edge


def _edges(plan: MissionPlan) -> np.ndarray:
    graph = plan.result.graph
    centres = graph.centres()
    sources = np.repeat(np.arange(graph.n), graph.degree)
    once = sources < graph.indices
    return np.stack([centres[sources[once]], centres[graph.indices[once]]], axis=1)


def _fence(plan: MissionPlan) -> tuple[FencePolygon, ...]:
    """Every distinct fence polygon of the sorties, in the frame (a plan whose fence does not fit
    one sortie's storage has a fence per sortie)."""
    sorties: dict[object, list[int]] = {}
    for k, s in enumerate(plan.sorties, start=1):
        for p in s.mission.fence:
            sorties.setdefault(p, []).append(k)
    out = []
    for p, ks in sorties.items():
        lat, lon = np.asarray(p.vertices, dtype=float).reshape(-1, 2).T
        xy = np.column_stack(plan.frame.to_local(lon, lat))
        out.append(FencePolygon(xy, p.inclusion, tuple(ks)))
    return tuple(out)


def _localized(plan: MissionPlan, beacons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The useful nodes and whether each is localized, as the report counts them."""
    ws = plan.workspace
    if not len(ws.nodes):
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    loc = plan.report.localization
    settings = loc.settings if loc is not None else LocalizeSettings()
    altitude = plan.report.mission.altitude_m
    nodes = localize(ws, plan_beacons([beacons], altitude), settings, per_node=True).per_node
    assert nodes is not None  # asked for
    return nodes.xy, nodes.localized


def picture(plan: MissionPlan) -> Picture:
    """The layers of `plan`, in the metres of plan.frame."""
    ws, grid = plan.workspace, plan.result.grid
    states = {"empty": EMPTY, "mixed": MIXED, "full": FULL}
    backtracks, joins = _walk_moves(plan)
    per_sortie = [np.asarray(s.beacons, dtype=float).reshape(-1, 2) for s in plan.sorties]
    beacons = np.vstack(per_sortie)
    counts = np.array([len(b) for b in per_sortie])
    sortie = np.repeat(np.arange(1, len(counts) + 1), counts)
    index = np.arange(len(beacons)) - np.repeat(np.cumsum(counts) - counts, counts)
    useful, localized = _localized(plan, beacons)
    home = ws.home if ws.home is not None else tuple(plan.sorties[0].path[0])
    return Picture(
        area=ws.area,
        obstacles=ws.obstacles,
        clearance=shapely.difference(ws.scene_free, ws.free),
        clearance_m=ws.clearance,
        fence=_fence(plan),
        cells={name: _corners(grid.bounds(grid.ids_with(s))) for name, s in states.items()},
        edges=_edges(plan),
        walk=plan.result.graph.centres()[plan.result.walk],
        backtracks=backtracks,
        joins=joins,
        complete=plan.trajectory.points,
        broadcast=plan.trajectory.broadcast,
        paths=tuple(np.asarray(s.path, dtype=float) for s in plan.sorties),
        beacons=beacons,
        beacon_ids=np.column_stack([sortie, index]),
        home=(float(home[0]), float(home[1])),
        useless=ws.nodes[~shapely.covers(ws.scene_free, shapely.points(ws.nodes))],
        useful=useful,
        localized=localized,
    )


def east_north(pic: Picture, frame: LocalFrame) -> Picture:
    """The same picture with x east and y north: a frame turned for --grid-angle has its axes
    along the grid, but a map is read north up."""
    if frame.rotation == 0.0:
        return pic

    def turn(value: Any) -> Any:
        if isinstance(value, shapely.Geometry) or (
            isinstance(value, np.ndarray) and value.dtype == object
        ):
            return shapely.transform(
                value, lambda xy: np.column_stack(frame.vector_to_east_north(*xy.T))
            )
        if isinstance(value, np.ndarray) and value.dtype.kind == "f" and value.shape[-1:] == (2,):
            x, y = frame.vector_to_east_north(value[..., 0], value[..., 1])
            return np.stack([x, y], axis=-1)
        if isinstance(value, FencePolygon):
            return replace(value, vertices=turn(value.vertices))
        if isinstance(value, dict):
            return {k: turn(v) for k, v in value.items()}
        if isinstance(value, tuple) and value and not isinstance(value[0], (int, float)):
            return tuple(turn(v) for v in value)
        if isinstance(value, tuple):  # home
            return tuple(float(c) for c in turn(np.array([value], dtype=float))[0])
        return value

    return replace(pic, **{f.name: turn(getattr(pic, f.name)) for f in fields(pic)})

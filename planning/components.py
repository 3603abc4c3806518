"""Components of the connectivity graph: which are planned, and how their trajectories join.

The paper assumes the empty cells are connected (its assumption 3); real street maps break that,
since a street narrower than a cell leaves no empty cell in it. C_free still connects most of the
pieces, so each component is planned on its own and the complete trajectories are joined, nearest
next, by the shortest path through C_free (planning.freepaths), flown with the beacon off. A
component C_free cannot reach from the start (an enclosed courtyard), or one smaller than
--min-pocket, is a pocket: left out and listed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.freepaths import FreePaths
from planning.graph import ConnectivityGraph
from planning.trajectory import Trajectory


@dataclass(frozen=True)
class Pocket:
    """A component left out of the plan: where it is (local metres) and why."""

    cells: int
    area_m2: float
    centroid: tuple[float, float]
    reason: str  # "unreachable" or "smaller than --min-pocket"

    def report(self) -> dict[str, Any]:
        return {
            "cells": self.cells,
            "area_m2": self.area_m2,
            "centroid_local_m": list(self.centroid),
            "reason": self.reason,
        }


def subgraph(graph: ConnectivityGraph, vertices: np.ndarray) -> ConnectivityGraph:
    """G restricted to the given vertices (increasing, so cell-id order and ties are kept)."""
    vertices = np.asarray(vertices, dtype=np.int64)
    m = graph.matrix[vertices][:, vertices].tocsr()
    m.sort_indices()
    return ConnectivityGraph(
        graph.grid,
        graph.adjacency,
        graph.cells[vertices],
        m.indptr.astype(np.int64),
        m.indices.astype(np.int64),
        m.data,
    )


def select(
    graph: ConnectivityGraph, paths: FreePaths, entry: int, min_pocket: float
) -> tuple[list[np.ndarray], list[Pocket]]:
    """The vertices of each component worth planning, and the pockets.

    A component is reachable if C_free has a path from the centre of vertex `entry` (where the
    beacon enters the area) to the centre of its lowest-id cell; entry's own component is, by
    its cells (each inside C_free), without a search.
    """
    count, labels = graph.components()
    order = np.argsort(labels, kind="stable")
    members = np.split(order, np.cumsum(np.bincount(labels, minlength=count))[:-1])
    centres = graph.centres()
    reached = np.arange(count) == labels[entry]
    others = np.flatnonzero(~reached)
    if len(others):
        reps = centres[[members[k][0] for k in others]]
        reached[others] = [p is not None for p in paths.paths(centres[entry], reps)]
    cell_area = graph.grid.cell_size**2
    keep, pockets = [], []
    for m, ok in zip(members, reached):
        area = len(m) * cell_area
        if ok and area >= min_pocket:
            keep.append(m)
            continue
        reason = "unreachable" if not ok else "smaller than --min-pocket"
        x, y = centres[m].mean(axis=0)
        pockets.append(Pocket(len(m), area, (float(x), float(y)), reason))
    return keep, pockets


def join(
    trajectories: list[Trajectory], start: np.ndarray, paths: FreePaths
) -> tuple[Trajectory, list[int]]:
    """One complete trajectory and the order it flies the given ones in: from `start`, the one
    that begins nearest comes next; consecutive ones are joined by the shortest C_free path,
    which does not broadcast. Joining points serve the cell the join leaves from."""
    left = list(range(len(trajectories)))
    here = np.asarray(start, dtype=float)
    pieces: list[Trajectory] = []
    order: list[int] = []
    while left:
        firsts = np.array([trajectories[k].points[0] for k in left])
        k = left.pop(int(np.argmin(np.hypot(*(firsts - here).T))))
        order.append(k)
        t = trajectories[k]
        if pieces:
            way = paths.path(here, t.points[0])
            if way is None:
                raise ValueError("C_free does not connect two components it was found to connect")
            inner = way[1:-1]
            cell = pieces[-1].cells[-1]
            pieces.append(
                Trajectory(
                    inner,
                    np.zeros(len(inner), bool),
                    np.full(len(inner), cell),
                    np.zeros((0, 3), np.int64),
                )
            )
        pieces.append(t)
        here = t.points[-1]
    return concatenate(pieces), order


def concatenate(pieces: list[Trajectory]) -> Trajectory:
    """Trajectories flown one after the other; the legs between them do not broadcast."""
    pieces = [p for p in pieces if len(p.points)]
    sizes = np.array([len(p.points) for p in pieces])
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    broadcast = []
    for k, p in enumerate(pieces):
        broadcast.append(p.broadcast[: max(len(p.points) - 1, 0)])
        if k + 1 < len(pieces):
            broadcast.append(np.zeros(1, bool))
    spans = [p.spans + np.array([0, s, s]) for p, s in zip(pieces, starts)]
    return Trajectory(
        points=np.concatenate([p.points for p in pieces]),
        broadcast=np.concatenate(broadcast),
        cells=np.concatenate([p.cells for p in pieces]),
        spans=np.concatenate(spans).astype(np.int64).reshape(-1, 3),
    )

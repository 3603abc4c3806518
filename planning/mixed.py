"""Mixed-cell coverage (`--mixed cover`): a local trajectory in the free part of each mixed cell.

The paper flies empty cells only, so the useful nodes in mixed cells (a quarter of them at 50 m
on its scenario) hear no beacon of their own cell. Here each mixed cell's free part (the cell box
within C_free, after the clearance) gets SCAN lanes on the same global lattice as the empty cells'
lanes (patterns/lanes.py), clipped to that part: every other pattern falls back to these clipped
SCAN lanes in mixed cells, since a hilbert curve or a circle cannot be cut into a free part and
stay one pattern. A free part holds the beacon when some clipped lane piece is at least
MIN_LANE_M long; smaller parts are skipped and counted.

Joining the graph: each covered mixed cell hangs off the planned empty cell whose centre is
nearest; right after that empty cell's local trajectory the beacon flies an excursion through its
mixed cells (nearest next) and goes on to where the walk went. Every leg that is not a lane
piece is straight only where C_free covers it, else the shortest path inside C_free
(planning.freepaths), so the whole trajectory keeps the clearance. Lane pieces are clipped to the
free part shrunk by INSET_M, so their ends lie strictly inside C_free and covers checks stay
exact. A free part in a component of C_free the planned trajectory never enters is unreached.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import shapely

from planning.cells import MIXED, Grid
from planning.components import concatenate
from planning.freepaths import FreePaths
from planning.patterns.lanes import offsets
from planning.trajectory import Trajectory
from planning.transits import segments_between
from planning.workspace import Workspace

MIXED_MODES = ("skip", "cover")  # the paper's; a clipped local trajectory in every mixed cell
# The free part is shrunk by this much before the lanes are clipped, and the ways between lane
# pieces keep as far inside C_free where they can: a multicopter turns within its acceptance
# radius of a waypoint (WPNAV_RADIUS, mission.fly.dynamics.VehicleParams), so a lane end on C_free's
# boundary would put its turn into the clearance.
INSET_M = 2.0
# A free part holds the beacon when one clipped lane piece is at least this long: a shorter
# piece is a sliver the vehicle would not fly as a lane (a waypoint pair closer than its
# acceptance radius).
MIN_LANE_M = 1.0
# Points of an excursion are served from (their ways home end at) one of this many nearest empty
# cells whose centre sees them.
SERVING = 8
# A way around an obstacle is first searched within this many cell sizes of its two ends.
WINDOW = 1.0


@dataclass(frozen=True)
class Lanes:
    """The clipped lane pieces of the mixed cells that hold the beacon."""

    cells: np.ndarray  # (k,) cell id of each piece, grouped by cell
    pieces: np.ndarray  # (k, 2, 2) each piece's two ends
    mixed: int  # mixed cells considered
    too_small: int  # mixed cells whose free part holds no lane piece of MIN_LANE_M


def free_parts(ws: Workspace, boxes: np.ndarray) -> np.ndarray:
    """The boxes within C_free: the planning area minus the grown obstacles that an STRtree
    finds on each box, one obstacle rank at a time (never a cell against all of C_free)."""
    parts = shapely.intersection(boxes, ws.planning_area)
    if len(ws.grown) == 0 or len(boxes) == 0:
        return parts
    c, o = shapely.STRtree(ws.grown).query(boxes, predicate="intersects")
    order = np.lexsort((o, c))
    c, o = c[order], o[order]
    rank = np.arange(len(c)) - np.searchsorted(c, c)  # k-th obstacle of its cell
    for k in range(int(rank.max(initial=-1)) + 1):
        sel = rank == k
        parts[c[sel]] = shapely.difference(parts[c[sel]], ws.grown[o[sel]])
    return parts


def _lane_lines(bounds: np.ndarray, parts: np.ndarray, r: float, origin: tuple, axis: int):
    """Lattice lanes along `axis` across each part's extent, spanning its cell; (index, line)."""
    extent = shapely.bounds(parts)
    lo, hi = (1, 3) if axis == 0 else (0, 2)  # offsets run across the lanes
    a, b = (0, 2) if axis == 0 else (1, 3)  # lanes run along
    owner, coords = [], []
    for k, (e, box) in enumerate(zip(extent.tolist(), bounds.tolist())):
        for v in offsets(e[lo], e[hi], r, origin[1 - axis]):
            ends = [(box[a], v), (box[b], v)] if axis == 0 else [(v, box[a]), (v, box[b])]
            owner.append(k)
            coords.append(ends)
    return np.array(owner, dtype=np.int64), shapely.linestrings(np.array(coords).reshape(-1, 2, 2))


def _clip(parts: np.ndarray, owner: np.ndarray, lines: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each lane clipped to its part: (part index, (k, 2, 2) ends) of the long enough pieces."""
    pieces, index = shapely.get_parts(shapely.intersection(lines, parts[owner]), return_index=True)
    keep = (shapely.get_type_id(pieces) == 1) & (shapely.length(pieces) >= MIN_LANE_M)
    pieces, index = pieces[keep], index[keep]
    first = shapely.get_point(pieces, 0)
    last = shapely.get_point(pieces, -1)
    ends = np.stack([shapely.get_coordinates(first), shapely.get_coordinates(last)], axis=1)
    return owner[index], ends.reshape(-1, 2, 2)


def mixed_lanes(ws: Workspace, grid: Grid, r: float) -> Lanes:
    """The lane pieces of every mixed cell, lanes along whichever axis cuts fewer pieces."""
    ids = grid.ids_with(MIXED)
    b = grid.bounds(ids)
    around = shapely.box(b[:, 0] - INSET_M, b[:, 1] - INSET_M, b[:, 2] + INSET_M, b[:, 3] + INSET_M)
    inner = shapely.buffer(free_parts(ws, around), -INSET_M, join_style="mitre")
    parts = shapely.intersection(inner, grid.boxes(ids))  # INSET_M off C_free's boundary only
    nonempty = np.flatnonzero(~shapely.is_empty(parts))
    bounds = grid.bounds(ids[nonempty])
    got, count = [], []
    for axis in (0, 1):
        owner, lines = _lane_lines(bounds, parts[nonempty], r, grid.origin, axis)
        got.append(_clip(parts[nonempty], owner, lines))
        pieces = np.bincount(got[-1][0], minlength=len(nonempty)).astype(float)
        count.append(np.where(pieces == 0, np.inf, pieces))  # an axis with no piece never wins
    along_y = np.flatnonzero(count[1] < count[0])
    mine = [~np.isin(got[0][0], along_y), np.isin(got[1][0], along_y)]
    owner = np.concatenate([g[0][m] for g, m in zip(got, mine)])
    ends = np.concatenate([g[1][m] for g, m in zip(got, mine)]).reshape(-1, 2, 2)
    order = np.argsort(owner, kind="stable")
    cells = ids[nonempty][owner[order]]
    return Lanes(cells, ends[order], len(ids), len(ids) - len(np.unique(cells)))


def _reached(ws: Workspace, traj: Trajectory, lanes: Lanes) -> np.ndarray:
    """(k,) bool: the piece lies in a component of C_free that the trajectory flies in."""
    comps = shapely.get_parts(ws.free)
    tree = shapely.STRtree(comps)
    span_pts = shapely.points(traj.points[traj.spans[:, 1]])
    flown = np.unique(tree.query(span_pts, predicate="intersects")[1])
    mids = shapely.points(lanes.pieces.mean(axis=1))
    p, c = tree.query(mids, predicate="intersects")
    ok = np.zeros(len(lanes.cells), dtype=bool)
    ok[p[np.isin(c, flown)]] = True
    return ok


class _Way:
    """Legs between two points kept inside C_free: straight where it covers them, else the
    shortest path through C_free near the two (a visibility graph of C_free within WINDOW cell
    sizes of them: far cheaper than the whole map's), else through all of C_free."""

    def __init__(self, ws: Workspace, paths: FreePaths, cell_size: float) -> None:
        self.free, self.paths, self.margin = ws.free, paths, WINDOW * cell_size
        self.inner = shapely.buffer(ws.free, -INSET_M, join_style="mitre")
        shapely.prepare(self.inner)

    def between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The inner points of a way a .. b ((0, 2) when straight), None if there is none."""
        if np.array_equal(a, b) or shapely.covers(self.free, shapely.linestrings([a, b])):
            return np.zeros((0, 2))
        ends = shapely.points([a, b])
        spaces = [self.inner] if shapely.covers(self.inner, ends).all() else []
        for space in [*spaces, self.free]:
            way = self._near(space, a, b)
            if way is not None:
                return way[1:-1]
        way = self.paths.path(a, b)
        return None if way is None else way[1:-1]

    def _near(self, space: shapely.Geometry, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """The shortest way a .. b through the part of `space` within the window around them."""
        lo, hi = np.minimum(a, b) - self.margin, np.maximum(a, b) + self.margin
        parts = shapely.get_parts(shapely.intersection(space, shapely.box(*lo, *hi)))
        mine = parts[shapely.dwithin(parts, shapely.points(a), 1e-6)]
        return FreePaths(mine[0]).path(a, b) if len(mine) else None


def _cell_pattern(pieces: np.ndarray, here: np.ndarray, way: _Way) -> np.ndarray | None:
    """A cell's lane pieces in boustrophedon order: from where the beacon is, the nearest end of
    a piece not yet flown, that piece, and so on; the connectors kept inside C_free."""
    left = list(range(len(pieces)))
    out: list[np.ndarray] = []
    while left:
        ends = pieces[left].reshape(-1, 2)
        k = int(np.argmin(np.hypot(*(ends - here).T)))
        piece = pieces[left.pop(k // 2)]
        piece = piece[::-1] if k % 2 else piece
        if out:
            inner = way.between(here, piece[0])
            if inner is None:
                return None
            out.append(inner)
        out.append(piece)
        here = piece[1]
    return np.concatenate(out)


def _piece(points: np.ndarray, cell: int, anchor: int, local: bool) -> Trajectory:
    """A trajectory piece: a covered mixed cell's local trajectory (broadcast, one span) or a
    transit; its points are served from the empty cell `anchor` (for the ways home)."""
    n = len(points)
    spans = np.array([[cell, 0, n - 1]]) if local else np.zeros((0, 3), np.int64)
    return Trajectory(points, np.full(max(n - 1, 0), local), np.full(n, anchor), spans)


def _slice(traj: Trajectory, a: int, b: int) -> Trajectory:
    """Points a .. b of a trajectory, with the spans that lie within them."""
    inside = (traj.spans[:, 1] >= a) & (traj.spans[:, 2] <= b)
    return Trajectory(
        traj.points[a : b + 1],
        traj.broadcast[a:b],
        traj.cells[a : b + 1],
        traj.spans[inside] - np.array([0, a, a]),
    )


@dataclass(frozen=True)
class Covered:
    """The complete trajectory with the mixed cells' excursions, and what they covered."""

    trajectory: Trajectory
    mixed: np.ndarray  # cell ids of the covered mixed cells, in flying order
    considered: int
    too_small: int
    unreached: int

    def report(self) -> dict[str, Any]:
        return {
            "mode": "cover",
            "covered": len(self.mixed),
            "skipped_too_small": self.too_small,
            "unreached": self.unreached,
            "min_lane_m": MIN_LANE_M,
        }


def _excursion(
    grid: Grid,
    targets: np.ndarray,
    lanes_of: list[np.ndarray],
    left: list[int],
    here: np.ndarray,
    way: _Way,
    anchor: int,
) -> tuple[list[Trajectory], np.ndarray]:
    """The mixed cells `left` (indices into targets) flown nearest next from `here`: transit and
    local trajectory pieces, and where the beacon ends. A cell no way reaches is left out."""
    trip: list[Trajectory] = []
    while left:
        centres = grid.centres(targets[left])
        t = left.pop(int(np.argmin(np.hypot(*(centres - here).T))))
        local = _cell_pattern(lanes_of[t], here, way)
        inner = None if local is None else way.between(here, local[0])
        if local is None or inner is None:
            continue
        trip += [_piece(inner, anchor, anchor, False), _piece(local, int(targets[t]), anchor, True)]
        here = local[-1]
    return trip, here


def cover(ws: Workspace, grid: Grid, traj: Trajectory, r: float, paths: FreePaths) -> Covered:
    """The complete trajectory `traj` with an excursion through the covered mixed cells after
    the local trajectory of the empty cell each hangs off (see the module docstring)."""
    from scipy.spatial import cKDTree  # here, not at import: scipy costs start-up

    lanes = mixed_lanes(ws, grid, r)
    reached = _reached(ws, traj, lanes) if len(lanes.cells) else np.zeros(0, bool)
    cells = np.unique(lanes.cells)
    unreached_cells = np.setdiff1d(cells, lanes.cells[reached])
    pieces, owners = lanes.pieces[reached], lanes.cells[reached]
    targets = np.unique(owners)
    if not len(targets):
        return Covered(traj, targets, lanes.mixed, lanes.too_small, len(unreached_cells))
    anchors = cKDTree(grid.centres(traj.spans[:, 0])).query(grid.centres(targets))[1]
    by_anchor = np.argsort(anchors, kind="stable")
    groups = np.split(by_anchor, np.cumsum(np.bincount(anchors, minlength=len(traj.spans)))[:-1])
    lanes_of = np.split(pieces, np.searchsorted(owners, targets)[1:])
    way = _Way(ws, paths, grid.cell_size)
    out: list[Trajectory] = []
    done: list[int] = []
    lost = cut = 0
    for j, members in enumerate(groups):
        if not len(members):
            continue
        cell, _, end = traj.spans[j].tolist()
        out.append(_slice(traj, cut, end))
        cut = end + 1
        trip, here = _excursion(grid, targets, lanes_of, list(members), traj.points[end], way, cell)
        done += [int(p.spans[0, 0]) for p in trip if len(p.spans)]
        lost += len(members) - sum(len(p.spans) for p in trip)
        if cut < len(traj.points):
            back = way.between(here, traj.points[cut])
            if back is None:  # fly the excursion back the way it came, beacon off
                flown = [traj.points[end : end + 1]] + [p.points for p in trip]
                back = np.concatenate(flown)[::-1]
            trip.append(_piece(back, cell, cell, False))
        out += trip
    if cut < len(traj.points):
        out.append(_slice(traj, cut, len(traj.points) - 1))
    covered = concatenate(out)
    covered = replace(covered, cells=_served_from(ws, grid, covered, traj.spans[:, 0]))
    return Covered(
        covered, np.array(done, np.int64), lanes.mixed, lanes.too_small, len(unreached_cells) + lost
    )


def _served_from(ws: Workspace, grid: Grid, traj: Trajectory, empty: np.ndarray) -> np.ndarray:
    """The cells each point is served from, each point that its cell's centre does not see in
    C_free moved to one of the SERVING nearest empty cells (`empty`, planned) whose centre does:
    a way home then ends with a straight leg, not a search of all of C_free per point."""
    from scipy.spatial import cKDTree  # here, not at import: scipy costs start-up

    cells = traj.cells.copy()
    blind = np.flatnonzero(
        ~shapely.covers(ws.free, segments_between(grid.centres(cells), traj.points))
    )
    if not len(blind):
        return cells
    centres = grid.centres(empty)
    k = min(SERVING, len(empty))
    near = cKDTree(centres).query(traj.points[blind], k=k)[1].reshape(len(blind), k)
    for j in range(k):
        lines = segments_between(centres[near[:, j]], traj.points[blind])
        seen = shapely.covers(ws.free, lines)
        cells[blind[seen]] = empty[near[seen, j]]
        blind, near = blind[~seen], near[~seen]
    return cells


def extend(
    mode: str, ws: Workspace, grid: Grid, traj: Trajectory, r: float
) -> tuple[Trajectory, dict[str, Any]]:
    """The complete trajectory for `--mixed mode` and the report's "mixed" section."""
    if mode == "skip":
        return traj, {"mode": "skip"}
    from planning.freepaths import free_paths

    covered = cover(ws, grid, traj, r, free_paths(ws.free))
    return covered.trajectory, covered.report()

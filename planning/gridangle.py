"""The grid angle that fits the field: fewest mixed cells (--grid-angle auto).

An axis-aligned grid over a field drawn at an angle cuts every border and every building
obliquely, so a row of cells along each edge is mixed. The search turns the workspace (metric
geometry, about the frame's origin) by candidate angles and decomposes each: the orientations of
the longest edges of the area and obstacles (and of their minimum rotated rectangles), a coarse
scan every COARSE_STEP degrees, then a finer look around the best. Each candidate is one
vectorized decomposition, so the search costs a few dozen of them whatever the field.
The chosen angle then becomes the frame's rotation (geo.frame.LocalFrame), so the plan is made
in a frame whose x axis runs along the field and goes back to lon/lat unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import affinity

from geo.errors import InputError
from geo.frame import LocalFrame
from geo.scene import Scene
from planning.cells import decompose
from planning.workspace import Workspace

COARSE_STEP = 5.0  # degrees between the scanned angles
EDGE_BINS = 8  # the most edge length-weighted orientations tried
BIN_DEG = 0.5  # edges closer than this in orientation count as one direction
REFINE_STEPS = (2.5, 1.25, 0.5)  # degrees either side of the best so far, one after another
DIGITS = 2  # angles are kept to 0.01 degree (ties and reports are then reproducible)


@dataclass(frozen=True)
class AngleChoice:
    """The search's outcome: the angle and how the mixed cells compare with an axis-aligned grid."""

    angle_deg: float
    candidates: int  # distinct angles decomposed
    mixed_at_zero: int | None  # None: the axis-aligned grid has no empty cell
    empty_at_zero: int
    mixed: int | None  # at angle_deg
    empty: int

    def to_json(self) -> dict[str, Any]:
        return {
            "candidates": self.candidates,
            "mixed_at_0": self.mixed_at_zero,
            "empty_at_0": self.empty_at_zero,
            "mixed": self.mixed,
            "empty": self.empty,
        }


def parse_grid_angle(value: float | str) -> float | str:
    """A grid angle option: 'auto' or a finite number of degrees (InputError otherwise)."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return "auto"
    try:
        angle = float(value)
    except (TypeError, ValueError):
        angle = math.nan
    if not math.isfinite(angle):
        raise InputError(f"grid_angle {value!r}: expected degrees (a finite number) or 'auto'")
    return angle


def rotated(ws: Workspace, angle_deg: float) -> Workspace:
    """The workspace as seen from a frame turned angle_deg counter-clockwise about the origin."""
    if angle_deg == 0.0:
        return ws

    def turn(g: shapely.Geometry) -> shapely.Geometry:
        return affinity.rotate(g, -angle_deg, origin=(0.0, 0.0))

    a = math.radians(-angle_deg)
    rot = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    home = None if ws.home is None else tuple(float(v) for v in np.asarray(ws.home) @ rot)
    obstacles = np.array([turn(o) for o in ws.obstacles], dtype=object)
    return Workspace(turn(ws.area), obstacles, ws.nodes @ rot, home, ws.source, ws.clearance)


def _edge_angles(geoms: Sequence[shapely.Geometry]) -> np.ndarray:
    """The EDGE_BINS orientations (mod 90) with the most boundary length along them."""
    rings = shapely.get_exterior_ring(
        shapely.get_parts(np.asarray([*geoms, *shapely.oriented_envelope(geoms)], dtype=object))
    )
    coords, index = shapely.get_coordinates(rings, return_index=True)
    same = index[1:] == index[:-1]
    d = np.diff(coords, axis=0)[same]
    length = np.hypot(d[:, 0], d[:, 1])
    orient = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 90.0
    bins = np.floor(orient / BIN_DEG).astype(np.int64)
    weight = np.bincount(bins, weights=length, minlength=int(90 / BIN_DEG))
    top = np.argsort(-weight, kind="stable")[:EDGE_BINS]
    top = top[weight[top] > 0]
    # the length-weighted mean orientation inside each chosen bin
    sums = np.bincount(bins, weights=length * orient, minlength=len(weight))
    return sums[top] / weight[top]


def _norm(angle: float) -> float:
    return float(round(angle % 90.0, DIGITS) % 90.0)


# Wraps a long loop (items, description, total), e.g. mission.cli.common.progress: a bar.
Progress = Callable[[Iterable[float], str, int], Iterable[float]]


def choose_angle(
    ws: Workspace,
    cell_sizes: Sequence[float],
    tolerance: float,
    progress: Progress | None = None,
) -> AngleChoice:
    """The angle in [0, 90) with the fewest mixed cells summed over cell_sizes (ties: more empty
    cells, then the smaller angle); angles whose grid has no empty cell are never chosen."""
    scores: dict[float, tuple[float, int, float]] = {}  # angle -> (mixed, -empty, angle)

    def score(angle: float) -> tuple[float, int, float]:
        a = _norm(angle)
        if a not in scores:
            turned = rotated(ws, a)
            try:
                counts = [decompose(turned, size, tolerance).counts() for size in cell_sizes]
            except InputError:  # e.g. a strip narrower than a cell at this angle
                counts = []
            mixed = sum(c["mixed"] for c in counts)
            empty = sum(c["empty"] for c in counts)
            scores[a] = (mixed if empty else math.inf, -empty, a)
        return scores[a]

    base = score(0.0)
    first = [*np.arange(0.0, 90.0, COARSE_STEP), *_edge_angles([ws.area, *ws.obstacles])]

    def candidates() -> Iterator[float]:
        yield from first
        for step in REFINE_STEPS:  # about the best so far, both sides fixed before either runs
            a = min(scores.values())[2]
            yield from (a - step, a + step)

    total = len(first) + 2 * len(REFINE_STEPS)
    for angle in progress(candidates(), "grid angles", total) if progress else candidates():
        score(angle)
    best = min(scores.values())
    if best[0] == math.inf:  # no angle leaves an empty cell: the real run says why
        best = base
    mixed, empty, angle = best
    return AngleChoice(angle, len(scores), _count(base[0]), -base[1], _count(mixed), -empty)


def _count(mixed: float) -> int | None:
    """A mixed-cell count, None where the grid has no empty cell (it cannot be planned)."""
    return None if mixed == math.inf else int(mixed)


@dataclass(frozen=True)
class FittedFrame:
    """The frame the plan is made in, the scene in it, and the search that chose it (if any)."""

    frame: LocalFrame
    workspace: Workspace
    choice: AngleChoice | None = None

    def with_grid_angle(self, report: dict[str, Any]) -> dict[str, Any]:
        """A pipeline report whose "grid" section has the angle, and the search if there was one
        (its origin is in this frame's metres)."""
        grid: dict[str, Any] = {**report["grid"], "angle_deg": self.frame.rotation}
        if self.choice is not None:
            grid["angle_search"] = self.choice.to_json()
        return {**report, "grid": grid}


def fitted_frame(
    scene: Scene,
    workspace: Workspace,
    grid_angle: float | str,
    cell_sizes: Sequence[float],
    tolerance: float,
    progress: Progress | None = None,
) -> FittedFrame:
    """The scene's frame turned by grid_angle (degrees, or 'auto': choose_angle over the cell
    sizes) with the scene projected into it; `workspace` is the scene in scene.frame()."""
    angle = parse_grid_angle(grid_angle)
    choice = None
    if angle == "auto":
        choice = choose_angle(workspace, cell_sizes, tolerance, progress)
        angle = choice.angle_deg
    if angle == 0.0:
        return FittedFrame(scene.frame(), workspace, choice)
    frame = scene.frame(float(angle))
    return FittedFrame(frame, Workspace.from_scene(scene, frame, workspace.clearance), choice)

"""The size of a plan before it is made: cells, memory, complete-trajectory points and length.

Why: a grid is built over the area's bounding box, so a large area or a small cell size asks for
more cells than memory holds, and a small resolution r asks for more local-trajectory points than
any mission store or planner loop can take; planning would run for minutes and then fail (or
never end). These figures cost a few multiplications, so the limits are checked before any cell
is made. Metres only: the mission-side figures (items, flight time, sorties) are mission.plan's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from geo.errors import InputError

# Peak memory per cell of the grid: shapely boxes, states, the connectivity graph. Measured:
# `mission-gen plan` of a 1 km square at 2 m cells (247,009 cells) peaked at 456 MB resident,
# about 150 MB of which are the imported libraries (/usr/bin/time -v).
BYTES_PER_CELL = 1300.0
BYTES_PER_POINT = 200.0  # a complete-trajectory vertex: coordinates, cell, flags, Python lists
DEFAULT_MAX_CELLS = 2e6  # about 2.6 GB at BYTES_PER_CELL
# Complete-trajectory vertices (and distance-mode broadcasts, mission.plan). Measured with
# /usr/bin/time -v on a loaded 2-core machine: a 4 km square at 5 m cells (1.3e6 vertices, 39
# sorties) plans in 74 s and 1.0 GB; the paper's scene at r = 0.01 m with --beacon none (1.9e6)
# in 61 s and 0.76 GB. Not raised for 10^6 cells: bench/planning.py's 10 km square at 10 m
# cells (3.9e6 vertices, limit raised to 1e7) was past 3.4 GB resident while fencing its sorties.
DEFAULT_MAX_POINTS = 2e6
# The boundary tolerance is for the few centimetres a surveyed boundary is off, never a cell's.
MAX_TOLERANCE_FRACTION = 0.1


@dataclass(frozen=True)
class SizeLimits:
    """What one plan may ask for; errors name the field as `size.<field>`."""

    max_cells: float = DEFAULT_MAX_CELLS
    max_points: float = DEFAULT_MAX_POINTS

    def check(self) -> None:
        for name in ("max_cells", "max_points"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 1):
                raise InputError(f"size.{name} {value}: must be a finite number >= 1")


@dataclass(frozen=True)
class SizeEstimate:
    """The figures of a plan computed from the area's size and the options alone."""

    cell_size: float
    resolution: float
    cells: float  # of the grid over the bounding box
    empty_cells: float  # the free area's share of them
    memory_bytes: float
    points: float  # complete-trajectory vertices: 2 per SCAN lane, ceil(l / r) lanes per cell
    length_m: (
        float  # the local trajectories' length: l^2 / r + l per empty cell (planning.patterns.scan)
    )


def estimate(
    width: float,
    height: float,
    free_area: float,
    cell_size: float,
    resolution: float,
    tolerance: float = 0.0,
) -> SizeEstimate:
    """The size of a plan of a `width` x `height` m bounding box holding `free_area` m^2 of C_free
    (the grid of planning.cells.decompose: the boundary tolerance spares a sliver of a cell)."""
    # floats: 1e-300 m cells give inf, no error
    cols, rows = (width - tolerance) / cell_size, (height - tolerance) / cell_size
    cells = math.inf
    if math.isfinite(cols * rows):
        cells = float(max(math.ceil(cols), 1)) * float(max(math.ceil(rows), 1))
    share = min(free_area / (width * height), 1.0) if width * height > 0 else 1.0
    empty = cells * share
    lanes = cell_size / resolution
    lanes = math.ceil(lanes - 1e-9) if math.isfinite(lanes) else math.inf
    points = empty * 2 * max(lanes, 1)
    length = empty * (cell_size * cell_size / resolution + cell_size)
    memory = cells * BYTES_PER_CELL + points * BYTES_PER_POINT
    return SizeEstimate(cell_size, resolution, cells, empty, memory, points, length)


def sci(value: float) -> str:
    """441, 1e8, 2.5e6: the short scientific notation of the messages."""
    if not (math.isfinite(value) and value >= 1e5):
        return f"{value:.0f}"
    mantissa, exponent = f"{value:.1e}".replace(".0e", "e").split("e")
    return f"{mantissa}e{int(exponent)}"


def check_size(est: SizeEstimate, limits: SizeLimits, source: str) -> None:
    """Refuse a plan above the limits, saying the estimate and what to change."""
    gb = est.memory_bytes / 1e9
    if est.cells > limits.max_cells:
        raise InputError(
            f"{source}: {sci(est.cells)} cells at {est.cell_size:g} m, about {gb:.3g} GB "
            f"(limit {sci(limits.max_cells)}, size.max_cells); use larger cells or raise the limit"
        )
    if est.points > limits.max_points:
        raise InputError(
            f"{source}: about {sci(est.points)} trajectory points ({est.length_m / 1000:.3g} km) "
            f"at resolution {est.resolution:g} m with {est.cell_size:g} m cells (limit "
            f"{sci(limits.max_points)}, size.max_points); use a larger resolution or raise the limit"
        )


def check_tolerance(tolerance: float, cell_size: float, source: str) -> None:
    """A boundary tolerance that is a good part of a cell would call cells outside the area inside."""
    if tolerance > MAX_TOLERANCE_FRACTION * cell_size:
        raise InputError(
            f"{source}: tolerance {tolerance:g} m is more than {MAX_TOLERANCE_FRACTION:g} of the "
            f"{cell_size:g} m cell size; it is for centimetres of boundary error"
        )

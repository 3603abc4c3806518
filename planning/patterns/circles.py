"""CIRCLES (the paper's ref. [17]): concentric circles about the cell's centre, r apart.

The outermost circle passes r/2 inside the cell's corners (radius D - r/2, D the centre-corner
distance) and each further circle is r smaller, down to the centre point, so every point of the
cell is within r/2 of a circle along its ray from the centre (r/2 + r/10 of the sampled path).
A circle larger than the cell follows the cell's edges where it would leave it (the boundary of
circle and cell together, a convex ring, so every chord stays inside). Circles are sampled as
points with at most r/10 chord error, the corners and edge crossings included.

The beacon flies every other circle inwards, each a full turn from the angle facing the previous
cell, goes on along the innermost of them to the angle facing the next cell, and flies the
others outwards, each a full turn from that angle: it enters on the outermost circle at the side
facing the previous cell and leaves on the second one (within 3r/2 of the side facing the next
cell), or the other way round, whichever transits less (ends.py).
Length: at most pi (D + r/2)^2 / r + 2D + 4 pi r, about pi/2 l^2/r for a square cell.
"""

from __future__ import annotations

import math
from functools import lru_cache, partial

import numpy as np

from planning.patterns.ends import cheapest, detour

Point = tuple[float, float]
CHORD_ERROR = 0.1  # of r: the largest gap between a sampled arc and the true one


def radii(half_w: float, half_h: float, r: float) -> list[float]:
    """Circle radii, outermost first, r apart; 0 (the centre point) closes a gap over r/2."""
    if not r > 0:
        raise ValueError(f"resolution {r} m must be > 0")
    outer = math.hypot(half_w, half_h) - r / 2
    out = [outer - k * r for k in range(int(outer // r) + 1)] if outer > 0 else [0.0]
    if out[-1] > r / 2 + 1e-9 * r:
        out.append(0.0)
    return out


def ring(half_w: float, half_h: float, radius: float, r: float) -> np.ndarray:
    """(m, 2) one closed ring about (0, 0), counter-clockwise from angle 0, not repeating its
    first point: the circle cut by the cell's edges."""
    if radius <= 0:
        return np.zeros((1, 2))
    e = CHORD_ERROR * r
    step = 2 * math.acos(1 - e / radius) if e < radius else math.pi / 2
    angles = [np.linspace(0, 2 * math.pi, max(4, math.ceil(2 * math.pi / step)), endpoint=False)]
    corner = math.atan2(half_h, half_w)
    breaks = [corner, math.pi - corner]
    if radius > half_w:
        breaks.append(math.acos(half_w / radius))
        breaks.append(math.pi - math.acos(half_w / radius))
    if radius > half_h:
        breaks.append(math.asin(half_h / radius))
        breaks.append(math.pi - math.asin(half_h / radius))
    angles.append(np.array(breaks))
    angles.append(-np.array(breaks))
    theta = np.unique(np.round(np.mod(np.concatenate(angles), 2 * math.pi), 12))
    c, s = np.cos(theta), np.sin(theta)
    with np.errstate(divide="ignore"):
        rho = np.minimum(radius, np.minimum(half_w / np.abs(c), half_h / np.abs(s)))
    xy = np.column_stack([rho * c, rho * s])
    return np.clip(xy, (-half_w, -half_h), (half_w, half_h))


@lru_cache(maxsize=64)
def rings(half_w: float, half_h: float, r: float) -> tuple[np.ndarray, ...]:
    """Every ring of a cell shape, outermost first (shared by all cells of that shape)."""
    return tuple(ring(half_w, half_h, R, r) for R in radii(half_w, half_h, r))


def nearest(xy: np.ndarray, angle: float) -> int:
    """Index of the ring point whose direction from the centre is nearest `angle`."""
    gap = np.angle(np.exp(1j * (np.arctan2(xy[:, 1], xy[:, 0]) - angle)))
    return int(np.argmin(np.abs(gap)))


def turn(xy: np.ndarray, start: int, then: int | None = None) -> np.ndarray:
    """A full counter-clockwise turn of a ring from point `start` back to it, going on to point
    `then` if given."""
    m = len(xy)
    if m == 1:
        return xy
    extra = 0 if then is None else (then - start) % m
    return xy[(start + np.arange(m + 1 + extra)) % m]


def flight(shape: tuple[np.ndarray, ...], a_in: float, a_out: float, parity: int) -> np.ndarray:
    """The rings in flying order (about (0, 0)): rings[parity::2] inwards, the rest outwards."""
    inward, outward = list(shape[parity::2]), list(shape[1 - parity :: 2])[::-1]
    pieces = [turn(xy, nearest(xy, a_in)) for xy in inward[:-1]]
    if inward:
        last = inward[-1]
        pieces.append(turn(last, nearest(last, a_in), nearest(last, a_out)))
    pieces += [turn(xy, nearest(xy, a_out)) for xy in outward]
    return np.concatenate(pieces)


def variant_cost(
    shape: tuple[np.ndarray, ...], centre: Point, entry: Point, exit_hint: Point | None,
    a_in: float, a_out: float, parity: int,
) -> float:  # fmt: skip
    inward, outward = shape[parity::2], shape[1 - parity :: 2]
    first_ring = inward[0] if inward else outward[-1]
    last_ring = outward[0] if outward else inward[-1]
    f = first_ring[nearest(first_ring, a_in if inward else a_out)]
    g = last_ring[nearest(last_ring, a_out)]
    cx, cy = centre
    return detour(entry, (cx + f[0], cy + f[1]), (cx + g[0], cy + g[1]), exit_hint)


def pattern(
    bounds: tuple[float, float, float, float],
    entry_point: Point,
    exit_hint: Point | None,
    r: float,
) -> np.ndarray:
    """The CIRCLES points of one cell, in flying order."""
    x0, y0, x1, y1 = (float(b) for b in bounds)
    centre = ((x0 + x1) / 2, (y0 + y1) / 2)
    shape = rings((x1 - x0) / 2, (y1 - y0) / 2, r)
    a_in = math.atan2(entry_point[1] - centre[1], entry_point[0] - centre[0])
    toward = entry_point if exit_hint is None else exit_hint
    a_out = math.atan2(toward[1] - centre[1], toward[0] - centre[0])
    cost = partial(variant_cost, shape, centre, entry_point, exit_hint, a_in, a_out)
    parity = cheapest((0, 1), cost)
    pts = flight(shape, a_in, a_out, parity) + centre
    return np.clip(pts, (x0, y0), (x1, y1))

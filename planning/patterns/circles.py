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
facing the previous cell and leaves on the second one (within 3r/2 of the side facing the
next cell), or the other way round, whichever transits less (ends.py).
Length: at most pi (D + r/2)^2 / r for the circles + 2D + r for the steps between them + 4 pi r
for the extra arc, about pi/2 l^2/r for a square cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache, partial

import numpy as np

from planning.patterns.ends import Cost, Ends, cheapest
from planning.patterns.frame import Framed, frozen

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


def on_ring(half_w: float, half_h: float, radius: float, angle: np.ndarray) -> np.ndarray:
    """(m, 2) the points of a ring about (0, 0) at these angles: the circle cut by the edges."""
    c, s = np.cos(angle), np.sin(angle)
    with np.errstate(divide="ignore"):
        rho = np.minimum(radius, np.minimum(half_w / np.abs(c), half_h / np.abs(s)))
    return np.clip(np.column_stack([rho * c, rho * s]), (-half_w, -half_h), (half_w, half_h))


@dataclass(frozen=True)
class Ring:
    """One ring about (0, 0): radius, sample angles in [0, 2 pi) increasing, their points."""

    half_w: float
    half_h: float
    radius: float
    angles: np.ndarray
    points: np.ndarray

    def at(self, angle: float) -> tuple[float, float]:
        """The ring's point at an angle (plain floats: the variants' costs need only this)."""
        c, s = math.cos(angle), math.sin(angle)
        rho = self.radius
        if c:
            rho = min(rho, self.half_w / abs(c))
        if s:
            rho = min(rho, self.half_h / abs(s))
        x = min(max(rho * c, -self.half_w), self.half_w)
        return x, min(max(rho * s, -self.half_h), self.half_h)

    def turn(self, start: float, then: float | None = None) -> np.ndarray:
        """A full counter-clockwise turn from angle `start` back to it, going on to angle
        `then` if given; the ring's samples in between."""
        if self.radius <= 0:
            return self.points
        a = start % (2 * math.pi)
        ahead = np.mod(self.angles - a, 2 * math.pi)
        order = np.argsort(ahead, kind="stable")
        ahead, pts = ahead[order], self.points[order]
        eps = 1e-12
        loop = [[self.at(a)], pts[ahead > eps], [self.at(a)]]
        if then is not None:
            b = (then - a) % (2 * math.pi)
            loop += [pts[(ahead > eps) & (ahead < b - eps)], [self.at(then)]]
        return np.concatenate(loop)


def ring(half_w: float, half_h: float, radius: float, r: float) -> Ring:
    """A ring sampled with at most CHORD_ERROR * r chord error, corners and edge crossings
    included (so that the chords between samples follow the edges exactly)."""
    if radius <= 0:
        return Ring(half_w, half_h, 0.0, np.zeros(1), np.zeros((1, 2)))
    e = CHORD_ERROR * r
    step = 2 * math.acos(1 - e / radius) if e < radius else math.pi / 2
    uniform = np.linspace(0, 2 * math.pi, max(4, math.ceil(2 * math.pi / step)), endpoint=False)
    corner = math.atan2(half_h, half_w)
    breaks = [corner, math.pi - corner]
    if radius > half_w:
        breaks += [math.acos(half_w / radius), math.pi - math.acos(half_w / radius)]
    if radius > half_h:
        breaks += [math.asin(half_h / radius), math.pi - math.asin(half_h / radius)]
    both = np.concatenate([uniform, breaks, -np.array(breaks)])
    theta = np.unique(np.round(np.mod(both, 2 * math.pi), 12))
    return Ring(half_w, half_h, radius, theta, on_ring(half_w, half_h, radius, theta))


@lru_cache(maxsize=64)
def rings(half_w: float, half_h: float, r: float) -> tuple[Ring, ...]:
    """Every ring of a cell shape, outermost first (shared by all cells of that shape)."""
    return tuple(ring(half_w, half_h, R, r) for R in radii(half_w, half_h, r))


def flight(shape: tuple[Ring, ...], a_in: float, a_out: float, parity: int) -> np.ndarray:
    """The rings in flying order (about (0, 0)): rings[parity::2] inwards, the rest outwards."""
    inward, outward = shape[parity::2], shape[1 - parity :: 2][::-1]
    pieces = [g.turn(a_in) for g in inward[:-1]]
    if inward:
        pieces.append(inward[-1].turn(a_in, a_out))
    pieces += [g.turn(a_out) for g in outward]
    return np.concatenate(pieces)


def variant_cost(
    ends: Ends, centre: Point, shape: tuple[Ring, ...], a_in: float, a_out: float, parity: int
) -> Cost:
    inward, outward = shape[parity::2], shape[1 - parity :: 2]
    f = inward[0].at(a_in) if inward else outward[-1].at(a_out)
    g = outward[0].at(a_out) if outward else inward[-1].at(a_out)
    cx, cy = centre
    return ends.cost((cx + f[0], cy + f[1]), (cx + g[0], cy + g[1]))


def compute(
    w: float, h: float, r: float, entry: Point, exit_hint: Point | None, phase: None
) -> np.ndarray:
    """The CIRCLES points of a w x h cell in its own frame, in flying order."""
    centre = (w / 2, h / 2)
    shape = rings(w / 2, h / 2, r)
    toward = entry if exit_hint is None else exit_hint
    a_in, a_out = (math.atan2(p[1] - centre[1], p[0] - centre[0]) for p in (entry, toward))
    cost = partial(variant_cost, Ends((0.0, 0.0, w, h), entry, exit_hint), centre, shape)
    parity = cheapest((0, 1), partial(cost, a_in, a_out))
    return frozen(flight(shape, a_in, a_out, parity) + centre)


pattern = Framed(compute)

"""Does it localize? Which sensor nodes hear enough virtual beacons, and where they think they are.

The paper counts a node as localizable when it lies in an empty cell; this measures it from the
virtual beacons themselves (the positions where the mobile beacon broadcast), in metres of one
local frame. A node on the ground hears a beacon within radio range R in 3-D (the beacon at its
altitude); optional log-normal shadowing makes that range random per (node, beacon) pair, and
optional blocking lets obstacles taller than the flight level cut the line of sight. A node is
localizable with at least 3 heard beacons that are not collinear: the smallest singular value of
its heard beacons' centred horizontal positions is at least `min_spread_m` (0 for beacons on one
line; the fit's error in its weakest direction is about the range noise over it). Its position comes
from range-based multilateration (linear least squares with the known altitude, refined by
Gauss-Newton on the measured 3-D ranges) and, as the range-free baseline, the centroid of the
heard beacons. Everything is vectorized over (node, beacon) pairs found with a KD-tree.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from geo.errors import InputError
from planning.workspace import Workspace

# Nodes per block, of the KD-tree queries and the estimators: a block's pairs (~190 per node by
# default, a few MB of arrays) stay in the cache through every pass over them.
BLOCK_NODES = 2_048
# Area samples when a scene has no nodes: spacing R / 10, coarser where that would exceed this.
MAX_SAMPLES = 20_000
# Shadowing draws are cut at this many standard deviations (the candidate pairs' search radius).
SHADOWING_SIGMAS = 3.0
# Gauss-Newton refinements at most; it stops once every node's step is below _GN_STEP_M.
_GN_ITERATIONS = 5
_GN_STEP_M = 1e-4


@dataclass(frozen=True)
class LocalizeSettings:
    """The radio and estimator model. Errors name the field as `localization.<field>`."""

    range_m: float = 50.0  # R: 3-D radio range
    shadowing_db: float = 0.0  # standard deviation of log-normal shadowing; 0: a sharp range R
    path_loss_exponent: float = 2.0  # n of the log-distance path loss (2: free space)
    range_noise_m: float = 0.0  # standard deviation of each measured range
    min_spread_m: float = 1.0  # collinearity threshold (smallest singular value, metres)
    localized_within: float = 0.1  # an estimate within this fraction of R counts as localized
    blocking: bool = False  # obstacles are taller than the flight level and block the radio
    sample_spacing_m: float | None = None  # covered-area sample spacing; None: R / 10 (see above)
    seed: int = 0

    def check(self) -> None:
        positive = {"range_m": self.range_m, "path_loss_exponent": self.path_loss_exponent}
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"localization.{name} {value:g}: must be a finite number > 0")
        at_least_0 = {
            "shadowing_db": self.shadowing_db,
            "range_noise_m": self.range_noise_m,
            "min_spread_m": self.min_spread_m,
            "localized_within": self.localized_within,
        }
        for name, value in at_least_0.items():
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"localization.{name} {value:g}: must be a finite number >= 0")
        s = self.sample_spacing_m
        if s is not None and not (math.isfinite(s) and s > 0):
            raise InputError(f"localization.sample_spacing_m {s:g}: must be a finite number > 0")


@dataclass(frozen=True)
class Heard:
    """Every (node, beacon) pair that hears, with the range the node measures."""

    node: np.ndarray  # (P,) node index
    beacon: np.ndarray  # (P,) beacon index
    measured_m: np.ndarray  # (P,) 3-D range as measured (true range plus ranging noise)


@dataclass(frozen=True)
class Estimates:
    """Per node: what it heard and where the two estimators put it (NaN: no estimate)."""

    heard: np.ndarray  # (N,) beacons heard
    spread_m: np.ndarray  # (N,) smallest singular value of the heard beacons' centred positions
    localizable: np.ndarray  # (N,) bool
    multilateration: np.ndarray  # (N, 2) estimate, NaN where not localizable
    centroid: np.ndarray  # (N, 2) centroid of the heard beacons, NaN where none heard


@dataclass(frozen=True)
class ErrorStats:
    """Position errors of a set of nodes, in metres and as a fraction of R (None: no node)."""

    mean_m: float | None
    p95_m: float | None
    max_m: float | None
    mean_frac_r: float | None
    p95_frac_r: float | None
    max_frac_r: float | None

    @classmethod
    def of(cls, errors: np.ndarray, range_m: float) -> ErrorStats:
        if not len(errors):
            return cls(None, None, None, None, None, None)
        m = (float(errors.mean()), float(np.percentile(errors, 95)), float(errors.max()))
        return cls(*m, *(v / range_m for v in m))


@dataclass(frozen=True)
class NodeResults:
    """Per useful node (or area sample), on request: local metres, and lat/lon once located."""

    xy: np.ndarray  # (N, 2)
    heard: np.ndarray
    spread_m: np.ndarray
    localizable: np.ndarray
    localized: np.ndarray
    estimate: np.ndarray  # (N, 2) multilateration, NaN where not localizable
    error_m: np.ndarray  # NaN where not localizable
    centroid_error_m: np.ndarray  # NaN where nothing heard
    lat_lon: np.ndarray | None = None  # (N, 2), filled in by mission.localize
    estimate_lat_lon: np.ndarray | None = None

    def to_json(self) -> list[dict[str, Any]]:
        def num(v: float) -> float | None:
            return None if math.isnan(v) else round(float(v), 3)

        rows = []
        for k in range(len(self.xy)):
            row: dict[str, Any] = {
                "x_m": round(float(self.xy[k, 0]), 3),
                "y_m": round(float(self.xy[k, 1]), 3),
                "heard": int(self.heard[k]),
                "spread_m": round(float(self.spread_m[k]), 3),
                "localizable": bool(self.localizable[k]),
                "localized": bool(self.localized[k]),
                "estimate_m": None
                if math.isnan(self.estimate[k, 0])
                else [num(self.estimate[k, 0]), num(self.estimate[k, 1])],
                "error_m": num(self.error_m[k]),
                "centroid_error_m": num(self.centroid_error_m[k]),
            }
            if self.lat_lon is not None and self.estimate_lat_lon is not None:
                row["lat_lon"] = [round(float(v), 8) for v in self.lat_lon[k]]
                est = self.estimate_lat_lon[k]
                row["estimate_lat_lon"] = (
                    None if math.isnan(est[0]) else [round(float(v), 8) for v in est]
                )
            rows.append(row)
        return rows


@dataclass(frozen=True)
class LocalizationReport:
    """Does it localize: the useful nodes (or, with none, samples of the free area) that hear 3
    non-collinear beacons, and how well the estimators place them."""

    subject: str  # "nodes", or "covered area" (samples of the free area: the scene has no nodes)
    settings: LocalizeSettings
    beacons: int  # virtual beacons broadcast
    nodes: int  # nodes in the scene (or area samples)
    useful: int  # of them in C_free
    heard_median: float | None  # beacons heard by the median useful node
    localizable: int
    localizable_share: float | None  # of the useful nodes
    localized: int  # localizable and the estimate within localized_within x R
    localized_share: float | None
    error: ErrorStats  # multilateration, over the localizable nodes
    centroid_error: ErrorStats  # the range-free baseline, over the same nodes
    sample_spacing_m: float | None = None  # covered area only
    per_node: NodeResults | None = field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "subject": self.subject,
            "settings": vars(self.settings).copy(),
            "beacons": self.beacons,
            "nodes": self.nodes,
            "useful": self.useful,
            "heard_median": self.heard_median,
            "localizable": self.localizable,
            "localizable_share": self.localizable_share,
            "localized": self.localized,
            "localized_share": self.localized_share,
            "error": vars(self.error).copy(),
            "centroid_error": vars(self.centroid_error).copy(),
            "sample_spacing_m": self.sample_spacing_m,
        }
        if self.per_node is not None:
            out["per_node"] = self.per_node.to_json()
        return out


def _chunks(n: int) -> Iterator[slice]:
    for start in range(0, n, BLOCK_NODES):
        yield slice(start, min(start + BLOCK_NODES, n))


def _blocked(nodes: np.ndarray, beacons: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(P,) bool: the ground-to-beacon line passes through an obstacle's footprint (obstacles
    taller than the flight level); grazing its wall is not blocking."""
    if not len(obstacles) or not len(nodes):
        return np.zeros(len(nodes), dtype=bool)
    lines = shapely.linestrings(np.stack([nodes, beacons], axis=1))
    hit = shapely.STRtree(obstacles).query(lines, predicate="crosses")[0]
    out = np.zeros(len(nodes), dtype=bool)
    out[hit] = True
    return out


def _heard_blocks(
    nodes: np.ndarray, beacons: np.ndarray, settings: LocalizeSettings, obstacles: np.ndarray | None
) -> Iterator[tuple[slice, Heard]]:
    """hear() block by block of BLOCK_NODES nodes: each block's nodes and its pairs (node
    indices within the block), so that no more than one block's pairs are ever held."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(settings.seed)
    sigma, n_exp = settings.shadowing_db, settings.path_loss_exponent
    reach = settings.range_m * 10 ** (SHADOWING_SIGMAS * sigma / (10 * n_exp))
    tree = cKDTree(beacons) if len(beacons) else None
    for sl in _chunks(len(nodes)):
        if tree is None:
            yield sl, Heard(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
            continue
        ground = np.column_stack([nodes[sl], np.zeros(sl.stop - sl.start)])
        pairs = cKDTree(ground).sparse_distance_matrix(tree, reach, output_type="ndarray")
        i, j, d = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64), pairs["v"]
        if sigma > 0:
            shadow = np.clip(rng.normal(0.0, sigma, len(d)), -SHADOWING_SIGMAS * sigma,
                             SHADOWING_SIGMAS * sigma)  # fmt: skip
            keep = d <= settings.range_m * 10 ** (shadow / (10 * n_exp))
            i, j, d = i[keep], j[keep], d[keep]
        if settings.blocking and obstacles is not None:
            keep = ~_blocked(nodes[sl][i], beacons[j, :2], obstacles)
            i, j, d = i[keep], j[keep], d[keep]
        if settings.range_noise_m > 0:
            d = np.maximum(d + rng.normal(0.0, settings.range_noise_m, len(d)), 0.0)
        yield sl, Heard(i, j, d)


def hear(
    nodes: np.ndarray,
    beacons: np.ndarray,
    settings: LocalizeSettings,
    obstacles: np.ndarray | None = None,
) -> Heard:
    """The pairs that hear: 3-D distance within R (with shadowing: within R 10^(X / 10n), X the
    pair's shadowing in dB, so a pair with a stronger signal hears farther), not blocked by a
    tall obstacle when settings.blocking; measured ranges with seeded Gaussian noise."""
    nodes, beacons = np.asarray(nodes, float).reshape(-1, 2), np.asarray(beacons, float)
    parts = [(h.node + sl.start, h.beacon, h.measured_m)
             for sl, h in _heard_blocks(nodes, beacons, settings, obstacles)]  # fmt: skip
    if not parts:
        return Heard(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    return Heard(*(np.concatenate(p) for p in zip(*parts)))


def _solve(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """[[a, b], [b, c]] (x, y) = (u, v) per node (Cramer's rule; the caller keeps det > 0)."""
    det = a * c - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        return (c * u - b * v) / det, (a * v - b * u) / det


def estimate(
    nodes: np.ndarray,
    beacons: np.ndarray,
    settings: LocalizeSettings,
    obstacles: np.ndarray | None = None,
) -> Estimates:
    """Per node: beacons heard (as hear() finds them), spread, localizable, multilateration and
    centroid estimates; block by block of BLOCK_NODES nodes, whose arrays stay in the cache."""
    nodes, beacons = np.asarray(nodes, float).reshape(-1, 2), np.asarray(beacons, float)
    n = len(nodes)
    heard_n = np.zeros(n, dtype=np.int64)
    spread, ok = np.zeros(n), np.zeros(n, dtype=bool)
    multi, centroid = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    for sl, h in _heard_blocks(nodes, beacons, settings, obstacles):
        out = _block(sl.stop - sl.start, h.node, beacons[h.beacon], h.measured_m, settings)
        heard_n[sl], spread[sl], ok[sl], multi[sl], centroid[sl] = out
    return Estimates(heard_n, spread, ok, multi, centroid)


def _block(
    n: int, i: np.ndarray, at: np.ndarray, measured: np.ndarray, settings: LocalizeSettings
) -> tuple[np.ndarray, ...]:
    """estimate() for n nodes: i each pair's node (0..n-1), at its beacon (x, y, altitude)."""
    bx, by, z2 = at[:, 0], at[:, 1], at[:, 2] ** 2
    count = np.bincount(i, minlength=n)

    def total(w: np.ndarray) -> np.ndarray:
        return np.bincount(i, weights=w, minlength=n)

    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = np.column_stack([total(bx), total(by)]) / count[:, None]
    cx, cy = bx - centroid[i, 0], by - centroid[i, 1]  # centred on each node's own centroid
    sxx, sxy, syy = total(cx * cx), total(cx * cy), total(cy * cy)
    half = 0.5 * (sxx + syy)
    smallest = half - np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy * sxy, 0.0))
    spread = np.sqrt(np.maximum(smallest, 0.0))
    localizable = (count >= 3) & (spread >= max(settings.min_spread_m, 1e-9))
    # Linear least squares: ||p - c_j||^2 = rho_j^2 (horizontal ranges, the altitude known),
    # minus its mean over the node's beacons: c_j . p = (|c_j|^2 - rho_j^2) / 2 (sum c_j = 0).
    rhs = 0.5 * (cx * cx + cy * cy - np.maximum(measured**2 - z2, 0.0))
    px, py = _solve(sxx, sxy, syy, total(cx * rhs), total(cy * rhs))
    x, y = centroid[:, 0] + px, centroid[:, 1] + py
    sel = localizable[i]
    x, y = _gauss_newton(x, y, i[sel], (bx[sel], by[sel], z2[sel]), measured[sel], localizable)
    multi = np.where(localizable[:, None], np.column_stack([x, y]), np.nan)
    return count, spread, localizable, multi, centroid


def _gauss_newton(
    x: np.ndarray,
    y: np.ndarray,
    i: np.ndarray,
    at: tuple[np.ndarray, ...],
    measured: np.ndarray,
    active: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Refine the linear estimate to the least-squares fit of the measured 3-D ranges (the
    linear one weighs squared ranges: exact without noise, not the best fit with it). Pairs of
    active nodes only: i the node, at the beacon's x, y and squared altitude."""
    bx, by, z2 = at
    n = len(x)

    def total(w: np.ndarray) -> np.ndarray:
        return np.bincount(i, weights=w, minlength=n)

    moving = active.copy()
    for _ in range(_GN_ITERATIONS):
        ex, ey = x[i] - bx, y[i] - by
        model = np.sqrt(ex * ex + ey * ey + z2)
        np.maximum(model, 1e-12, out=model)
        ex /= model
        ey /= model  # now the Jacobian of the modelled range
        res = measured - model
        a, b, c = total(ex * ex), total(ex * ey), total(ey * ey)
        dx, dy = _solve(a, b, c, total(ex * res), total(ey * res))
        ok = moving & np.isfinite(dx) & np.isfinite(dy) & (a * c - b * b > 1e-12)
        x, y = np.where(ok, x + dx, x), np.where(ok, y + dy, y)
        moving = ok & (np.hypot(dx, dy) > _GN_STEP_M)
        if not moving.any():
            break
    return x, y


def area_sample(ws: Workspace, spacing: float | None, range_m: float) -> tuple[np.ndarray, float]:
    """A regular grid of points in the scene's free area (the "covered area" measure), and its
    spacing: R / 10, or coarser so that at most MAX_SAMPLES points cover the bounding box."""
    free = ws.scene_free
    x0, y0, x1, y1 = free.bounds
    if spacing is None:
        spacing = max(range_m / 10, math.sqrt((x1 - x0) * (y1 - y0) / MAX_SAMPLES))
    xs = np.arange(x0 + spacing / 2, x1, spacing)
    ys = np.arange(y0 + spacing / 2, y1, spacing)
    gx, gy = (g.ravel() for g in np.meshgrid(xs, ys))
    inside = shapely.contains_xy(free, gx, gy)
    return np.column_stack([gx[inside], gy[inside]]), float(spacing)


def localize(
    ws: Workspace,
    beacons: np.ndarray,
    settings: LocalizeSettings | None = None,
    per_node: bool = False,
) -> LocalizationReport:
    """The report for virtual beacons (k, 3) x, y, altitude above the ground, over the useful
    nodes of the workspace (the scene's own obstacles: a node near one is still served), or over
    samples of the free area when it has none."""
    settings = settings or LocalizeSettings()
    settings.check()
    beacons = np.asarray(beacons, dtype=float).reshape(-1, 3)
    if len(ws.nodes):
        subject, spacing, total = "nodes", None, len(ws.nodes)
        useful = shapely.covers(ws.scene_free, shapely.points(ws.nodes))
        points = ws.nodes[useful]
    else:
        points, spacing = area_sample(ws, settings.sample_spacing_m, settings.range_m)
        subject, total = "covered area", len(points)
    est = estimate(points, beacons, settings, ws.obstacles)
    error = np.hypot(*(est.multilateration - points).T)
    centroid_error = np.hypot(*(est.centroid - points).T)
    localized = est.localizable & (error <= settings.localized_within * settings.range_m)
    n = len(points)
    loc = est.localizable
    nodes = None
    if per_node:
        nodes = NodeResults(points, est.heard, est.spread_m, loc, localized,
                            est.multilateration, error, centroid_error)  # fmt: skip
    return LocalizationReport(
        subject=subject,
        settings=settings,
        beacons=len(beacons),
        nodes=total,
        useful=n,
        heard_median=float(np.median(est.heard)) if n else None,
        localizable=int(loc.sum()),
        localizable_share=float(loc.mean()) if n else None,
        localized=int(localized.sum()),
        localized_share=float(localized.mean()) if n else None,
        error=ErrorStats.of(error[loc], settings.range_m),
        centroid_error=ErrorStats.of(centroid_error[loc], settings.range_m),
        sample_spacing_m=spacing,
        per_node=nodes,
    )

"""Beacon broadcast commands: what the autopilot does at a virtual beacon, and who accepts it.

A registry of small command builders: adding a way to fire the beacon is adding one entry to
COMMANDS. Each entry knows which firmware executes it, so a mission PX4 would refuse is refused
here, with the alternative named, before any file is written.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import mission.commands as cmd
from geo.errors import InputError
from mission.commands import FRAME_MISSION
from mission.firmware import FIRMWARES
from mission.model import MissionItem
from planning.trajectory import true_runs

MODES = ("distance", "points", "none")


@dataclass(frozen=True)
class BeaconSettings:
    """How and where the beacon broadcasts. Errors name the field as `beacon.<field>`."""

    mode: str = "distance"  # distance | points | none
    every: float | None = None  # metres; distance: trigger spacing (default r); points: spacing
    hold: float = 1.0  # seconds the vehicle waits at a virtual beacon (points)
    command: str = "digicam"  # points: a key of COMMANDS
    relay: int = 0
    servo: int = 9
    pwm: int = 1900
    script_id: int = 1


def _do(command: int, *params: float, p5: float = 0.0) -> MissionItem:
    """A DO item: frame 2 (MAV_FRAME_MISSION), since PX4 rejects DO items in any other frame."""
    p1_4 = tuple(float(p) for p in params) + (0.0,) * (4 - len(params))
    return MissionItem(command, FRAME_MISSION, (*p1_4, float(p5), 0.0, 0.0))  # type: ignore[arg-type]


@dataclass(frozen=True)
class BeaconCommand:
    """One way of firing the beacon: the item for beacon number n, and the firmware that runs it."""

    build: Callable[[BeaconSettings, int], MissionItem]
    firmware: frozenset[str]
    label: str


def _runs(command: int) -> frozenset[str]:
    """The firmwares that execute a command (mission.firmware)."""
    return frozenset(name for name, fw in FIRMWARES.items() if command not in fw.refused)


COMMANDS: dict[str, BeaconCommand] = {
    # One on/off cycle of the relay, as long as the hold at the beacon.
    "relay": BeaconCommand(
        lambda s, n: _do(cmd.DO_REPEAT_RELAY, s.relay, 1, max(s.hold, 0.1)),
        _runs(cmd.DO_REPEAT_RELAY),
        "DO_REPEAT_RELAY",
    ),
    # One pulse of the servo to `pwm` and back to its trim, as long as the hold: DO_SET_SERVO
    # would leave the output at `pwm`, so every later beacon would change nothing on it.
    "servo": BeaconCommand(
        lambda s, n: _do(cmd.DO_REPEAT_SERVO, s.servo, s.pwm, 1, max(s.hold, 0.1)),
        _runs(cmd.DO_REPEAT_SERVO),
        "DO_REPEAT_SERVO",
    ),
    "digicam": BeaconCommand(
        lambda s, n: _do(cmd.DO_DIGICAM_CONTROL, p5=1),
        _runs(cmd.DO_DIGICAM_CONTROL),
        "DO_DIGICAM_CONTROL",
    ),
    # Single capture (count 1); the sequence number must grow with every capture command.
    "image": BeaconCommand(
        lambda s, n: _do(cmd.IMAGE_START_CAPTURE, 0, 0, 1, n + 1),
        _runs(cmd.IMAGE_START_CAPTURE),
        "IMAGE_START_CAPTURE",
    ),
    # ArduPilot hands p1..p4 to a Lua script's mission_receive(); p2 carries the beacon number.
    "script": BeaconCommand(
        lambda s, n: _do(cmd.DO_SEND_SCRIPT_MESSAGE, s.script_id, n),
        _runs(cmd.DO_SEND_SCRIPT_MESSAGE),
        "DO_SEND_SCRIPT_MESSAGE",
    ),
}


def check_beacon(settings: BeaconSettings, firmware: str) -> None:
    """Refuse a beacon setup the firmware would reject, naming what it accepts instead."""
    if settings.mode not in MODES:
        raise InputError(f"beacon.mode {settings.mode!r}: expected one of {', '.join(MODES)}")
    if settings.every is not None and not settings.every > 0:
        raise InputError(f"beacon.every {settings.every:g}: must be > 0 m")
    if not settings.hold >= 0:
        raise InputError(f"beacon.hold {settings.hold:g}: must be >= 0 s")
    if settings.mode != "points":
        return
    if settings.relay < 0:
        raise InputError(f"beacon.relay {settings.relay}: relay numbers start at 0")
    if settings.servo < 1:
        raise InputError(f"beacon.servo {settings.servo}: servo outputs are numbered from 1")
    if not 500 <= settings.pwm <= 2500:
        raise InputError(f"beacon.pwm {settings.pwm}: expected a pulse width of 500 to 2500 us")
    entry = COMMANDS.get(settings.command)
    if entry is None:
        names = ", ".join(COMMANDS)
        raise InputError(f"beacon.command {settings.command!r}: expected one of {names}")
    if firmware not in entry.firmware:
        alternatives = [k for k, c in COMMANDS.items() if firmware in c.firmware]
        raise InputError(
            f"beacon.command {settings.command}: {firmware} does not execute {entry.label}; "
            f"use beacon.command {' or '.join(alternatives)}"
        )


def beacon_item(settings: BeaconSettings, n: int) -> MissionItem:
    """The DO item that fires virtual beacon number n (0-based) in points mode."""
    return COMMANDS[settings.command].build(settings, n)


def trigger_distance(distance: float, now: bool = False) -> MissionItem:
    """DO_SET_CAM_TRIGG_DIST: fire every `distance` metres (0 stops), p3 = 1 fires once now too."""
    return _do(cmd.DO_SET_CAM_TRIGG_DIST, distance, 0, 1 if now else 0)


def trigger_positions(points: np.ndarray, every: float) -> np.ndarray:
    """Where DO_SET_CAM_TRIGG_DIST fires along one polyline (batch_trigger_positions)."""
    return batch_trigger_positions([points], every)[0]


def batch_trigger_positions(polylines: Sequence[np.ndarray], every: float) -> list[np.ndarray]:
    """Where DO_SET_CAM_TRIGG_DIST fires along each polyline: at its start (p3 = 1), then wherever
    the vehicle gets `every` metres (straight line, as ArduPilot and PX4 measure it) from the
    previous trigger. Each trigger depends on the one before, so a polyline is a walk from leg to
    leg; the polylines are walked in lockstep, one numpy step across all of them (a Python step
    per leg costs more than its arithmetic) trying each one's next _TRY_LEGS legs at once and
    firing on the first that leaves the circle round its last trigger. The triggers after the
    first on a leg are placed at once (from a trigger on the leg, the next one is `every` further
    along it), and the legs that end less than `every` along the path after the last trigger are
    skipped by bisection (the straight line is never longer than the path, so none of them can
    fire: on the sampled arcs of flown corners, most legs)."""
    pts = [np.asarray(p, dtype=float).reshape(-1, 2) for p in polylines]
    xy = np.concatenate([np.zeros((0, 2)), *pts])
    return _walk(xy[:, 0].copy(), xy[:, 1].copy(), np.array([len(p) for p in pts]), every)


def _walk(x: np.ndarray, y: np.ndarray, sizes: np.ndarray, every: float) -> list[np.ndarray]:
    """The triggers of polylines given end to end (x, y, and each one's number of points)."""
    if not len(sizes):
        return []
    walk = _Walk(x, y, sizes, every)
    while walk.step():
        pass
    return walk.fired()


class _Walk:
    """The state of batch_trigger_positions: per polyline, the leg to try next and the last
    trigger (its position and distance along the path), all polylines' points end to end."""

    def __init__(self, x: np.ndarray, y: np.ndarray, sizes: np.ndarray, every: float) -> None:
        sizes = np.asarray(sizes, dtype=np.int64)
        self.every, self.reach = every, every * (1.0 - _SKIP_ROUNDING)
        self.start = np.cumsum(sizes) - sizes
        self.last = self.start + sizes - 1  # each polyline's last point: its legs end there
        self.x, self.y = x, y
        legs = np.hypot(np.diff(x), np.diff(y))
        self.cum = np.zeros(len(x))  # path length from each polyline's start
        for a, b in zip(self.start.tolist(), self.last.tolist()):
            np.cumsum(legs[a:b], out=self.cum[a + 1 : b + 1])
        self.j = self.start.copy()  # per polyline: the leg tried next (its first point)
        self.lx, self.ly = self.x[self.start], self.y[self.start]
        self.live = np.arange(len(sizes))
        self.events: list[tuple[np.ndarray, ...]] = []
        self._skip(self.live, np.zeros(len(sizes)))

    def _skip(self, runs: np.ndarray, at: np.ndarray) -> None:
        """Jump past the legs of `runs` ending less than `every` along the path after `at`:
        the points within reach are counted in a window of the next _SKIP_WINDOW, and only
        where all of them are (a reach over many short legs) bisected, polyline by polyline."""
        reach, j = at + self.reach, self.j[runs]
        ahead = j[:, None] + np.arange(1, _SKIP_WINDOW + 1)
        within = (ahead <= self.last[runs, None]) & (
            self.cum[np.minimum(ahead, len(self.cum) - 1)] <= reach[:, None]
        )
        j = j + within.sum(axis=1)  # distances only grow along a polyline
        for k in np.flatnonzero(within[:, -1]).tolist():
            r = runs[k]
            j[k] = bisect.bisect_right(self.cum, reach[k], self.start[r], self.last[r] + 1) - 1
        self.j[runs] = j

    def step(self) -> bool:
        """Try the next _TRY_LEGS legs of every polyline still walking, and fire on the first
        that leaves the circle round its last trigger; False once all are done."""
        live = self.live = self.live[self.j[self.live] < self.last[self.live]]
        if not len(live):
            return False
        g = self.j[live, None] + np.arange(_TRY_LEGS)  # the legs tried (first points)
        tried = g < self.last[live, None]
        g = np.minimum(g, len(self.x) - 2)  # a leg past a polyline's end is tried in vain
        ax, ay, bx, by = self.x[g], self.y[g], self.x[g + 1], self.y[g + 1]
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        # Exit point of the circle of radius `every` around the last trigger: larger root in t.
        wx, wy = ax - self.lx[live, None], ay - self.ly[live, None]
        half_b, c = dx * wx + dy * wy, wx * wx + wy * wy - self.every * self.every
        disc = half_b * half_b - dd * c
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-half_b + np.sqrt(np.where(disc < 0.0, 0.0, disc))) / dd
        fires = tried & (dd > 0) & (t <= 1.0)
        first = np.argmax(fires, axis=1)
        hit = np.flatnonzero(fires[np.arange(len(live)), first])
        self.j[live] = g[:, 0] + _TRY_LEGS  # past the legs tried, where none fired
        if len(hit):
            k = first[hit]
            self.j[live[hit]] = g[hit, k] + 1
            t, dx, dy = t[hit, k], dx[hit, k], dy[hit, k]
            self._fire(live[hit], ax[hit, k] + t * dx, ay[hit, k] + t * dy, bx[hit, k], by[hit, k])
        return True

    def _fire(
        self, runs: np.ndarray, lx: np.ndarray, ly: np.ndarray, bx: np.ndarray, by: np.ndarray
    ) -> None:
        """Triggers at (lx, ly) on legs ending at (bx, by), and the ones after them on the leg."""
        ux, uy = bx - lx, by - ly
        rest = _hypot(ux, uy)
        k = np.floor_divide(rest, self.every)
        q = np.divide(self.every, rest, out=np.zeros_like(rest), where=k > 0)
        self.events.append((runs, lx, ly, k.astype(np.int64), q, ux, uy))
        end = k * q  # the last trigger on the leg
        self.lx[runs], self.ly[runs] = lx + end * ux, ly + end * uy
        left = rest.copy()  # from the last trigger to the leg's end: `rest` if it is the first
        more = np.flatnonzero(k > 0)
        left[more] = _hypot(bx[more] - self.lx[runs[more]], by[more] - self.ly[runs[more]])
        self._skip(runs, self.cum[self.j[runs]] - left)

    def fired(self) -> list[np.ndarray]:
        """Each polyline's triggers in order: its start, then every leg's in the order fired."""
        n = len(self.start)
        parts = [
            (
                np.arange(n),
                self.x[self.start],
                self.y[self.start],
                np.zeros(n, np.int64),
                np.zeros(n),
                np.zeros(n),
                np.zeros(n),
            )
        ] + self.events
        runs, lx, ly, k, q, ux, uy = (np.concatenate(col) for col in zip(*parts))
        count = k + 1
        event = np.repeat(np.arange(len(runs)), count)
        i = (np.arange(len(event)) - np.repeat(np.cumsum(count) - count, count)).astype(float)
        s = i * q[event]
        x, y = lx[event] + s * ux[event], ly[event] + s * uy[event]
        first = i == 0  # the trigger where the circle was left, as computed
        x[first], y[first] = lx[event[first]], ly[event[first]]
        order = np.argsort(runs[event], kind="stable")
        xy = np.column_stack([x, y])[order]
        return np.split(xy, np.cumsum(np.bincount(runs, count, n).astype(np.int64))[:-1])


def _hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """math.hypot per element (np.hypot rounds differently in about one case in 200)."""
    return np.fromiter(map(math.hypot, x.tolist(), y.tolist()), float, len(x))


# Path lengths are sums of floats: legs skipped only when clearly short of the next trigger.
_SKIP_ROUNDING = 1e-9
# Points ahead of a trigger tested at once for being within reach of the next (most are).
_SKIP_WINDOW = 16
# Legs tried at once for the next trigger: where the path turns, the straight line from the last
# trigger lags the path, and the legs the path-length skip leaves often fire only a few legs on.
_TRY_LEGS = 4
# Lane offsets are sums of floats: a gap of exactly the spacing may come out a few ulps longer.
_BRIDGE_ROUNDING = 1e-9


def trigger_legs(broadcast: np.ndarray, legs: np.ndarray, bridge: float) -> np.ndarray:
    """(M-1,) bool: the legs flown with the distance trigger on.

    The trigger is on along the local trajectories (`broadcast` legs) and off on every transit,
    backtrack and return leg between them, except where the legs between two local trajectories
    are at most `bridge` m in all (the trigger spacing; the step r from one cell's last lane to
    its neighbour's first is exactly that): switching off and on again there costs two mission
    items and changes at most one broadcast, so the two runs become one.
    """
    on = np.asarray(broadcast, dtype=bool).copy()
    runs = true_runs(on)
    if len(runs) < 2:
        return on
    cum = np.r_[0.0, np.cumsum(legs)]
    gap_first, gap_last = runs[:-1, 1] + 1, runs[1:, 0] - 1
    short = cum[gap_last + 1] - cum[gap_first] <= bridge * (1 + _BRIDGE_ROUNDING)
    mark = np.zeros(len(on) + 1, dtype=np.int64)
    np.add.at(mark, gap_first[short], 1)
    np.add.at(mark, gap_last[short] + 1, -1)
    return on | (np.cumsum(mark)[:-1] > 0)


def flown_corners(points: np.ndarray, radius: float, samples: int = 8) -> np.ndarray:
    """(M, samples + 1, 2): the path a multicopter flies through each point of a polyline.

    Why: an autopilot passes a waypoint without stopping by turning onto the next leg on the arc
    tangent to both legs `radius` m from the corner (shrunk to half of either leg; ArduPilot's
    WPNAV_RADIUS, the kinematic vehicle's acceptance radius), and runs the waypoint's DO items at
    the start of that arc. A distance trigger measures the flown path, not the polyline, so the
    broadcasts the report predicts are placed on these arcs. Row k runs from where point k is
    reached to where its arc ends; the end points of the polyline are reached on the spot.
    """
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return np.repeat(p[:, None, :], samples + 1, axis=1)
    out = np.empty((len(p), samples + 1, 2))  # the inner rows are all written below
    out[[0, -1]] = p[[0, -1], None, :]
    d = np.diff(p, axis=0)
    length = np.hypot(*d.T)
    u = d / np.maximum(length, 1e-12)[:, None]
    a, b = u[:-1], u[1:]  # incoming and outgoing directions at the interior points
    r = np.minimum(radius, 0.5 * np.minimum(length[:-1], length[1:]))[:, None]
    cos = np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)
    half = 0.5 * np.arccos(cos)
    start, end = p[1:-1] - a * r, p[1:-1] + b * r
    # Circle tangent to both legs at start and end: radius r / tan(half), centre beside `start`.
    side = np.where(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] >= 0.0, 1.0, -1.0)[:, None]
    turn = r / np.maximum(np.tan(half), 1e-12)[:, None]
    centre = start + side * turn * np.column_stack([-a[:, 1], a[:, 0]])
    sweep = side[:, 0] * 2.0 * half  # the turn's deflection, signed like the turn
    rel = start - centre
    c, s_ = _turns(sweep, samples)
    # centre + rotated `rel`, each product once in place (millions of points: memory passes).
    cx, sy = c * rel[:, :1], s_ * rel[:, 1:]
    np.add(centre[:, :1], np.subtract(cx, sy, out=cx), out=out[1:-1, :, 0])
    sx, cy = np.multiply(s_, rel[:, :1], out=sy), np.multiply(c, rel[:, 1:], out=cx)
    np.add(centre[:, 1:], np.add(sx, cy, out=sx), out=out[1:-1, :, 1])
    # Nearly straight on (or a turn on the spot): the straight line through the point.
    flat = np.flatnonzero((half < math.radians(0.5)) | (turn[:, 0] < 1e-9))
    along = np.linspace(0.0, 1.0, samples + 1)[None, :, None]
    out[flat + 1] = start[flat, None, :] + along * (end - start)[flat, None, :]
    return out


def _turns(sweep: np.ndarray, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of `samples` + 1 even steps through each turn, computed once per distinct
    turn (bit for bit): a plan's corners turn by a few thousand angles, and the sines and
    cosines of millions of points were most of flown_corners' time."""
    _, row, back = np.unique(sweep.view(np.int64), return_index=True, return_inverse=True)
    phi = np.linspace(0.0, 1.0, samples + 1)[None, :] * sweep[row, None]
    return np.cos(phi)[back], np.sin(phi)[back]


def run_trigger_positions(
    points: np.ndarray, runs: np.ndarray, every: float, radius: float
) -> np.ndarray:
    """Where the vehicle broadcasts when DO_SET_CAM_TRIGG_DIST(every, now) starts each run
    (first, last leg of `points`) and DO_SET_CAM_TRIGG_DIST(0) ends it: both items run where
    their waypoint is reached, and the trigger measures the path flown through the corners."""
    return batch_run_trigger_positions([(points, runs)], every, radius)[0]


def batch_run_trigger_positions(
    paths: Sequence[tuple[np.ndarray, np.ndarray]], every: float, radius: float
) -> list[np.ndarray]:
    """run_trigger_positions of each (points, runs), all at once: batch_trigger_positions walks
    the runs of every path in lockstep."""
    if not paths:
        return []
    corners = _flown_corners_each([points for points, _ in paths], radius)
    sizes = np.array([len(points) for points, _ in paths])
    owner = np.repeat(np.arange(len(paths)), [len(runs) for _, runs in paths])
    runs = np.concatenate([runs for _, runs in paths]).reshape(-1, 2)
    runs = runs + (np.cumsum(sizes) - sizes)[owner, None]  # rows of `corners`
    # Run a..b flies rows a..b of `corners` and reaches row b + 1: as points, gathered at once.
    samples = corners.shape[1]
    count = (runs[:, 1] - runs[:, 0] + 1) * samples + 1
    offset = runs[:, 0] * samples - (np.cumsum(count) - count)  # point k of all: flat[offset + k]
    at = np.repeat(offset, count) + np.arange(count.sum())
    flat = corners.reshape(-1, 2)
    per_path: list[list[np.ndarray]] = [[np.zeros((0, 2))] for _ in paths]
    for k, xy in zip(owner.tolist(), _walk(flat[at, 0], flat[at, 1], count, every)):
        per_path[k].append(xy)
    return [np.concatenate(parts) for parts in per_path]


def _flown_corners_each(polylines: list[np.ndarray], radius: float) -> np.ndarray:
    """flown_corners of several polylines in one call on all their points end to end: every
    inner point's row is computed from its own polyline's legs, and each polyline's two ends,
    which would turn into the polyline beside them, are reached on the spot."""
    points = np.concatenate(polylines)
    sizes = np.array([len(p) for p in polylines])
    corners = flown_corners(points, radius)
    ends = np.r_[np.cumsum(sizes) - sizes, np.cumsum(sizes) - 1]
    corners[ends] = points[ends, None, :]
    return corners

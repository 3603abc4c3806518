"""Kinematics of the multicopter model: where the vehicle goes in one tick, and how it turns.

Why apart from the sequencing: the point mass with its limits (sqrt-controller braking, corner
rounding on an arc, a velocity controller that learns and fights constant wind, a smooth GPS
error) is the physics; which mission item it flies is the autopilot's logic (mission.fly.vehicle).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

STRAIGHT = math.radians(0.5)  # half-deflection below which a corner is flown straight through
TURN_ACCEL_SHARE = 0.7  # of the acceleration limit, spent turning (the rest holds the arc)
STOP_SPEED = 0.3  # m/s: a stopping waypoint counts as reached only once this slow
_POS_GAIN = 2.0  # 1/s: linear gain of the sqrt controller near a target (ArduPilot's P)
_WIND_TAU = 2.0  # s: how fast the velocity controller learns the wind (its integrator)
_GPS_TAU = 10.0  # s: correlation time of the GPS position error
_GPS_FILTER_TAU = 2.0  # s: smoothing of that error by the estimator

Point = tuple[float, float, float]


@dataclass(frozen=True)
class VehicleParams:
    """Flight limits; defaults are ArduPilot Copter's (WPNAV_*, LAND_*, RTL_ALT)."""

    speed: float = 5.0  # horizontal cruise speed, m/s (WPNAV_SPEED; DO_CHANGE_SPEED changes it)
    max_speed: float = 15.0  # cap on any commanded horizontal speed, m/s
    accel: float = 2.0  # horizontal acceleration limit, m/s^2
    climb_rate: float = 2.5  # m/s (WPNAV_SPEED_UP)
    descent_rate: float = 1.5  # m/s (WPNAV_SPEED_DN)
    accel_z: float = 1.0  # vertical acceleration limit, m/s^2 (WPNAV_ACCEL_Z)
    land_speed: float = 0.5  # final descent rate, m/s (LAND_SPEED)
    land_alt_low: float = 10.0  # below this the descent slows to land_speed, m (LAND_ALT_LOW)
    acceptance_radius: float = 2.0  # waypoint radius when p2 is 0, m (WPNAV_RADIUS)
    rtl_alt: float = 15.0  # minimum return altitude, m (RTL_ALT)
    takeoff_tolerance: float = 0.3  # takeoff is complete this close to its altitude, m
    min_alt: float = 1.0  # lowest target altitude above home the model accepts, m
    max_airspeed: float = (
        20.0  # lean-angle limit on air-relative speed (sets the wind it can fight)
    )
    takeoff_alt: float = 2.5  # takeoff command without an altitude, m (MIS_TAKEOFF_ALT)
    battery_mah: float = 5200.0  # capacity (BATT_CAPACITY); about 20 minutes at hover
    cells: int = 4  # in series (BAT1_N_CELLS)
    tick: float = 0.1  # longest integration step, s


@dataclass
class Leg:
    """Fly the straight 3-D line origin -> target, reaching it at v_end (0: stop there)."""

    origin: Point
    target: Point
    radius: float
    v_end: float = 0.0
    stop: bool = True  # must also be nearly still to count as reached (not for climbs)
    u: Point = (0.0, 0.0, 0.0)
    length: float = 0.0

    def __post_init__(self) -> None:
        d = [t - o for t, o in zip(self.target, self.origin)]
        self.length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if self.length > 1e-6:
            self.u = (d[0] / self.length, d[1] / self.length, d[2] / self.length)


@dataclass
class Hold:
    """Hold a point for `duration` seconds (inf: until told otherwise)."""

    point: Point
    duration: float
    until: float = math.inf


@dataclass
class Arc:
    """Turn onto the next leg along a circle tangent to both legs, at constant speed.

    Why: a multicopter passing a waypoint cuts the corner on the inside; flying straight to the
    waypoint and then turning would swing outside the corner (outside the area, into obstacles).
    """

    cx: float
    cy: float
    r: float
    sign: float  # +1 counter-clockwise (left turn), -1 clockwise
    speed: float
    end: Point  # tangent point on the next leg
    out: tuple[float, float]  # horizontal direction of the next leg


@dataclass
class Land:
    """Descend at (x, y) until touchdown."""

    x: float
    y: float


Activity = Leg | Hold | Arc | Land


def horizontal(leg: Leg) -> tuple[float, float, float] | None:
    """Unit horizontal direction and horizontal length of a leg (None if it is vertical)."""
    dx, dy = leg.target[0] - leg.origin[0], leg.target[1] - leg.origin[1]
    length = math.hypot(dx, dy)
    return (dx / length, dy / length, length) if length > 1e-3 else None


def sqrt_speed(error: float, accel: float) -> float:
    """ArduPilot's sqrt controller: the speed that brakes to a stop over `error` metres."""
    linear = accel / (_POS_GAIN * _POS_GAIN)
    mag = abs(error)
    speed = _POS_GAIN * mag if mag <= linear else math.sqrt(2.0 * accel * (mag - 0.5 * linear))
    return math.copysign(speed, error)


def turn_arc(leg: Leg | None, nxt: Activity | None, corner: Point) -> Arc | None:
    """The arc from a fly-through leg onto the next one, or None (stopped, or straight on)."""
    if leg is None or leg.v_end <= 0.0 or not isinstance(nxt, Leg):
        return None
    ah, bh = horizontal(leg), horizontal(nxt)
    if ah is None or bh is None:
        return None
    cross = ah[0] * bh[1] - ah[1] * bh[0]
    half = 0.5 * math.acos(max(-1.0, min(1.0, ah[0] * bh[0] + ah[1] * bh[1])))
    if half < STRAIGHT:
        return None
    sign = 1.0 if cross > 0.0 else -1.0
    turn = leg.radius / math.tan(half)
    start = (corner[0] - ah[0] * leg.radius, corner[1] - ah[1] * leg.radius)
    cx, cy = start[0] - sign * ah[1] * turn, start[1] + sign * ah[0] * turn
    end = (corner[0] + bh[0] * leg.radius, corner[1] + bh[1] * leg.radius, corner[2])
    return Arc(cx, cy, turn, sign, leg.v_end, end, (bh[0], bh[1]))


class Body:
    """The point mass: true position, air velocity, wind and its estimate, GPS error, limits."""

    def __init__(
        self, params: VehicleParams, wind: tuple[float, float], gps_noise_m: float, seed: int
    ) -> None:
        self.params = params
        self.wind = (float(wind[0]), float(wind[1]))
        self.gps_noise_m = float(gps_noise_m)
        self._rng = random.Random(seed)
        self.pos = [0.0, 0.0, 0.0]  # true east, north, up (m from home)
        self.vel = [0.0, 0.0, 0.0]  # air-relative velocity (ground velocity = this + wind)
        self.wind_est = [0.0, 0.0]
        self._noise = [0.0, 0.0]  # position error the estimate carries (east, north)
        self._drift = [0.0, 0.0]
        self.heading = 0.0
        self.landed = True
        self.distance_m = 0.0
        self.accel = (0.0, 0.0, 0.0)  # east, north, up, m/s^2 over the last tick (for attitude)
        self.speed = min(params.speed, params.max_speed)  # DO_CHANGE_SPEED changes these three
        self.climb = params.climb_rate
        self.descent = params.descent_rate

    def set_params(self, params: VehicleParams) -> None:
        """New limits (a parameter set): the cruise, climb and descent speeds start from them."""
        self.params = params
        self.speed = min(params.speed, params.max_speed)
        self.climb = params.climb_rate
        self.descent = params.descent_rate

    def change_speed(self, kind: int | None, speed: float) -> bool:
        """DO_CHANGE_SPEED (item or command): p1 2 climb, 3 descent, else (0 air, 1 ground, NaN)
        the horizontal speed, capped at max_speed; False (no change) unless speed > 0 (and, for
        a vertical rate, finite)."""
        if not speed > 0.0 or (kind in (2, 3) and math.isinf(speed)):
            return False
        if kind == 2:
            self.climb = speed
        elif kind == 3:
            self.descent = speed
        else:  # no airspeed sensor modelled: air and ground speed alike
            self.speed = min(speed, self.params.max_speed)
        return True

    def estimate(self) -> list[float]:
        """The position estimate (east, north, up): truth plus the GPS error."""
        p = self.pos
        return [p[0] + self._noise[0], p[1] + self._noise[1], p[2]]

    def ground_speed2(self) -> float:
        v, w = self.vel, self.wind
        return (v[0] + w[0]) ** 2 + (v[1] + w[1]) ** 2 + v[2] ** 2

    def stop(self) -> None:
        """Touchdown: still, and the wind estimate starts again at the next takeoff."""
        self.vel = [0.0, 0.0, 0.0]
        self.accel = (0.0, 0.0, 0.0)
        self.wind_est = [0.0, 0.0]
        self.landed = True

    def update_noise(self, h: float) -> None:
        """A smooth, slowly wandering position error of standard deviation gps_noise_m.

        A Gauss-Markov (Ornstein-Uhlenbeck) drift seen through the estimator's low-pass filter:
        the raw process alone jumps every tick, which no EKF output does.
        """
        a = math.exp(-h / _GPS_TAU)
        scale = self.gps_noise_m * math.sqrt(
            (_GPS_TAU + _GPS_FILTER_TAU) / _GPS_TAU
        )  # filter's variance loss
        b = scale * math.sqrt(1.0 - a * a)
        k = 1.0 - math.exp(-h / _GPS_FILTER_TAU)
        g, drift, noise = self._rng.gauss, self._drift, self._noise
        for i in (0, 1):
            drift[i] = a * drift[i] + b * g(0.0, 1.0)
            noise[i] += (drift[i] - noise[i]) * k

    def desired_velocity(self, act: Activity, est: list[float], h: float) -> tuple[float, ...]:
        """Ground velocity the guidance wants, and the horizontal track direction (0, 0: none)."""
        if isinstance(act, Leg) and act.length > 1e-6:
            return self._follow_leg(act, est, h)
        if isinstance(act, Arc):
            return self._follow_arc(act, est)
        if isinstance(act, Land):
            vx, vy, _ = self._hold_velocity((act.x, act.y, est[2]), est)
            rate = self.descent if est[2] > self.params.land_alt_low else self.params.land_speed
            return vx, vy, -rate, 0.0, 0.0
        point = act.point if isinstance(act, Hold) else act.target
        return (*self._hold_velocity(point, est), 0.0, 0.0)

    def _hold_velocity(
        self, point: Sequence[float], est: list[float]
    ) -> tuple[float, float, float]:
        dx, dy, dz = point[0] - est[0], point[1] - est[1], point[2] - est[2]
        dist = math.hypot(dx, dy)
        vx = vy = 0.0
        if dist > 1e-9:
            speed = min(sqrt_speed(dist, self.params.accel), self.speed)
            vx, vy = speed * dx / dist, speed * dy / dist
        vz = sqrt_speed(dz, self.params.accel_z)
        return vx, vy, min(max(vz, -self.descent), self.climb)

    def line_limits(self, u: Point) -> tuple[float, float]:
        """Speed and acceleration along a 3-D direction that keep every axis within its limit."""
        horiz, vert = math.hypot(u[0], u[1]), abs(u[2])
        speed = accel = math.inf
        if horiz > 1e-9:
            speed, accel = self.speed / horiz, self.params.accel / horiz
        if vert > 1e-9:
            rate = self.climb if u[2] > 0 else self.descent
            speed, accel = min(speed, rate / vert), min(accel, self.params.accel_z / vert)
        return speed, accel

    def corner(
        self, origin: Point, target: Point, after: Point, radius: float, after_radius: float
    ) -> tuple[float, float]:
        """(speed, radius) to pass `target` flying on to `after` (whose own radius is
        `after_radius`): the turn is an arc tangent to both legs `radius` metres from the corner
        (shrunk to half of either leg), flown at the speed its lateral acceleration allows and
        no faster than the next leg can brake from before its own turn. (0, radius): stop.

        Why the braking bound: ArduPilot plans every leg's S-curve to stop at its destination
        and only blends the corner inside that plan (libraries/AC_WPNav/AC_WPNav.cpp,
        set_wp_destination / advance_wp_target_along_track with SCurve::calculate_track), so a
        short leg is entered slowly; entering it at the corner speed of a long lane overshoots
        the next turn by metres.
        """
        a = Leg(origin, target, 0.0)
        b = Leg(target, after, 0.0)
        ah, bh = horizontal(a), horizontal(b)
        if ah is None or bh is None:
            return 0.0, radius
        vmax = min(self.line_limits(a.u)[0], self.line_limits(b.u)[0])
        half = 0.5 * math.acos(max(-1.0, min(1.0, ah[0] * bh[0] + ah[1] * bh[1])))
        if half >= STRAIGHT:
            radius = min(radius, 0.5 * ah[2], 0.5 * bh[2])
            turn = radius / math.tan(half)
            vmax = min(vmax, math.sqrt(TURN_ACCEL_SHARE * self.params.accel * turn))
        # The next leg starts `radius` past this corner and its own turn (or stop) begins at most
        # min(after_radius, half the leg) before its end: brake to a standstill in between.
        room = bh[2] - (radius if half >= STRAIGHT else 0.0) - min(after_radius, 0.5 * bh[2])
        brake = math.sqrt(2.0 * self.line_limits(b.u)[1] * max(room, 0.0))
        if brake < STOP_SPEED:  # no room to fly through: stop rather than crawl around the arc
            return 0.0, radius
        return min(vmax, brake), radius

    def _follow_leg(self, leg: Leg, est: list[float], h: float) -> tuple[float, ...]:
        u, o = leg.u, leg.origin
        rx, ry, rz = est[0] - o[0], est[1] - o[1], est[2] - o[2]
        s = rx * u[0] + ry * u[1] + rz * u[2]
        ex, ey, ez = rx - s * u[0], ry - s * u[1], rz - s * u[2]
        vmax, amax = self.line_limits(u)
        v, w = self.vel, self.wind
        closing = (v[0] + w[0]) * u[0] + (v[1] + w[1]) * u[1] + v[2] * u[2]
        remaining = (
            leg.length - s - 0.5 * h * max(closing, 0.0)
        )  # where this tick's braking takes effect
        if leg.v_end > 0.0:
            ahead = max(remaining - leg.radius, 0.0)
            along = math.sqrt(leg.v_end * leg.v_end + 2.0 * amax * ahead)
        else:
            along = sqrt_speed(remaining, amax)
        along = max(min(along, vmax), -vmax)
        # Back to the line along a braking curve, so a turn onto a new leg does not overshoot it.
        eh = math.hypot(ex, ey)
        k = min(sqrt_speed(eh, self.params.accel), self.speed) / eh if eh > 1e-9 else 0.0
        cz = sqrt_speed(-ez, self.params.accel_z)
        horiz = math.hypot(u[0], u[1])
        ux, uy = (u[0] / horiz, u[1] / horiz) if horiz > 1e-6 else (0.0, 0.0)
        return along * u[0] - k * ex, along * u[1] - k * ey, along * u[2] + cz, ux, uy

    def _follow_arc(self, arc: Arc, est: list[float]) -> tuple[float, ...]:
        rx, ry = est[0] - arc.cx, est[1] - arc.cy
        dist = math.hypot(rx, ry) or 1e-9
        nx, ny = rx / dist, ry / dist
        tx, ty = -arc.sign * ny, arc.sign * nx
        radial = sqrt_speed(arc.r - dist, self.params.accel)
        vz = sqrt_speed(arc.end[2] - est[2], self.params.accel_z)
        return arc.speed * tx + radial * nx, arc.speed * ty + radial * ny, vz, tx, ty

    def move(self, h: float, desired: tuple[float, ...], landing: bool) -> bool:
        """Accelerate the air velocity toward desired - wind estimate, then integrate; True on
        touchdown (on the ground while landing or descending).

        When the acceleration limit binds, the correction across the track comes first (as a
        position controller that keeps the vehicle on its line), the rest goes along it.
        """
        p, v, w = self.params, self.vel, self.wind
        if self.landed and desired[2] <= 0.0:
            return False
        we = self.wind_est
        ax, ay = desired[0] - we[0] - v[0], desired[1] - we[1] - v[1]
        max_dv = p.accel * h
        mag = math.hypot(ax, ay)
        if mag > max_dv:
            ux, uy = desired[3], desired[4]
            along = ax * ux + ay * uy
            px, py = ax - along * ux, ay - along * uy
            perp = math.hypot(px, py)
            if perp >= max_dv:
                ax, ay = px * max_dv / perp, py * max_dv / perp
            elif ux or uy:
                along = math.copysign(
                    min(abs(along), math.sqrt(max_dv * max_dv - perp * perp)), along
                )
                ax, ay = px + along * ux, py + along * uy
            else:
                ax, ay = ax * max_dv / mag, ay * max_dv / mag
        nx, ny = v[0] + ax, v[1] + ay
        air = math.hypot(nx, ny)
        if air > p.max_airspeed:
            nx, ny = nx * p.max_airspeed / air, ny * p.max_airspeed / air
        dvz = desired[2] - v[2]
        max_dz = p.accel_z * h
        nz = v[2] + (dvz if -max_dz <= dvz <= max_dz else math.copysign(max_dz, dvz))
        dx = (v[0] + nx) * 0.5 * h + w[0] * h
        dy = (v[1] + ny) * 0.5 * h + w[1] * h
        self.pos[0] += dx
        self.pos[1] += dy
        self.pos[2] += (v[2] + nz) * 0.5 * h
        self.accel = ((nx - v[0]) / h, (ny - v[1]) / h, (nz - v[2]) / h)
        v[0], v[1], v[2] = nx, ny, nz
        self.distance_m += math.hypot(dx, dy)
        if self.landed:
            self.landed = False
        k = 1.0 - math.exp(-h / _WIND_TAU)
        we[0] += (w[0] - we[0]) * k
        we[1] += (w[1] - we[1]) * k
        gx, gy = nx + w[0], ny + w[1]
        if gx * gx + gy * gy > 0.09:
            self.heading = math.degrees(math.atan2(gx, gy)) % 360.0
        if self.pos[2] <= 0.0:
            self.pos[2] = 0.0
            return landing or v[2] < 0.0
        return False

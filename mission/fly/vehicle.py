"""A kinematic multicopter that flies a MAVLink mission the way ArduPilot Copter (or PX4) would.

Why a model and not SITL: a planner needs flight time, the track and where every beacon broadcast
happens, for thousands of waypoints, in seconds and without a network. The model is a point mass
with the limits that shape a real flight: cruise speed, horizontal and vertical acceleration, climb
and descent rates, a trapezoidal speed profile on every leg (sqrt-controller braking, as ArduPilot's
position controller), turns cut on the inside (a waypoint without hold time is passed on an arc
tangent to both legs, one acceptance radius from the corner, at the speed its lateral acceleration
allows), constant wind that the velocity controller learns and fights, and GPS noise (a smooth
Gauss-Markov drift of the position estimate, which navigation and telemetry both use).
Integration: ticks of at most params.tick (0.1 s), cheap enough for > 1000x real time offline.

API, used by `mission.fly.sim` (offline) and by the link helper's MAVLink vehicle (sim-vehicle):

    v = Vehicle(home=(lat, lon, alt_amsl), params=VehicleParams(), seed=0, wind=(east, north),
                gps_noise_m=0.0, firmware="ardupilot")     # or Vehicle.for_mission(mission, ...)
    v.load(items)        # the list the autopilot stores. ArduPilot: item 0 is home (never flown,
                         # as MAVSDK uploads it); PX4: item 0 is the first mission item.
                         # Sequence numbers (events, current_seq, DO_JUMP p1) index this list.
    v.arm() -> bool      # only on the ground
    v.start_mission(first=None) -> bool   # MISSION_START: needs armed and a mission; mode AUTO
    v.set_mode("AUTO" | "GUIDED" | "LOITER" | "RTL" | "LAND" | "STABILIZE") -> bool
    v.takeoff(alt_rel) -> bool             # GUIDED takeoff (armed, on the ground)
    v.goto(lat, lon, alt_rel) -> bool      # GUIDED reposition (airborne)
    v.return_to_launch() ; v.land() ; v.disarm(force=False) ; v.set_current(seq) ; v.clear()
    events = v.step(dt)  # advance simulated time by dt (any size; integrates in ticks <= params.tick)
    v.state              # VehicleState snapshot (lat/lon of the position estimate, NED velocity)
    v.local_position     # (east, north, up) metres from home, cheap (for 10 Hz sampling)
    v.ground_velocity    # (east, north, up) m/s ; v.heading_deg ; v.mission_state ; v.time_s
    v.frame              # geo.frame.LocalFrame centred on home: local metres <-> lat/lon
    v.warnings           # texts about items the model could not fly as written

Events (Event.kind): 'current_changed' (seq: the NAV item now being flown; send MISSION_CURRENT),
'item_reached' (seq: NAV item completed after its hold time, or DO item executed; send
MISSION_ITEM_REACHED), 'beacon' (seq: the DO item that caused it; detail: command, name, kind
'camera'|'relay'|'servo'|'script', index = running broadcast count from 1, and relay/servo/script
fields), 'landed' (touchdown; the vehicle disarms), 'mission_finished' (MISSION_CURRENT with
mission_state COMPLETE), 'loitering' (seq: the NAV item now holds its position with no end, as
NAV_LOITER_UNLIM does once reached; no autopilot reports this item reached, so nothing is sent, but
an offline flight has nothing left to wait for), 'warning' (detail['text']; e.g. STATUSTEXT).

Mission semantics (ArduPilot Copter unless noted): NAV_TAKEOFF climbs vertically; NAV_WAYPOINT
flies a straight 3-D line from the previous destination, holds p1 seconds, uses p2 as acceptance
radius when > 0 (it is reached once within that radius, and for a stop also below 0.3 m/s), and
is flown through without stopping when it has no hold time and the next NAV item is a waypoint or
loiter; lat = lon = 0 means "here", alt 0 (relative frames) "this altitude". At the end of the
mission the vehicle hovers in AUTO (or stays landed, disarmed, after a LAND / RTL).
NAV_LOITER_TIME holds p1 s at its position; NAV_RETURN_TO_LAUNCH climbs to rtl_alt, flies home and
lands; NAV_LAND flies to its position (if given) and descends (land_speed below land_alt_low).
DO items run when the NAV item before them completes. DO_CHANGE_SPEED (p1 0/1 horizontal, 2 climb,
3 descent; p2 m/s, <= 0 no change); DO_JUMP (p1 target seq, p2 repeats, -1 forever). Beacons:
DO_SET_CAM_TRIGG_DIST (p1 N m: a broadcast whenever the position is N m from the last one, as both
autopilots measure it; 0 stops; p3 = 1 broadcasts once now), DO_DIGICAM_CONTROL (p5 = 1),
IMAGE_START_CAPTURE (p2 interval s, p3 count, 0 = until IMAGE_STOP_CAPTURE), DO_SET_RELAY,
DO_REPEAT_RELAY (p2 cycles, p3 period s), DO_SET_SERVO, DO_REPEAT_SERVO (p3 cycles, p4 period),
DO_SEND_SCRIPT_MESSAGE. PX4 has no relay, servo or script commands: it skips them (a warning).
Altitudes: frames 0/5 are AMSL (minus home), 3/6 relative, 10/11 terrain (flat ground assumed);
targets below params.min_alt are raised to it, with a warning. The ground is flat at home altitude.
NaN params (QGroundControl writes null for them) mean what MAVLink gives them: "the current or
default value": NaN lat/lon is "here", NaN alt "this altitude" (takeoff: as alt 0), NaN times,
turns and radii are 0 / the default, DO_CHANGE_SPEED with NaN type sets the ground speed and with
NaN speed changes nothing, DO_SET_CAM_TRIGG_DIST with NaN distance keeps the current one,
IMAGE_START_CAPTURE with NaN interval / count takes 0 (one shot / until stopped). An item that
cannot be flown without a value (DO_JUMP target or count, relay, servo, PWM, cycles, period,
script id) is skipped with a warning, never a crash.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from geo.frame import LocalFrame
from mission.model import FRAME_GLOBAL, Mission, MissionItem

MODES = ("STABILIZE", "GUIDED", "AUTO", "LOITER", "RTL", "LAND")

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TURNS = mavlink.MAV_CMD_NAV_LOITER_TURNS
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
NAV_SPLINE_WAYPOINT = mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY
DO_JUMP = mavlink.MAV_CMD_DO_JUMP
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
DO_SET_CAM_TRIGG_DIST = mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST
DO_DIGICAM_CONTROL = mavlink.MAV_CMD_DO_DIGICAM_CONTROL
IMAGE_START_CAPTURE = mavlink.MAV_CMD_IMAGE_START_CAPTURE
IMAGE_STOP_CAPTURE = mavlink.MAV_CMD_IMAGE_STOP_CAPTURE
DO_SET_RELAY = mavlink.MAV_CMD_DO_SET_RELAY
DO_REPEAT_RELAY = mavlink.MAV_CMD_DO_REPEAT_RELAY
DO_SET_SERVO = mavlink.MAV_CMD_DO_SET_SERVO
DO_REPEAT_SERVO = mavlink.MAV_CMD_DO_REPEAT_SERVO
DO_SEND_SCRIPT_MESSAGE = mavlink.MAV_CMD_DO_SEND_SCRIPT_MESSAGE

# NAV commands after which a waypoint is flown through (the next leg starts at that waypoint).
_FLY_THROUGH_NEXT = {NAV_WAYPOINT, NAV_SPLINE_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM, NAV_LOITER_TURNS}
_NAV_COMMANDS = {
    NAV_WAYPOINT, NAV_SPLINE_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME,
    NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, NAV_DELAY,
}
_KEEP_ALT_WHEN_ZERO = {NAV_WAYPOINT, NAV_SPLINE_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM, NAV_LOITER_TURNS}
_ARDUPILOT_ONLY = {DO_SET_RELAY, DO_REPEAT_RELAY, DO_SET_SERVO, DO_REPEAT_SERVO, DO_SEND_SCRIPT_MESSAGE}
_AMSL_FRAMES = {mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT}
_TERRAIN_FRAMES = {mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
# Params (1-based) a DO item cannot run without: NaN or infinite there, it is skipped with a warning.
_REQUIRED_PARAMS = {
    DO_SET_RELAY: (1, 2), DO_SET_SERVO: (1, 2), DO_REPEAT_RELAY: (1, 2, 3), DO_REPEAT_SERVO: (1, 2, 3, 4),
    DO_SEND_SCRIPT_MESSAGE: (1,),
}

MISSION_STATE_NO_MISSION = 1  # MAVLink MISSION_STATE values, reported in VehicleState.mission_state
MISSION_STATE_NOT_STARTED = 2
MISSION_STATE_ACTIVE = 3
MISSION_STATE_PAUSED = 4
MISSION_STATE_COMPLETE = 5

_STRAIGHT = math.radians(0.5)  # half-deflection below which a corner is flown straight through
_TURN_ACCEL_SHARE = 0.7  # of the acceleration limit, spent turning (the rest holds the arc)
_STOP_SPEED = 0.3  # m/s: a stopping waypoint counts as reached only once this slow
_POS_GAIN = 2.0  # 1/s: linear gain of the sqrt controller near a target (ArduPilot's P)
_WIND_TAU = 2.0  # s: how fast the velocity controller learns the wind (its integrator)
_GPS_TAU = 10.0  # s: correlation time of the GPS position error
_GPS_FILTER_TAU = 2.0  # s: smoothing of that error by the estimator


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
    max_airspeed: float = 20.0  # lean-angle limit on air-relative speed (sets the wind it can fight)
    tick: float = 0.1  # longest integration step, s


@dataclass(frozen=True)
class VehicleState:
    """What telemetry reports: the autopilot's position estimate and NED velocity."""

    time_s: float
    lat: float
    lon: float
    alt_rel: float  # m above home
    alt_amsl: float
    vn: float  # m/s north
    ve: float  # m/s east
    vd: float  # m/s down (MAVLink sign)
    ground_speed: float
    heading_deg: float  # 0..360, direction of travel (kept while hovering)
    armed: bool
    mode: str
    landed: bool
    current_seq: int  # NAV item being flown (or the one to start from)
    mission_state: int  # MISSION_STATE_* (MAVLink values)
    mission_count: int
    distance_m: float  # horizontal distance flown (true track)


@dataclass(frozen=True)
class Event:
    """Something a ground station hears about; position is the estimate at that instant."""

    kind: str
    time_s: float
    seq: int
    lat: float
    lon: float
    alt_rel: float
    detail: dict[str, Any] = field(default_factory=dict)


def onboard_items(mission: Mission) -> list[MissionItem]:
    """The list the autopilot stores after an upload: ArduPilot keeps home as item 0."""
    items = list(mission.items)
    if mission.firmware == "ardupilot":
        lat, lon, alt = mission.home
        items.insert(0, MissionItem(NAV_WAYPOINT, FRAME_GLOBAL, (0, 0, 0, 0, lat, lon, alt)))
    return items


def _horizontal(leg: "_Leg") -> tuple[float, float, float] | None:
    """Unit horizontal direction and horizontal length of a leg (None if it is vertical)."""
    dx, dy = leg.target[0] - leg.origin[0], leg.target[1] - leg.origin[1]
    length = math.hypot(dx, dy)
    return (dx / length, dy / length, length) if length > 1e-3 else None


def _sqrt_speed(error: float, accel: float) -> float:
    """ArduPilot's sqrt controller: the speed that brakes to a stop over `error` metres."""
    linear = accel / (_POS_GAIN * _POS_GAIN)
    mag = abs(error)
    speed = _POS_GAIN * mag if mag <= linear else math.sqrt(2.0 * accel * (mag - 0.5 * linear))
    return math.copysign(speed, error)


def _param(value: float, default: float) -> float:
    """A float param; NaN (QGroundControl's null) means MAVLink's "use the current / default value"."""
    return default if math.isnan(value) else float(value)


def _whole(value: float) -> int | None:
    """An integer param (index, count, PWM); None when it is no finite number to act on."""
    return int(value) if math.isfinite(value) else None


def _command_name(command: int) -> str:
    """MAV_CMD name without its prefix, for events and warnings (the number if the dialect lacks it)."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


@dataclass
class _Leg:
    """Fly the straight 3-D line origin -> target, reaching it at v_end (0: stop there)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    radius: float
    v_end: float = 0.0
    stop: bool = True  # must also be nearly still to count as reached (not for climbs)
    u: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length: float = 0.0

    def __post_init__(self) -> None:
        d = [t - o for t, o in zip(self.target, self.origin)]
        self.length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if self.length > 1e-6:
            self.u = (d[0] / self.length, d[1] / self.length, d[2] / self.length)


@dataclass
class _Hold:
    """Hold a point for `duration` seconds (inf: until told otherwise)."""

    point: tuple[float, float, float]
    duration: float
    until: float = math.inf


@dataclass
class _Arc:
    """Turn onto the next leg along a circle tangent to both legs, at constant speed.

    Why: a multicopter passing a waypoint cuts the corner on the inside; flying straight to the
    waypoint and then turning would swing outside the corner (outside the area, into obstacles).
    """

    cx: float
    cy: float
    r: float
    sign: float  # +1 counter-clockwise (left turn), -1 clockwise
    speed: float
    end: tuple[float, float, float]  # tangent point on the next leg
    out: tuple[float, float]  # horizontal direction of the next leg


@dataclass
class _Land:
    """Descend at (x, y) until touchdown."""

    x: float
    y: float


@dataclass
class _Timer:
    """A beacon that repeats: IMAGE_START_CAPTURE, DO_REPEAT_RELAY, DO_REPEAT_SERVO."""

    next_time: float
    period: float
    remaining: float  # inf: until stopped
    seq: int
    command: int
    detail: dict[str, Any]


class Vehicle:
    """Point-mass multicopter executing MAVLink missions (see the module docstring for the API)."""

    def __init__(
        self,
        home: tuple[float, float, float],
        params: VehicleParams | None = None,
        seed: int = 0,
        wind: tuple[float, float] = (0.0, 0.0),
        gps_noise_m: float = 0.0,
        firmware: str = "ardupilot",
    ) -> None:
        if firmware not in ("ardupilot", "px4"):
            raise ValueError(f"firmware must be 'ardupilot' or 'px4', not {firmware!r}")
        self.home = (float(home[0]), float(home[1]), float(home[2]))
        self.params = params or VehicleParams()
        self.firmware = firmware
        self.frame = LocalFrame(self.home[0], self.home[1])
        self.wind = (float(wind[0]), float(wind[1]))
        self.gps_noise_m = float(gps_noise_m)
        self._rng = random.Random(seed)
        self.warnings: list[str] = []
        self.items: tuple[MissionItem, ...] = ()
        self._targets: list[tuple[float, float, float]] = []  # east, north, up; nan: "here"
        self.time_s = 0.0
        self.armed = False
        self.mode = "STABILIZE"
        self.landed = True
        self.distance_m = 0.0
        self._pos = [0.0, 0.0, 0.0]  # true east, north, up (m from home)
        self._vel = [0.0, 0.0, 0.0]  # air-relative velocity (ground velocity = this + wind)
        self._wind_est = [0.0, 0.0]
        self._noise = [0.0, 0.0]  # position error the estimate carries (east, north)
        self._drift = [0.0, 0.0]
        self._heading = 0.0
        self._speed = min(self.params.speed, self.params.max_speed)
        self._climb = self.params.climb_rate
        self._descent = self.params.descent_rate
        self._events: list[Event] = []
        self._reset_mission()

    @classmethod
    def for_mission(cls, mission: Mission, params: VehicleParams | None = None, **kwargs: Any) -> "Vehicle":
        """A vehicle at the mission's home, holding its items, at its cruise speed by default."""
        if params is None:
            params = VehicleParams(speed=mission.cruise_speed)
        vehicle = cls(mission.home, params, firmware=mission.firmware, **kwargs)
        vehicle.load(onboard_items(mission))
        return vehicle

    # ---- mission storage -------------------------------------------------------------------
    @property
    def first_seq(self) -> int:
        """Sequence number of the first flown item: ArduPilot's item 0 is home."""
        return 1 if self.firmware == "ardupilot" else 0

    def _reset_mission(self) -> None:
        self.current_seq = self.first_seq
        self._mission_state = MISSION_STATE_NOT_STARTED if self._has_mission() else MISSION_STATE_NO_MISSION
        self._jumps: dict[int, int] = {}
        self._plan: list[Any] = []  # activities of the current NAV item or mode
        self._nav_seq: int | None = None
        self._last_dest: tuple[float, float, float] | None = None
        self._last_leg: _Leg | None = None  # the leg just completed (a fly-through one turns into an arc)
        self._trigg_dist = 0.0
        self._trigg_seq = -1
        self._trigg_last: tuple[float, float] | None = None
        self._timers: list[_Timer] = []
        self._broadcasts = 0

    def _has_mission(self) -> bool:
        return len(self.items) > self.first_seq

    def load(self, items: Sequence[MissionItem]) -> None:
        """Store a mission (replaces the old one); positions are projected once, here."""
        self.items = tuple(items)
        lats = np.array([it.lat for it in self.items], dtype=float)
        lons = np.array([it.lon for it in self.items], dtype=float)
        xs, ys = self.frame.to_local(lons, lats) if self.items else (np.zeros(0), np.zeros(0))
        self._targets = []
        for seq, it in enumerate(self.items):
            here = (it.lat == 0.0 and it.lon == 0.0) or math.isnan(it.lat) or math.isnan(it.lon)
            x, y = (math.nan, math.nan) if here else (float(xs[seq]), float(ys[seq]))
            alt = self._alt_of(seq, it) if it.command in _NAV_COMMANDS and seq >= self.first_seq else math.nan
            self._targets.append((x, y, alt))
        self._reset_mission()
        if self.mode == "AUTO" and self.armed:
            self._set_plan_hold()

    def clear(self) -> None:
        """MISSION_CLEAR_ALL: forget the mission; in AUTO the vehicle holds where it is."""
        self.load(())

    def _alt_of(self, seq: int, item: MissionItem) -> float:
        """Target altitude above home for a NAV item's frame; nan means 'keep the current one'."""
        given = not math.isnan(item.alt)
        alt = float(item.alt) if given else 0.0  # NaN, in any frame, as a relative 0
        if item.frame in _AMSL_FRAMES and given:
            alt -= self.home[2]
        elif alt == 0.0 and item.command in _KEEP_ALT_WHEN_ZERO:
            return math.nan
        elif item.frame in _TERRAIN_FRAMES:
            self._warn(f"item {seq}: terrain frame flown over flat ground at home altitude")
        if item.command in (NAV_LAND, NAV_RETURN_TO_LAUNCH, NAV_DELAY):  # their alt is not a target
            return alt
        if alt < self.params.min_alt:
            self._warn(
                f"item {seq}: target altitude {alt:.1f} m above home is below ground clearance; "
                f"flown at {self.params.min_alt:g} m"
            )
            alt = self.params.min_alt
        return alt

    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        self._emit("warning", self.current_seq, text=text)

    # ---- commands --------------------------------------------------------------------------
    def arm(self) -> bool:
        """Arm on the ground; in AUTO this starts the mission, as ArduPilot does."""
        if not self.landed:
            return self.armed
        self.armed = True
        if self.mode == "AUTO":
            self._enter_auto(restart=False)
        return True

    def disarm(self, force: bool = False) -> bool:
        """Disarm: refused in the air unless forced (then the vehicle drops to the ground)."""
        if not self.landed and not force:
            return False
        self.armed = False
        self._plan = []
        if not self.landed:
            self._pos[2] = 0.0
            self._touchdown()
        return True

    def set_mode(self, mode: str) -> bool:
        """Change flight mode; refused for unknown modes and AUTO without a mission."""
        mode = mode.upper()
        if mode not in MODES or (mode == "AUTO" and not self._has_mission()):
            return False
        if mode == self.mode:
            return True
        if self.mode == "AUTO" and self._mission_state == MISSION_STATE_ACTIVE:
            self._mission_state = MISSION_STATE_PAUSED
        self.mode = mode
        if mode == "AUTO":
            if self.armed:
                self._enter_auto(restart=False)
        elif mode == "RTL":
            self._set_plan_rtl()
        elif mode == "LAND":
            x, y, _ = self._here()
            self._plan = [] if self.landed else [_Land(x, y)]
        else:
            self._set_plan_hold()
        return True

    def start_mission(self, first: int | None = None) -> bool:
        """MISSION_START: fly from `first` (default: the first item) in AUTO; needs armed."""
        if not self.armed or not self._has_mission():
            return False
        if first is not None:
            if not self.first_seq <= first < len(self.items):
                return False
            self.current_seq = first
        else:
            self.current_seq = self.first_seq
        self._mission_state = MISSION_STATE_NOT_STARTED
        self.mode = "AUTO"
        self._enter_auto(restart=True)
        return True

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: in an active mission, go there now; otherwise start there."""
        if not self.first_seq <= seq < len(self.items):
            return False
        self.current_seq = seq
        if self.mode == "AUTO" and self.armed:
            self._jumps.clear()
            self._advance(seq)
        else:
            self._emit("current_changed", seq)
        return True

    def takeoff(self, alt_rel: float) -> bool:
        """GUIDED takeoff to alt_rel metres above home (armed, on the ground)."""
        if not self.armed or not self.landed:
            return False
        self.mode = "GUIDED"
        x, y, z = self._here()
        alt = max(float(alt_rel), self.params.min_alt)
        climb = _Leg((x, y, z), (x, y, alt), self.params.takeoff_tolerance, stop=False)
        self._plan = [climb, _Hold((x, y, alt), math.inf)]
        return True

    def goto(self, lat: float, lon: float, alt_rel: float) -> bool:
        """GUIDED reposition: fly to a point and hold there (airborne only)."""
        if not self.armed or self.landed:
            return False
        self.mode = "GUIDED"
        xs, ys = self.frame.to_local(np.array([lon]), np.array([lat]))
        target = (float(xs[0]), float(ys[0]), max(float(alt_rel), self.params.min_alt))
        self._plan = [_Leg(self._here(), target, self.params.acceptance_radius), _Hold(target, math.inf)]
        return True

    def return_to_launch(self) -> bool:
        return self.set_mode("RTL")

    def land(self) -> bool:
        return self.set_mode("LAND")

    # ---- state -----------------------------------------------------------------------------
    @property
    def local_position(self) -> tuple[float, float, float]:
        """Estimated position: east, north, up metres from home."""
        e = self._estimate()
        return e[0], e[1], e[2]

    @property
    def ground_velocity(self) -> tuple[float, float, float]:
        """East, north, up ground velocity, m/s."""
        if self.landed:
            return 0.0, 0.0, 0.0
        return self._vel[0] + self.wind[0], self._vel[1] + self.wind[1], self._vel[2]

    @property
    def mission_state(self) -> int:
        return self._mission_state

    @property
    def heading_deg(self) -> float:
        """Direction of travel, 0..360 (kept while hovering)."""
        return self._heading

    @property
    def state(self) -> VehicleState:
        x, y, z = self._estimate()
        lon, lat = self.frame.to_wgs84(x, y)
        ve, vn, vu = self.ground_velocity
        return VehicleState(
            time_s=self.time_s, lat=float(lat), lon=float(lon), alt_rel=z, alt_amsl=z + self.home[2],
            vn=vn, ve=ve, vd=-vu, ground_speed=math.hypot(ve, vn), heading_deg=self._heading,
            armed=self.armed, mode=self.mode, landed=self.landed, current_seq=self.current_seq,
            mission_state=self._mission_state, mission_count=len(self.items), distance_m=self.distance_m,
        )

    def _estimate(self) -> list[float]:
        p = self._pos
        return [p[0] + self._noise[0], p[1] + self._noise[1], p[2]]

    def _emit(self, what: str, seq: int, at: Sequence[float] | None = None, t: float | None = None,
              **detail: Any) -> None:
        x, y, z = at if at is not None else self._estimate()
        lon, lat = self.frame.to_wgs84(x, y)
        self._events.append(Event(what, self.time_s if t is None else t, seq, float(lat), float(lon), z, detail))

    # ---- simulation ------------------------------------------------------------------------
    def step(self, dt: float) -> list[Event]:
        """Advance simulated time by dt seconds; returns what happened, in time order."""
        tick = self.params.tick
        remaining = float(dt)
        while remaining > 1e-12:
            h = tick if remaining > tick else remaining
            self._tick(h)
            remaining -= h
        events, self._events = self._events, []
        return events

    def _tick(self, h: float) -> None:
        if self.gps_noise_m > 0.0:
            self._update_noise(h)
        before = self._estimate()
        if self.armed and self._plan:
            self._move(h, self._desired_velocity(before, h))
        self.time_s += h
        if self.armed and self._plan:
            self._check_progress()
        if self._trigg_dist > 0.0:
            self._distance_trigger(before, h)
        if self._timers:
            self._run_timers()

    def _update_noise(self, h: float) -> None:
        """A smooth, slowly wandering position error of standard deviation gps_noise_m.

        A Gauss-Markov (Ornstein-Uhlenbeck) drift seen through the estimator's low-pass filter:
        the raw process alone jumps every tick, which no EKF output does.
        """
        a = math.exp(-h / _GPS_TAU)
        scale = self.gps_noise_m * math.sqrt((_GPS_TAU + _GPS_FILTER_TAU) / _GPS_TAU)  # filter's variance loss
        b = scale * math.sqrt(1.0 - a * a)
        k = 1.0 - math.exp(-h / _GPS_FILTER_TAU)
        g, drift, noise = self._rng.gauss, self._drift, self._noise
        for i in (0, 1):
            drift[i] = a * drift[i] + b * g(0.0, 1.0)
            noise[i] += (drift[i] - noise[i]) * k

    def _desired_velocity(self, est: list[float], h: float) -> tuple[float, ...]:
        """Ground velocity the guidance wants, and the horizontal track direction (0, 0: none)."""
        act = self._plan[0]
        if isinstance(act, _Leg) and act.length > 1e-6:
            return self._follow_leg(act, est, h)
        if isinstance(act, _Arc):
            return self._follow_arc(act, est)
        if isinstance(act, _Land):
            vx, vy, _ = self._hold_velocity((act.x, act.y, est[2]), est)
            rate = self._descent if est[2] > self.params.land_alt_low else self.params.land_speed
            return vx, vy, -rate, 0.0, 0.0
        point = act.point if isinstance(act, _Hold) else act.target
        return (*self._hold_velocity(point, est), 0.0, 0.0)

    def _hold_velocity(self, point: Sequence[float], est: list[float]) -> tuple[float, float, float]:
        dx, dy, dz = point[0] - est[0], point[1] - est[1], point[2] - est[2]
        dist = math.hypot(dx, dy)
        vx = vy = 0.0
        if dist > 1e-9:
            speed = min(_sqrt_speed(dist, self.params.accel), self._speed)
            vx, vy = speed * dx / dist, speed * dy / dist
        vz = _sqrt_speed(dz, self.params.accel_z)
        return vx, vy, min(max(vz, -self._descent), self._climb)

    def _line_limits(self, u: tuple[float, float, float]) -> tuple[float, float]:
        """Speed and acceleration along a 3-D direction that keep every axis within its limit."""
        horiz, vert = math.hypot(u[0], u[1]), abs(u[2])
        speed = accel = math.inf
        if horiz > 1e-9:
            speed, accel = self._speed / horiz, self.params.accel / horiz
        if vert > 1e-9:
            rate = self._climb if u[2] > 0 else self._descent
            speed, accel = min(speed, rate / vert), min(accel, self.params.accel_z / vert)
        return speed, accel

    def _follow_leg(self, leg: _Leg, est: list[float], h: float) -> tuple[float, ...]:
        u, o = leg.u, leg.origin
        rx, ry, rz = est[0] - o[0], est[1] - o[1], est[2] - o[2]
        s = rx * u[0] + ry * u[1] + rz * u[2]
        ex, ey, ez = rx - s * u[0], ry - s * u[1], rz - s * u[2]
        vmax, amax = self._line_limits(u)
        v, w = self._vel, self.wind
        closing = (v[0] + w[0]) * u[0] + (v[1] + w[1]) * u[1] + v[2] * u[2]
        remaining = leg.length - s - 0.5 * h * max(closing, 0.0)  # where this tick's braking takes effect
        if leg.v_end > 0.0:
            ahead = max(remaining - leg.radius, 0.0)
            along = math.sqrt(leg.v_end * leg.v_end + 2.0 * amax * ahead)
        else:
            along = _sqrt_speed(remaining, amax)
        along = max(min(along, vmax), -vmax)
        # Back to the line along a braking curve, so a turn onto a new leg does not overshoot it.
        eh = math.hypot(ex, ey)
        k = min(_sqrt_speed(eh, self.params.accel), self._speed) / eh if eh > 1e-9 else 0.0
        cz = _sqrt_speed(-ez, self.params.accel_z)
        horiz = math.hypot(u[0], u[1])
        ux, uy = (u[0] / horiz, u[1] / horiz) if horiz > 1e-6 else (0.0, 0.0)
        return along * u[0] - k * ex, along * u[1] - k * ey, along * u[2] + cz, ux, uy

    def _follow_arc(self, arc: _Arc, est: list[float]) -> tuple[float, ...]:
        rx, ry = est[0] - arc.cx, est[1] - arc.cy
        dist = math.hypot(rx, ry) or 1e-9
        nx, ny = rx / dist, ry / dist
        tx, ty = -arc.sign * ny, arc.sign * nx
        radial = _sqrt_speed(arc.r - dist, self.params.accel)
        vz = _sqrt_speed(arc.end[2] - est[2], self.params.accel_z)
        return arc.speed * tx + radial * nx, arc.speed * ty + radial * ny, vz, tx, ty

    def _move(self, h: float, desired: tuple[float, ...]) -> None:
        """Accelerate the air velocity toward desired - wind estimate, then integrate.

        When the acceleration limit binds, the correction across the track comes first (as a
        position controller that keeps the vehicle on its line), the rest goes along it.
        """
        p, v, w = self.params, self._vel, self.wind
        if self.landed and desired[2] <= 0.0:
            return
        we = self._wind_est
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
                along = math.copysign(min(abs(along), math.sqrt(max_dv * max_dv - perp * perp)), along)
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
        self._pos[0] += dx
        self._pos[1] += dy
        self._pos[2] += (v[2] + nz) * 0.5 * h
        v[0], v[1], v[2] = nx, ny, nz
        self.distance_m += math.hypot(dx, dy)
        if self.landed:
            self.landed = False
        k = 1.0 - math.exp(-h / _WIND_TAU)
        we[0] += (w[0] - we[0]) * k
        we[1] += (w[1] - we[1]) * k
        gx, gy = nx + w[0], ny + w[1]
        if gx * gx + gy * gy > 0.09:
            self._heading = math.degrees(math.atan2(gx, gy)) % 360.0
        if self._pos[2] <= 0.0:
            self._pos[2] = 0.0
            if isinstance(self._plan[0], _Land) or v[2] < 0.0:
                self._touchdown()

    def _touchdown(self) -> None:
        self._vel = [0.0, 0.0, 0.0]
        self._wind_est = [0.0, 0.0]
        self.landed = True
        self.armed = False
        self._emit("landed", self.current_seq)
        if self._plan and isinstance(self._plan[0], _Land):
            self._plan.pop(0)
            self._activity_done()
        self._plan = []

    # ---- progress --------------------------------------------------------------------------
    def _check_progress(self) -> None:
        act = self._plan[0]
        if isinstance(act, _Leg):
            est, t = self._estimate(), act.target
            d2 = (t[0] - est[0]) ** 2 + (t[1] - est[1]) ** 2 + (t[2] - est[2]) ** 2
            if d2 > act.radius * act.radius:
                return
            if act.stop and act.v_end == 0.0 and self._ground_speed2() > _STOP_SPEED * _STOP_SPEED:
                return
            self._last_dest = act.target
            self._last_leg = act
            self._plan.pop(0)
            self._start_next_activity()
        elif isinstance(act, _Arc):
            est = self._estimate()
            if (est[0] - act.end[0]) * act.out[0] + (est[1] - act.end[1]) * act.out[1] >= 0.0:
                self._plan.pop(0)
                self._start_next_activity()
        elif isinstance(act, _Hold) and self.time_s >= act.until:
            self._plan.pop(0)
            self._start_next_activity()

    def _ground_speed2(self) -> float:
        v, w = self._vel, self.wind
        return (v[0] + w[0]) ** 2 + (v[1] + w[1]) ** 2 + v[2] ** 2

    def _start_next_activity(self) -> None:
        if self._plan:
            act = self._plan[0]
            if isinstance(act, _Hold):
                act.until = self.time_s + act.duration
                if math.isinf(act.duration) and self.mode == "AUTO" and self._nav_seq is not None:
                    self._emit("loitering", self._nav_seq)
            return
        self._activity_done()

    def _activity_done(self) -> None:
        """The plan of the current NAV item is complete: report it and go on."""
        if self.mode == "AUTO" and self._nav_seq is not None and self._mission_state == MISSION_STATE_ACTIVE:
            seq = self._nav_seq
            self._nav_seq = None
            self._emit("item_reached", seq)
            self._advance(seq + 1)
        elif not self.landed and not self._plan:
            self._set_plan_hold()

    def _enter_auto(self, restart: bool) -> None:
        if self._mission_state == MISSION_STATE_COMPLETE or restart:
            if not restart:
                self.current_seq = self.first_seq
            self._jumps.clear()
            self._mission_state = MISSION_STATE_NOT_STARTED
        self._last_dest = None
        self._advance(self.current_seq)

    def _advance(self, seq: int) -> None:
        """Run DO items from seq until the next NAV item, which becomes the current one."""
        self._mission_state = MISSION_STATE_ACTIVE
        budget = 4 * len(self.items) + 4
        while seq < len(self.items) and budget > 0:
            budget -= 1
            item = self.items[seq]
            if item.command == DO_JUMP:
                seq = self._jump(seq, item, count=True)
                continue
            if item.command in _NAV_COMMANDS:
                self._start_nav(seq)
                return
            self._run_do(seq, item)
            self._emit("item_reached", seq)
            seq += 1
        if budget <= 0:
            self._warn("DO_JUMP loop without a NAV item: mission stopped")
        self._finish_mission()

    def _jump(self, seq: int, item: MissionItem, count: bool) -> int:
        """Where a DO_JUMP leads (and, with count, record that it was taken)."""
        target, repeats = _whole(item.params[0]), _whole(item.params[1])
        if target is None or repeats is None:
            if count:
                self._warn(f"item {seq}: DO_JUMP without a target item or repeat count ignored")
            return seq + 1
        done = self._jumps.get(seq, 0)
        if not self.first_seq <= target < len(self.items):
            if count:
                self._warn(f"item {seq}: DO_JUMP to missing item {target} ignored")
            return seq + 1
        if repeats < 0 or done < repeats:  # counts last until the mission restarts, as on both autopilots
            if count:
                self._jumps[seq] = done + 1
            return target
        return seq + 1

    def _finish_mission(self) -> None:
        self._mission_state = MISSION_STATE_COMPLETE
        self._nav_seq = None
        self._emit("mission_finished", self.current_seq)
        if not self.landed:
            self._set_plan_hold()
        else:
            self._plan = []

    def _set_current(self, seq: int) -> None:
        self.current_seq = seq
        self._emit("current_changed", seq)

    def _here(self) -> tuple[float, float, float]:
        e = self._estimate()
        return e[0], e[1], e[2]

    def _set_plan_hold(self) -> None:
        self._plan = [] if self.landed else [_Hold(self._here(), math.inf)]

    def _set_plan_rtl(self) -> None:
        if self.landed:
            self._plan = []
            return
        x, y, z = self._here()
        alt = max(z, self.params.rtl_alt)
        plan: list[Any] = []
        if alt > z + self.params.takeoff_tolerance:
            plan.append(_Leg((x, y, z), (x, y, alt), self.params.takeoff_tolerance, stop=False))
        plan.append(_Leg((x, y, alt), (0.0, 0.0, alt), self.params.acceptance_radius))
        plan.append(_Land(0.0, 0.0))
        self._plan = plan

    def _resolve(self, seq: int, origin: tuple[float, float, float]) -> tuple[float, float, float]:
        """The 3-D destination of a NAV item; 'here' and 'this altitude' resolved from origin."""
        x, y, z = self._targets[seq]
        return (origin[0] if math.isnan(x) else x, origin[1] if math.isnan(y) else y,
                origin[2] if math.isnan(z) else z)

    def _start_nav(self, seq: int) -> None:
        """Make NAV item seq the current one and plan its activities."""
        self._nav_seq = seq
        self._set_current(seq)
        item = self.items[seq]
        cmd, p = item.command, item.params
        here = self._here()
        origin = self._last_dest if self._last_dest is not None and not self.landed else here
        previous = self._last_leg if self._last_dest is not None and not self.landed else None
        self._last_dest = self._last_leg = None
        radius = float(p[1]) if cmd in (NAV_WAYPOINT, NAV_SPLINE_WAYPOINT) and p[1] > 0.0 \
            else self.params.acceptance_radius
        done_now = [_Hold(here, 0.0, self.time_s)]
        if cmd == NAV_TAKEOFF:
            alt = self._targets[seq][2]
            climb = _Leg(here, (here[0], here[1], alt), self.params.takeoff_tolerance, stop=False)
            self._plan = [climb] if alt > here[2] + self.params.takeoff_tolerance else done_now
        elif cmd in (NAV_WAYPOINT, NAV_SPLINE_WAYPOINT):
            target = self._resolve(seq, origin)
            hold = max(_param(p[0], 0.0), 0.0)
            v_end, radius = (0.0, radius) if hold > 0.0 else self._corner(seq, origin, target, radius)
            self._plan = [_Leg(origin, target, radius, v_end)]
            if hold > 0.0:
                self._plan.append(_Hold(target, hold))
        elif cmd in (NAV_LOITER_TIME, NAV_LOITER_UNLIM, NAV_LOITER_TURNS):
            target = self._resolve(seq, origin)
            duration = math.inf if cmd == NAV_LOITER_UNLIM else max(_param(p[0], 0.0), 0.0)
            if cmd == NAV_LOITER_TURNS:
                duration *= 2.0 * math.pi * max(abs(_param(p[2], 0.0)), radius) / self._speed
                self._warn(f"item {seq}: LOITER_TURNS flown as a {duration:.0f} s hover")
            self._plan = [_Leg(origin, target, radius), _Hold(target, duration)]
        elif cmd == NAV_DELAY:
            delay = max(_param(p[0], 0.0), 0.0)
            self._plan = [_Hold(here, delay, self.time_s + delay)]
        elif cmd == NAV_RETURN_TO_LAUNCH:
            self._set_plan_rtl()
            self._plan = self._plan or done_now
        elif cmd == NAV_LAND:
            if self.landed:
                self._plan = done_now
            else:
                x, y, _ = self._resolve(seq, here)
                self._plan = [_Leg(origin, (x, y, here[2]), radius), _Land(x, y)]
        arc = self._turn(previous, origin)
        if arc is not None:
            self._plan.insert(0, arc)

    def _corner(self, seq: int, origin: tuple[float, float, float], target: tuple[float, float, float],
                radius: float) -> tuple[float, float]:
        """(speed, radius) to pass a waypoint with: the turn onto the next leg is an arc tangent
        to both legs `radius` metres from the corner (shrunk to half of either leg), flown at the
        speed its lateral acceleration allows. (0, radius): stop at the waypoint."""
        nxt = self._next_nav(seq)
        if nxt is None or self.items[nxt].command not in _FLY_THROUGH_NEXT:
            return 0.0, radius
        if math.isnan(self._targets[nxt][0]):
            return 0.0, radius  # "hold here": the vehicle stops
        a = _Leg(origin, target, 0.0)
        b = _Leg(target, self._resolve(nxt, target), 0.0)
        ah, bh = _horizontal(a), _horizontal(b)
        if ah is None or bh is None:
            return 0.0, radius
        vmax = min(self._line_limits(a.u)[0], self._line_limits(b.u)[0])
        half = 0.5 * math.acos(max(-1.0, min(1.0, ah[0] * bh[0] + ah[1] * bh[1])))
        if half < _STRAIGHT:
            return vmax, radius
        radius = min(radius, 0.5 * ah[2], 0.5 * bh[2])
        turn = radius / math.tan(half)
        return min(vmax, math.sqrt(_TURN_ACCEL_SHARE * self.params.accel * turn)), radius

    def _turn(self, leg: _Leg | None, corner: tuple[float, float, float]) -> _Arc | None:
        """The arc from a fly-through leg onto the next one, or None (stopped, or straight on)."""
        nxt = self._plan[0] if self._plan else None
        if leg is None or leg.v_end <= 0.0 or not isinstance(nxt, _Leg):
            return None
        ah, bh = _horizontal(leg), _horizontal(nxt)
        if ah is None or bh is None:
            return None
        cross = ah[0] * bh[1] - ah[1] * bh[0]
        half = 0.5 * math.acos(max(-1.0, min(1.0, ah[0] * bh[0] + ah[1] * bh[1])))
        if half < _STRAIGHT:
            return None
        sign = 1.0 if cross > 0.0 else -1.0
        turn = leg.radius / math.tan(half)
        start = (corner[0] - ah[0] * leg.radius, corner[1] - ah[1] * leg.radius)
        cx, cy = start[0] - sign * ah[1] * turn, start[1] + sign * ah[0] * turn
        end = (corner[0] + bh[0] * leg.radius, corner[1] + bh[1] * leg.radius, corner[2])
        return _Arc(cx, cy, turn, sign, leg.v_end, end, (bh[0], bh[1]))

    def _next_nav(self, seq: int) -> int | None:
        """The NAV item that follows seq (through DO_JUMPs still to be taken), without side effects."""
        saved = dict(self._jumps)
        i, budget = seq + 1, 4 * len(self.items) + 4
        try:
            while i < len(self.items) and budget > 0:
                budget -= 1
                item = self.items[i]
                if item.command == DO_JUMP:
                    i = self._jump(i, item, count=True)
                elif item.command in _NAV_COMMANDS:
                    return i
                else:
                    i += 1
            return None
        finally:
            self._jumps = saved

    # ---- DO items and beacons --------------------------------------------------------------
    def _run_do(self, seq: int, item: MissionItem) -> None:
        cmd, p = item.command, item.params
        if self.firmware == "px4" and cmd in _ARDUPILOT_ONLY:
            self._warn(f"item {seq}: PX4 does not support command {cmd}; skipped")
            return
        if cmd in _REQUIRED_PARAMS and not self._has_params(seq, item):
            return
        if cmd == DO_CHANGE_SPEED:
            speed = _param(p[1], -1.0)  # NaN or <= 0 (MAVLink's -1): no change
            if speed > 0.0:
                kind = _whole(p[0])
                if kind == 2:
                    self._climb = speed
                elif kind == 3:
                    self._descent = speed
                else:  # 0 airspeed, 1 ground speed, NaN: ground speed (no airspeed sensor modelled)
                    self._speed = min(speed, self.params.max_speed)
        elif cmd == DO_SET_CAM_TRIGG_DIST:
            self._trigg_dist = max(_param(p[0], self._trigg_dist), 0.0)
            self._trigg_seq = seq
            e = self._estimate()
            self._trigg_last = (e[0], e[1])
            if p[2] == 1.0:
                self._beacon(seq, cmd, "camera", trigger="once")
        elif cmd == DO_DIGICAM_CONTROL:
            if p[4] == 1.0:
                self._beacon(seq, cmd, "camera", trigger="shot")
        elif cmd == IMAGE_START_CAPTURE:
            count = _whole(p[2]) or 0
            interval = _param(p[1], 0.0)
            self._beacon(seq, cmd, "camera", trigger="capture")
            if count != 1 and interval > 0.0:
                remaining = math.inf if count <= 0 else count - 1
                self._timers.append(_Timer(self.time_s + interval, interval, remaining, seq, cmd,
                                           {"kind": "camera", "trigger": "interval"}))
        elif cmd == IMAGE_STOP_CAPTURE:
            self._timers = [t for t in self._timers if t.command != IMAGE_START_CAPTURE]
        elif cmd == DO_SET_RELAY:
            self._beacon(seq, cmd, "relay", relay=int(p[0]), state=int(p[1]))
        elif cmd == DO_SET_SERVO:
            self._beacon(seq, cmd, "servo", servo=int(p[0]), pwm=int(p[1]))
        elif cmd in (DO_REPEAT_RELAY, DO_REPEAT_SERVO):
            if cmd == DO_REPEAT_RELAY:
                count, period = int(p[1]), max(float(p[2]), 0.0)
                detail = {"kind": "relay", "relay": int(p[0]), "state": 1, "period": period}
            else:
                count, period = int(p[2]), max(float(p[3]), 0.0)
                detail = {"kind": "servo", "servo": int(p[0]), "pwm": int(p[1]), "period": period}
            if count > 0:
                self._beacon(seq, cmd, **detail)
                if count > 1:
                    self._timers.append(_Timer(self.time_s + period, period, count - 1, seq, cmd, detail))
        elif cmd == DO_SEND_SCRIPT_MESSAGE:
            self._beacon(seq, cmd, "script", id=int(p[0]), p2=float(p[1]), p3=float(p[2]), p4=float(p[3]))
        else:
            self._warn(f"item {seq}: command {cmd} not modelled; skipped")

    def _has_params(self, seq: int, item: MissionItem) -> bool:
        """Whether the params a DO item cannot run without are finite numbers (else: a warning)."""
        bad = [k for k in _REQUIRED_PARAMS[item.command] if not math.isfinite(item.params[k - 1])]
        if bad:
            which = ", ".join(f"p{k}" for k in bad)
            self._warn(f"item {seq}: {_command_name(item.command)} without a value for {which}; skipped")
        return not bad

    def _beacon(self, seq: int, command: int, kind: str, at: Sequence[float] | None = None,
                t: float | None = None, **detail: Any) -> None:
        self._broadcasts += 1
        self._emit("beacon", seq, at, t, command=command, name=_command_name(command), kind=kind,
                   index=self._broadcasts, **detail)

    def _distance_trigger(self, before: list[float], h: float) -> None:
        """Broadcast wherever the estimate comes trigg_dist from the last broadcast position.

        The crossing is solved on this tick's segment, so spacing, times and positions are
        exact whatever the tick length (several broadcasts per tick at high speed).
        """
        after = self._estimate()
        n2 = self._trigg_dist * self._trigg_dist
        lx, ly = self._trigg_last
        if (after[0] - lx) ** 2 + (after[1] - ly) ** 2 < n2:
            return
        ax, ay, bx, by = before[0], before[1], after[0] - before[0], after[1] - before[1]
        qa = bx * bx + by * by
        f = 0.0
        while qa > 0.0 and (after[0] - lx) ** 2 + (after[1] - ly) ** 2 >= n2:
            ox, oy = ax - lx, ay - ly  # segment point at f = 0, seen from the last broadcast
            qb = 2.0 * (ox * bx + oy * by)
            qc = ox * ox + oy * oy - n2
            f = max(f, min(1.0, (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)))
            lx, ly = ax + f * bx, ay + f * by
            z = before[2] + f * (after[2] - before[2])
            self._beacon(self._trigg_seq, DO_SET_CAM_TRIGG_DIST, "camera", at=(lx, ly, z),
                         t=self.time_s - (1.0 - f) * h, trigger="distance")
        self._trigg_last = (lx, ly)

    def _run_timers(self) -> None:
        keep = []
        for timer in self._timers:
            while timer.remaining > 0 and timer.next_time <= self.time_s + 1e-9:
                self._beacon(timer.seq, timer.command, t=timer.next_time, **timer.detail)
                timer.remaining -= 1
                timer.next_time += timer.period
            if timer.remaining > 0:
                keep.append(timer)
        self._timers = keep


__all__ = ["Event", "MODES", "Vehicle", "VehicleParams", "VehicleState", "onboard_items"]

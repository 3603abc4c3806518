"""A kinematic multicopter that flies a MAVLink mission the way ArduPilot Copter (or PX4) would.

Why a model and not SITL: a planner needs flight time, the track and where every beacon broadcast
happens, for thousands of waypoints, in seconds and without a network. The model is a point mass
with the limits that shape a real flight: cruise speed, horizontal and vertical acceleration, climb
and descent rates, a trapezoidal speed profile on every leg (sqrt-controller braking, as ArduPilot's
position controller), turns cut on the inside (a waypoint without hold time is passed on an arc
tangent to both legs, one acceptance radius from the corner, at the speed its lateral acceleration
allows and the next leg can brake from), constant wind that the velocity controller learns and fights, and GPS noise (a smooth
Gauss-Markov drift of the position estimate, which navigation and telemetry both use).
Integration: ticks of at most params.tick (0.1 s), cheap enough for > 1000x real time offline.

API, used by `mission.fly.sim` (offline) and by the link helper's MAVLink vehicle (sim-vehicle):

    v = Vehicle(home=(lat, lon, alt_amsl), params=VehicleParams(), seed=0, wind=(east, north),
                gps_noise_m=0.0, firmware="ardupilot")     # or Vehicle.for_mission(mission, ...)
    v.load(items)        # the list the autopilot stores (Firmware.stored_items: home in front
                         # where the firmware keeps it there, never flown, as MAVSDK uploads it).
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

Kinematics live in mission.fly.dynamics, DO items and beacons in mission.fly.do_items, the
distance trigger in mission.fly.trigger; this module sequences the mission.

Mission semantics (ArduPilot Copter unless noted): NAV_TAKEOFF climbs vertically; NAV_WAYPOINT
flies a straight 3-D line from the previous destination, holds p1 seconds, uses p2 as acceptance
radius when > 0 (a stop is reached once within that radius and below 0.3 m/s, a fly-through once
abreast of the point that radius before it, as AC_WPNav's "fast" waypoints are), and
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
DO_SEND_SCRIPT_MESSAGE. A command the firmware refuses (mission.firmware; PX4: relay, servo,
script) is skipped with a warning.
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
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geo.frame import LocalFrame
from mission import commands as cmd
from mission.firmware import firmware as firmware_named
from mission.fly.do_items import DoItems, param, whole
from mission.fly.dynamics import (
    STOP_SPEED,
    Activity,
    Arc,
    Body,
    Hold,
    Land,
    Leg,
    VehicleParams,
    turn_arc,
)
from mission.model import Mission, MissionItem

MODES = ("STABILIZE", "GUIDED", "AUTO", "LOITER", "RTL", "LAND", "BRAKE")  # BRAKE: stop, hold

# The NAV commands the model flies (any other NAV command is skipped with a warning).
_FLOWN = frozenset(
    {
        cmd.NAV_WAYPOINT,
        cmd.NAV_SPLINE_WAYPOINT,
        cmd.NAV_LOITER_UNLIM,
        cmd.NAV_LOITER_TURNS,
        cmd.NAV_LOITER_TIME,
        cmd.NAV_RETURN_TO_LAUNCH,
        cmd.NAV_LAND,
        cmd.NAV_TAKEOFF,
        cmd.NAV_DELAY,
    }
)
_LOITERS = frozenset({cmd.NAV_LOITER_TIME, cmd.NAV_LOITER_UNLIM, cmd.NAV_LOITER_TURNS})
# NAV commands after which a waypoint is flown through (the next leg starts at that waypoint);
# the same ones keep the current altitude when theirs is 0.
_FLY_THROUGH_NEXT = _LOITERS | {cmd.NAV_WAYPOINT, cmd.NAV_SPLINE_WAYPOINT}

MISSION_STATE_NO_MISSION = 1  # MAVLink MISSION_STATE values, reported in VehicleState.mission_state
MISSION_STATE_NOT_STARTED = 2
MISSION_STATE_ACTIVE = 3
MISSION_STATE_PAUSED = 4
MISSION_STATE_COMPLETE = 5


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
        self.fw = firmware_named(firmware)
        self.home = (float(home[0]), float(home[1]), float(home[2]))
        self.params = params or VehicleParams()
        self.firmware = firmware
        self.frame = LocalFrame(self.home[0], self.home[1])
        self.body = Body(self.params, wind, gps_noise_m, seed)
        self.warnings: list[str] = []
        self.items: tuple[MissionItem, ...] = ()
        self._targets: list[tuple[float, float, float]] = []  # east, north, up; nan: "here"
        self.time_s = 0.0
        self.armed = False
        self.mode = "STABILIZE"
        self._events: list[Event] = []
        self.payload = DoItems(self.fw, self.body, self._emit, self._warn)
        self._reset_mission()

    @classmethod
    def for_mission(
        cls, mission: Mission, params: VehicleParams | None = None, **kwargs: Any
    ) -> "Vehicle":
        """A vehicle at the mission's home, holding its items, at its cruise speed by default."""
        if params is None:
            params = VehicleParams(speed=mission.cruise_speed)
        vehicle = cls(mission.home, params, firmware=mission.firmware, **kwargs)
        vehicle.load(vehicle.fw.stored_items(mission))
        return vehicle

    @property
    def landed(self) -> bool:
        return self.body.landed

    @property
    def distance_m(self) -> float:
        """Horizontal distance flown (true track), m."""
        return self.body.distance_m

    # ---- mission storage -------------------------------------------------------------------
    @property
    def first_seq(self) -> int:
        """Sequence number of the first flown item (the firmware's)."""
        return self.fw.first_seq

    def _reset_mission(self) -> None:
        self.current_seq = self.first_seq
        self._mission_state = (
            MISSION_STATE_NOT_STARTED if self._has_mission() else MISSION_STATE_NO_MISSION
        )
        self._jumps: dict[int, int] = {}
        self._plan: list[Activity] = []  # activities of the current NAV item or mode
        self._nav_seq: int | None = None
        self._last_dest: tuple[float, float, float] | None = None
        self._last_leg: Leg | None = (
            None  # the leg just completed (a fly-through one turns into an arc)
        )
        self.payload.reset()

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
            if not (here or math.isfinite(x) and math.isfinite(y)):
                self._warn(
                    f"item {seq}: position {it.lat:g}, {it.lon:g} cannot be flown to; held here"
                )
                x = y = math.nan
            alt = (
                self._alt_of(seq, it)
                if it.command in _FLOWN and seq >= self.first_seq
                else math.nan
            )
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
        if item.frame in cmd.AMSL_FRAMES and given:
            alt -= self.home[2]
        elif alt == 0.0 and item.command in _FLY_THROUGH_NEXT:
            return math.nan
        elif item.frame in cmd.TERRAIN_FRAMES:
            self._warn(f"item {seq}: terrain frame flown over flat ground at home altitude")
        if item.command in (
            cmd.NAV_LAND,
            cmd.NAV_RETURN_TO_LAUNCH,
            cmd.NAV_DELAY,
        ):  # their alt is not a target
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
            self.body.pos[2] = 0.0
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
            self._plan = [] if self.landed else [Land(x, y)]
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

    def pause(self) -> bool:
        """DO_PAUSE_CONTINUE 0: an active AUTO mission stops where it is and waits."""
        if self.mode != "AUTO" or not self.armed or self._mission_state != MISSION_STATE_ACTIVE:
            return False
        self._mission_state = MISSION_STATE_PAUSED
        self._nav_seq = None
        self._set_plan_hold()
        return True

    def resume(self) -> bool:
        """DO_PAUSE_CONTINUE 1: a paused AUTO mission flies on to its current item."""
        if self.mode != "AUTO" or not self.armed or self._mission_state != MISSION_STATE_PAUSED:
            return False
        self._enter_auto(restart=False)
        return True

    def set_params(self, params: VehicleParams) -> None:
        """New flight limits (a parameter set); the flight goes on under them."""
        self.params = params
        self.body.set_params(params)

    @property
    def current_command(self) -> int | None:
        """The command of the item being flown, if any."""
        return self.items[self.current_seq].command if self.current_seq < len(self.items) else None

    def takeoff(self, alt_rel: float) -> bool:
        """GUIDED takeoff to alt_rel metres above home (armed, on the ground)."""
        if not self.armed or not self.landed:
            return False
        self.mode = "GUIDED"
        x, y, z = self._here()
        alt = max(float(alt_rel), self.params.min_alt)
        climb = Leg((x, y, z), (x, y, alt), self.params.takeoff_tolerance, stop=False)
        self._plan = [climb, Hold((x, y, alt), math.inf)]
        return True

    def goto(self, lat: float, lon: float, alt_rel: float) -> bool:
        """GUIDED reposition: fly to a point and hold there (airborne only)."""
        if not self.armed or self.landed:
            return False
        self.mode = "GUIDED"
        xs, ys = self.frame.to_local(np.array([lon]), np.array([lat]))
        target = (float(xs[0]), float(ys[0]), max(float(alt_rel), self.params.min_alt))
        self._plan = [
            Leg(self._here(), target, self.params.acceptance_radius),
            Hold(target, math.inf),
        ]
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
        v, w = self.body.vel, self.body.wind
        return v[0] + w[0], v[1] + w[1], v[2]

    @property
    def mission_state(self) -> int:
        return self._mission_state

    @property
    def heading_deg(self) -> float:
        """Direction of travel, 0..360 (kept while hovering)."""
        return self.body.heading

    @property
    def state(self) -> VehicleState:
        x, y, z = self._estimate()
        lon, lat = self.frame.to_wgs84(x, y)
        ve, vn, vu = self.ground_velocity
        return VehicleState(
            time_s=self.time_s,
            lat=float(lat),
            lon=float(lon),
            alt_rel=z,
            alt_amsl=z + self.home[2],
            vn=vn,
            ve=ve,
            vd=-vu,
            ground_speed=math.hypot(ve, vn),
            heading_deg=self.body.heading,
            armed=self.armed,
            mode=self.mode,
            landed=self.landed,
            current_seq=self.current_seq,
            mission_state=self._mission_state,
            mission_count=len(self.items),
            distance_m=self.distance_m,
        )

    def _estimate(self) -> list[float]:
        return self.body.estimate()

    def _emit(
        self,
        what: str,
        seq: int,
        at: Sequence[float] | None = None,
        t: float | None = None,
        **detail: Any,
    ) -> None:
        x, y, z = at if at is not None else self._estimate()
        lon, lat = self.frame.to_wgs84(x, y)
        self._events.append(
            Event(what, self.time_s if t is None else t, seq, float(lat), float(lon), z, detail)
        )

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
        body = self.body
        if body.gps_noise_m > 0.0:
            body.update_noise(h)
        before = body.estimate()
        if self.armed and self._plan:
            act = self._plan[0]
            if body.move(h, body.desired_velocity(act, before, h), isinstance(act, Land)):
                self._touchdown()
        self.time_s += h
        if self.armed and self._plan:
            self._check_progress()
        self.payload.tick(before, self.time_s, h)

    def _touchdown(self) -> None:
        self.body.stop()
        self.armed = False
        self._emit("landed", self.current_seq)
        if self._plan and isinstance(self._plan[0], Land):
            self._plan.pop(0)
            self._activity_done()
        self._plan = []

    # ---- progress --------------------------------------------------------------------------
    def _check_progress(self) -> None:
        act = self._plan[0]
        if isinstance(act, Leg):
            if not self._leg_reached(act, self._estimate()):
                return
            if (
                act.stop
                and act.v_end == 0.0
                and self.body.ground_speed2() > STOP_SPEED * STOP_SPEED
            ):
                return
            self._last_dest = act.target
            self._last_leg = act
            self._plan.pop(0)
            self._start_next_activity()
        elif isinstance(act, Arc):
            est = self._estimate()
            if (est[0] - act.end[0]) * act.out[0] + (est[1] - act.end[1]) * act.out[1] >= 0.0:
                self._plan.pop(0)
                self._start_next_activity()
        elif isinstance(act, Hold) and self.time_s >= act.until:
            self._plan.pop(0)
            self._start_next_activity()

    @staticmethod
    def _leg_reached(leg: Leg, est: list[float]) -> bool:
        """A fly-through leg is done once the vehicle is abreast of the point `radius` before
        its target, wherever it is across the track; a stopping leg once within `radius`.

        Why: ArduPilot completes a "fast" waypoint when the intermediate target reaches the
        end of the track, never by the vehicle's distance to the waypoint (AC_WPNav.cpp,
        advance_wp_target_along_track: "fast waypoints are complete once the intermediate point
        reaches the destination"); a distance test alone lets a vehicle that passes wide of the
        waypoint fly on past it forever.
        """
        t, o, u = leg.target, leg.origin, leg.u
        if leg.v_end > 0.0 and leg.length > 1e-6:
            s = (est[0] - o[0]) * u[0] + (est[1] - o[1]) * u[1] + (est[2] - o[2]) * u[2]
            return s >= leg.length - leg.radius
        d2 = (t[0] - est[0]) ** 2 + (t[1] - est[1]) ** 2 + (t[2] - est[2]) ** 2
        return d2 <= leg.radius * leg.radius

    def _start_next_activity(self) -> None:
        if self._plan:
            act = self._plan[0]
            if isinstance(act, Hold):
                act.until = self.time_s + act.duration
                if math.isinf(act.duration) and self.mode == "AUTO" and self._nav_seq is not None:
                    self._emit("loitering", self._nav_seq)
            return
        self._activity_done()

    def _activity_done(self) -> None:
        """The plan of the current NAV item is complete: report it and go on."""
        if (
            self.mode == "AUTO"
            and self._nav_seq is not None
            and self._mission_state == MISSION_STATE_ACTIVE
        ):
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
            if item.command == cmd.DO_JUMP:
                seq = self._jump(seq, item, count=True)
                continue
            if cmd.is_nav(item.command) and item.command in _FLOWN:
                self._start_nav(seq)
                return
            self.payload.run(seq, item, self.time_s)
            self._emit("item_reached", seq)
            seq += 1
        if budget <= 0:
            self._warn("DO_JUMP loop without a NAV item: mission stopped")
        self._finish_mission()

    def _jump(self, seq: int, item: MissionItem, count: bool) -> int:
        """Where a DO_JUMP leads (and, with count, record that it was taken)."""
        target, repeats = whole(item.params[0]), whole(item.params[1])
        if target is None or repeats is None:
            if count:
                self._warn(f"item {seq}: DO_JUMP without a target item or repeat count ignored")
            return seq + 1
        done = self._jumps.get(seq, 0)
        if not self.first_seq <= target < len(self.items):
            if count:
                self._warn(f"item {seq}: DO_JUMP to missing item {target} ignored")
            return seq + 1
        if (
            repeats < 0 or done < repeats
        ):  # counts last until the mission restarts, as on both autopilots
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
        self._plan = [] if self.landed else [Hold(self._here(), math.inf)]

    def _set_plan_rtl(self) -> None:
        if self.landed:
            self._plan = []
            return
        x, y, z = self._here()
        alt = max(z, self.params.rtl_alt)
        plan: list[Activity] = []
        if alt > z + self.params.takeoff_tolerance:
            plan.append(Leg((x, y, z), (x, y, alt), self.params.takeoff_tolerance, stop=False))
        plan.append(Leg((x, y, alt), (0.0, 0.0, alt), self.params.acceptance_radius))
        plan.append(Land(0.0, 0.0))
        self._plan = plan

    def _resolve(self, seq: int, origin: tuple[float, float, float]) -> tuple[float, float, float]:
        """The 3-D destination of a NAV item; 'here' and 'this altitude' resolved from origin."""
        x, y, z = self._targets[seq]
        return (
            origin[0] if math.isnan(x) else x,
            origin[1] if math.isnan(y) else y,
            origin[2] if math.isnan(z) else z,
        )

    def _start_nav(self, seq: int) -> None:
        """Make NAV item seq the current one and plan its activities."""
        self._nav_seq = seq
        self._set_current(seq)
        item = self.items[seq]
        c, p = item.command, item.params
        here = self._here()
        origin = self._last_dest if self._last_dest is not None and not self.landed else here
        previous = self._last_leg if self._last_dest is not None and not self.landed else None
        self._last_dest = self._last_leg = None
        radius = self._radius(seq)
        done_now = [Hold(here, 0.0, self.time_s)]
        if c == cmd.NAV_TAKEOFF:
            alt = self._targets[seq][2]
            climb = Leg(here, (here[0], here[1], alt), self.params.takeoff_tolerance, stop=False)
            self._plan = [climb] if alt > here[2] + self.params.takeoff_tolerance else done_now
        elif c in (cmd.NAV_WAYPOINT, cmd.NAV_SPLINE_WAYPOINT):
            target = self._resolve(seq, origin)
            hold = max(param(p[0], 0.0), 0.0)
            v_end, radius = (
                (0.0, radius) if hold > 0.0 else self._corner(seq, origin, target, radius)
            )
            self._plan = [Leg(origin, target, radius, v_end)]
            if hold > 0.0:
                self._plan.append(Hold(target, hold))
        elif c in _LOITERS:
            target = self._resolve(seq, origin)
            duration = math.inf if c == cmd.NAV_LOITER_UNLIM else max(param(p[0], 0.0), 0.0)
            if c == cmd.NAV_LOITER_TURNS:
                duration *= 2.0 * math.pi * max(abs(param(p[2], 0.0)), radius) / self.body.speed
                self._warn(f"item {seq}: LOITER_TURNS flown as a {duration:.0f} s hover")
            self._plan = [Leg(origin, target, radius), Hold(target, duration)]
        elif c == cmd.NAV_DELAY:
            delay = max(param(p[0], 0.0), 0.0)
            self._plan = [Hold(here, delay, self.time_s + delay)]
        elif c == cmd.NAV_RETURN_TO_LAUNCH:
            self._set_plan_rtl()
            self._plan = self._plan or done_now
        elif c == cmd.NAV_LAND:
            if self.landed:
                self._plan = done_now
            else:
                x, y, _ = self._resolve(seq, here)
                self._plan = [Leg(origin, (x, y, here[2]), radius), Land(x, y)]
        arc = turn_arc(previous, self._plan[0] if self._plan else None, origin)
        if arc is not None:
            self._plan.insert(0, arc)

    def _corner(
        self,
        seq: int,
        origin: tuple[float, float, float],
        target: tuple[float, float, float],
        radius: float,
    ) -> tuple[float, float]:
        """(speed, radius) to pass waypoint seq with: flown through onto the next NAV item when
        that one is a waypoint or loiter with a position; (0, radius): stop there."""
        nxt = self._next_nav(seq)
        if nxt is None or self.items[nxt].command not in _FLY_THROUGH_NEXT:
            return 0.0, radius
        if math.isnan(self._targets[nxt][0]):
            return 0.0, radius  # "hold here": the vehicle stops
        after = self._resolve(nxt, target)
        return self.body.corner(origin, target, after, radius, self._radius(nxt))

    def _radius(self, seq: int) -> float:
        """Acceptance radius of NAV item seq: a waypoint's p2 when positive, else WPNAV_RADIUS."""
        item = self.items[seq]
        if item.command in (cmd.NAV_WAYPOINT, cmd.NAV_SPLINE_WAYPOINT) and item.params[1] > 0.0:
            return float(item.params[1])
        return self.params.acceptance_radius

    def _next_nav(self, seq: int) -> int | None:
        """The NAV item that follows seq (through DO_JUMPs still to be taken), without side effects."""
        saved = dict(self._jumps)
        i, budget = seq + 1, 4 * len(self.items) + 4
        try:
            while i < len(self.items) and budget > 0:
                budget -= 1
                item = self.items[i]
                if item.command == cmd.DO_JUMP:
                    i = self._jump(i, item, count=True)
                elif cmd.is_nav(item.command) and item.command in _FLOWN:
                    return i
                else:
                    i += 1
            return None
        finally:
            self._jumps = saved


__all__ = ["Event", "MODES", "Vehicle", "VehicleState"]

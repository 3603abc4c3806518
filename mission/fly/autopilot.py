"""The kinematic vehicle (mission.fly.vehicle) as a MAVLink autopilot that any ground station can fly.

Why: a user checks the whole chain -- upload, arm, start, progress, logs -- against something that
behaves like ArduPilot Copter or PX4 without building SITL. The autopilot speaks MAVLink 2
through pymavlink's mavutil (mission.fly.link: udpout:, udpin:, tcp:, tcpin:), heartbeats from
component 1 at 1 Hz of wall time, serves the mission protocol for missions, fences and rally
points (mission.fly.protocol), answers COMMAND_LONG / COMMAND_INT (arm, DO_SET_MODE,
MISSION_START, takeoff, RTL, land, REQUEST_MESSAGE, SET_MESSAGE_INTERVAL, ...) and streams the
telemetry MAVSDK's plugins read.

Time: the vehicle integrates simulated time, `speedup` times faster than wall time. Telemetry
intervals are in simulated time (as SITL's scheduler with a speedup), while everything about the
link itself -- heartbeats, mission-protocol retries -- runs on wall time. A .tlog stamps records
with simulated time from the start epoch, so a replay sees the real flight's speeds and duration.

Where it starts: at --home, or else (like a vehicle that gets a GPS fix later) at the home of the
first mission uploaded (the home the firmware stores in front of the items, or else the first
position); until then it reports no fix.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mission import commands as cmd
from mission.commands import FENCE, GLOBAL_FRAMES, MISSION, RALLY
from mission.firmware import Firmware
from mission.fly import telemetry
from mission.fly.dynamics import VehicleParams
from mission.fly.link import Link
from mission.fly.protocol import MissionServer, WireItem
from mission.fly.vehicle import MISSION_STATE_ACTIVE, MISSION_STATE_COMPLETE, Event, Vehicle
from mission.mavlink_env import mavutil
from mission.model import MissionItem

mavlink = mavutil().mavlink

HEARTBEAT_S = 1.0  # wall seconds: MAVSDK calls a vehicle lost after 3 s of silence
# wall seconds the vehicle stays on the link after the mission (--exit-after-mission), so that
# the ground station hears MISSION_CURRENT(COMPLETE) even over a lossy link
LINGER_S = 3.0
STEP_S = 0.1  # simulated seconds per vehicle step (the model's own tick)
_MAX_STEPS = 200  # per loop turn, so the link is served even when the CPU cannot keep up
_MAX_WAIT_S = 0.02  # longest select() wait: bounds the lag of simulated time behind wall time

_KNOWN_COMMANDS = frozenset(mavlink.enums["MAV_CMD"]) | {cmd.DO_SEND_SCRIPT_MESSAGE}
_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


def check_item(fw: Firmware, mission_type: int, item: WireItem) -> int:
    """MAV_MISSION_RESULT for one uploaded item, with the checks the real firmware makes."""
    c = item.command
    if mission_type == FENCE:
        ok = c in cmd.FENCE_COMMANDS
        return mavlink.MAV_MISSION_ACCEPTED if ok else mavlink.MAV_MISSION_UNSUPPORTED
    if mission_type == RALLY:
        ok = c == cmd.NAV_RALLY_POINT
        return mavlink.MAV_MISSION_ACCEPTED if ok else mavlink.MAV_MISSION_UNSUPPORTED
    if c not in _KNOWN_COMMANDS or c in fw.refused:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if not fw.accepts_frame(c, item.frame):
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    bad = fw.bad_nan_param(c, (item.param1, item.param2, item.param3, item.param4))
    if bad is not None:
        return mavlink.MAV_MISSION_INVALID_PARAM1 + bad - 1
    if item.frame in GLOBAL_FRAMES:
        lat, lon = item.x / 1e7, item.y / 1e7
        if not -90.0 <= lat <= 90.0:
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not -180.0 <= lon <= 180.0:
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    return mavlink.MAV_MISSION_ACCEPTED


def to_mission_items(items: tuple[WireItem, ...]) -> list[MissionItem]:
    """Stored wire items as the vehicle model's MissionItems (plain degrees and metres)."""
    return [MissionItem(w.command, w.frame, w.params(), bool(w.autocontinue)) for w in items]


# Default telemetry intervals in simulated seconds; SET_MESSAGE_INTERVAL changes them.
DEFAULT_STREAMS = {
    "GLOBAL_POSITION_INT": 0.5,
    "ATTITUDE": 1.0,
    "MISSION_CURRENT": 1.0,
    "GPS_RAW_INT": 2.0,
    "SYS_STATUS": 2.0,
    "EXTENDED_SYS_STATE": 2.0,
    "HOME_POSITION": 10.0,
}


@dataclass
class _Stream:
    interval: float
    due: float = 0.0


@dataclass
class Tally:
    """What happened, for the report: counts of events and the end of the mission."""

    items_reached: int = 0
    broadcasts: int = 0
    landings: int = 0
    warnings: list[str] = field(default_factory=list)
    finished_at_wall: float | None = None


class MockAutopilot:
    """One simulated vehicle on one link; run() serves it until stop() or the mission's end."""

    def __init__(
        self,
        link: Link,
        autopilot: Firmware,
        speedup: float = 1.0,
        home: tuple[float, float, float] | None = None,
        params: VehicleParams | None = None,
        seed: int = 0,
        wind: tuple[float, float] = (0.0, 0.0),
        gps_noise_m: float = 0.0,
        exit_after_mission: bool = False,
        clock: Callable[[], float] = time.monotonic,
        epoch: float | None = None,
    ) -> None:
        self.link = link
        self.autopilot = autopilot
        self.speedup = speedup
        self.params = params or VehicleParams()
        self.seed = seed
        self.wind = wind
        self.gps_noise_m = gps_noise_m
        self.exit_after_mission = exit_after_mission
        self._clock = clock
        self._mav = link.encoder
        self.system_id = link.encoder.srcSystem
        self.vehicle: Vehicle | None = None
        self.epoch = time.time() if epoch is None else epoch  # Unix time of simulated time 0
        self._vehicle_t0 = 0.0
        self._relays = 0  # RELAY_STATUS 'on' bits
        self._later: list[tuple[float, Any]] = []  # (simulated time due, message)
        self.sim_time = 0.0
        if home is not None:
            self._place(home)
        self.missions = MissionServer(
            self._mav,
            link.send,
            lambda kind, item: check_item(autopilot, kind, item),
            autopilot.capacity,
            self._on_commit,
            clock,
        )
        self.streams = {name: _Stream(interval) for name, interval in DEFAULT_STREAMS.items()}
        self.log = Tally()
        self._stop = threading.Event()
        self._wall0 = clock()
        self._pace = (self._wall0, 0.0, speedup)  # wall time, simulated time, rate since then
        self._next_heartbeat = self._wall0
        self._armed_time = 0.0

    # --- life cycle -------------------------------------------------------------------------

    def stop(self) -> None:
        """Ask run() to return (safe from a signal handler or another thread)."""
        self._stop.set()

    def run(self) -> None:
        """Serve the link and fly until stop(), or LINGER_S after the mission with exit_after_mission."""
        self._wall0 = self._clock()
        self._pace = (self._wall0, self.sim_time, self.speedup)
        while not self._stop.is_set():
            now = self._clock()
            self._advance(now)
            if now >= self._next_heartbeat:
                self._next_heartbeat = now + HEARTBEAT_S
                self.link.send(self._heartbeat())
            self.missions.poll()
            done = self.log.finished_at_wall
            if self.exit_after_mission and done is not None and now - done >= LINGER_S:
                return
            self.link.wait(min(_MAX_WAIT_S, max(self._next_heartbeat - now, 0.0)))
            for msg in self.link.receive():
                self._dispatch(msg)

    def _advance(self, now: float) -> None:
        """Step the vehicle up to the simulated time that wall time has reached."""
        wall_ref, sim_ref, rate = self._pace
        target = sim_ref + (now - wall_ref) * rate
        for _ in range(_MAX_STEPS):
            if self.sim_time + STEP_S > target:
                break
            self.sim_time += STEP_S
            if self.vehicle is not None:
                if self.vehicle.armed:
                    self._armed_time += STEP_S
                for event in self.vehicle.step(STEP_S):
                    self._on_event(event, now)
            self._send_streams()
            self._send_due()

    def _send_due(self) -> None:
        """Messages queued for a later simulated time (a repeating relay dropping back off)."""
        due = [m for t, m in self._later if t <= self.sim_time]
        if due:
            self._later = [(t, m) for t, m in self._later if t > self.sim_time]
            for msg in due:
                self.link.send(msg)

    def _send_streams(self) -> None:
        t = self.sim_time
        for name, stream in self.streams.items():
            if stream.interval > 0 and t + 1e-9 >= stream.due:
                stream.due = max(stream.due + stream.interval, t)
                msg = self._message(name)
                if msg is not None:
                    self.link.send(msg)

    def _place(self, home: tuple[float, float, float]) -> None:
        self.vehicle = Vehicle(
            home,
            self.params,
            seed=self.seed,
            wind=self.wind,
            gps_noise_m=self.gps_noise_m,
            firmware=self.autopilot.name,
        )
        self._vehicle_t0 = self.sim_time  # the model's clock starts at 0 when it is placed

    # --- vehicle events ---------------------------------------------------------------------

    def _on_event(self, event: Event, now: float) -> None:
        kind = event.kind
        if kind == "current_changed":
            self.link.send(self._mission_current())
        elif kind == "item_reached":
            self.log.items_reached += 1
            self.link.send(self._mav.mission_item_reached_encode(event.seq))
        elif kind == "beacon":
            self.log.broadcasts += 1
            self._send_beacon(event)
        elif kind == "landed":
            self.log.landings += 1
        elif kind == "mission_finished":
            self.log.finished_at_wall = now
            self.link.send(self._mission_current())
            if self.exit_after_mission:  # linger at real time: no idle telemetry at K x in the log
                self._pace = (now, self.sim_time, 1.0)
        elif kind == "warning":
            text = str(event.detail.get("text", ""))
            self.log.warnings.append(text)
            self.link.send(
                self._mav.statustext_encode(mavlink.MAV_SEVERITY_WARNING, text[:50].encode())
            )

    def _on_commit(self, kind: int) -> None:
        if kind != MISSION:
            return
        items = to_mission_items(self.missions.stored[MISSION])
        if self.vehicle is None and items:
            home = self._home_of(items)
            if home is not None:
                self._place(home)
        if self.vehicle is not None:
            self.vehicle.load(items)
            self.log.finished_at_wall = None

    def _home_of(self, items: list[MissionItem]) -> tuple[float, float, float] | None:
        """Where a vehicle without a position stands: the stored home (AMSL) where the firmware
        keeps one, else the first position (the ground is then taken at 0 m AMSL)."""
        if self.autopilot.first_seq:
            home = items[0]
            return (home.lat, home.lon, home.alt) if (home.lat, home.lon) != (0.0, 0.0) else None
        for it in items:
            if it.frame in GLOBAL_FRAMES and (it.lat, it.lon) != (0.0, 0.0):
                return it.lat, it.lon, 0.0
        return None

    # --- received messages ------------------------------------------------------------------

    def _dispatch(self, msg: Any) -> None:
        if getattr(msg, "target_system", 0) not in (0, self.system_id):
            return
        if getattr(msg, "target_component", 0) not in (0, 1):  # for a camera, gimbal, ...
            return
        kind = msg.get_type()
        if self.missions.handle(msg):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(msg)
        elif kind == "MISSION_SET_CURRENT":
            if self.vehicle is not None:
                self.vehicle.set_current(msg.seq)
            self.link.send(self._mission_current())

    def _on_command(self, msg: Any) -> None:
        if msg.get_type() == "COMMAND_INT":
            scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1.0
            params = (
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.x / scale,
                msg.y / scale,
                msg.z,
            )
        else:
            params = (
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.param5,
                msg.param6,
                msg.param7,
            )
        handler = self._COMMANDS.get(msg.command)
        result = mavlink.MAV_RESULT_UNSUPPORTED if handler is None else handler(self, params)
        self.link.send(
            self._mav.command_ack_encode(
                msg.command,
                result,
                target_system=msg.get_srcSystem(),
                target_component=msg.get_srcComponent(),
            )
        )

    def _with_vehicle(self, action: Callable[[Vehicle], bool]) -> int:
        if self.vehicle is None:
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # no position yet
        return mavlink.MAV_RESULT_ACCEPTED if action(self.vehicle) else mavlink.MAV_RESULT_DENIED

    def _cmd_arm(self, p: tuple[float, ...]) -> int:
        if p[0] >= 0.5:
            return self._with_vehicle(lambda v: v.arm())
        return self._with_vehicle(lambda v: v.disarm(force=int(p[1]) == 21196))

    def _cmd_set_mode(self, p: tuple[float, ...]) -> int:
        mode = self.autopilot.decode_mode(p)
        if mode is None:
            return mavlink.MAV_RESULT_DENIED
        return self._with_vehicle(lambda v: v.set_mode(mode))

    def _cmd_mission_start(self, p: tuple[float, ...]) -> int:
        """As ArduPilot: a mission already running goes on (a repeated command must not restart it)."""
        first = int(p[0]) if p[0] >= 1 else None

        def start(v: Vehicle) -> bool:
            running = v.mode == "AUTO" and v.armed and v.mission_state == MISSION_STATE_ACTIVE
            return True if running and first is None else v.start_mission(first)

        return self._with_vehicle(start)

    def _cmd_takeoff(self, p: tuple[float, ...]) -> int:
        alt = p[6]
        if self.vehicle is not None and self.autopilot.takeoff_amsl and not math.isnan(alt):
            alt -= self.vehicle.home[2]
        return self._with_vehicle(lambda v: v.takeoff(2.5 if math.isnan(alt) else alt))

    def _cmd_reposition(self, p: tuple[float, ...]) -> int:
        def go(v: Vehicle) -> bool:
            s = v.state
            lat = s.lat if math.isnan(p[4]) else p[4]
            lon = s.lon if math.isnan(p[5]) else p[5]
            alt = s.alt_rel if math.isnan(p[6]) else p[6] - v.home[2]
            return v.goto(lat, lon, alt)

        return self._with_vehicle(go)

    def _cmd_set_current(self, p: tuple[float, ...]) -> int:
        return self._with_vehicle(lambda v: v.set_current(int(p[0])))

    def _cmd_request_message(self, p: tuple[float, ...]) -> int:
        name = _MESSAGE_NAMES.get(int(p[0]))
        msg = self._message(name) if name else None
        if msg is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        self.link.send(msg)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_message_interval(self, p: tuple[float, ...]) -> int:
        name = _MESSAGE_NAMES.get(int(p[0]))
        if name is None or name == "HEARTBEAT":
            return mavlink.MAV_RESULT_UNSUPPORTED
        interval_us = p[1]
        if interval_us == 0:
            interval = DEFAULT_STREAMS.get(name, 0.0)
        else:
            interval = -1.0 if interval_us < 0 else interval_us / 1e6
        self.streams[name] = _Stream(interval, self.sim_time)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_autopilot_version(self, p: tuple[float, ...]) -> int:
        self.link.send(self._autopilot_version())
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_home(self, p: tuple[float, ...]) -> int:
        msg = self._home_position()
        if msg is None:
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        self.link.send(msg)
        return mavlink.MAV_RESULT_ACCEPTED

    _COMMANDS: dict[int, Callable[[MockAutopilot, tuple[float, ...]], int]] = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _cmd_arm,
        mavlink.MAV_CMD_DO_SET_MODE: _cmd_set_mode,
        mavlink.MAV_CMD_MISSION_START: _cmd_mission_start,
        mavlink.MAV_CMD_NAV_TAKEOFF: _cmd_takeoff,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda self, p: self._with_vehicle(
            lambda v: v.return_to_launch()
        ),
        mavlink.MAV_CMD_NAV_LAND: lambda self, p: self._with_vehicle(lambda v: v.land()),
        mavlink.MAV_CMD_DO_REPOSITION: _cmd_reposition,
        mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: _cmd_set_current,
        mavlink.MAV_CMD_REQUEST_MESSAGE: _cmd_request_message,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _cmd_message_interval,
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _cmd_autopilot_version,
        mavlink.MAV_CMD_GET_HOME_POSITION: _cmd_home,
    }

    # --- sent messages ----------------------------------------------------------------------

    def _message(self, name: str) -> Any | None:
        producer = _PRODUCERS.get(name)
        return None if producer is None else producer(self)

    def _boot_ms(self) -> int:
        return int(self.sim_time * 1000) & 0xFFFFFFFF

    def _heartbeat(self) -> Any:
        v = self.vehicle
        if v is None:
            return telemetry.heartbeat(self._mav, self.autopilot, "STABILIZE", False)
        return telemetry.heartbeat(self._mav, self.autopilot, v.mode, v.armed)

    def _global_position_int(self) -> Any:
        if self.vehicle is None:
            return telemetry.global_position_int(self._mav, self.sim_time, None)
        s = self.vehicle.state
        where = telemetry.Position(s.lat, s.lon, s.alt_amsl, s.alt_rel, s.vn, s.ve, s.vd,
                                   s.heading_deg)
        return telemetry.global_position_int(self._mav, self.sim_time, where)

    def _attitude(self) -> Any:
        yaw = 0.0 if self.vehicle is None else math.radians(self.vehicle.state.heading_deg)
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        return self._mav.attitude_encode(self._boot_ms(), 0.0, 0.0, yaw, 0.0, 0.0, 0.0)

    def _gps_raw_int(self) -> Any:
        v = self.vehicle
        if v is None:
            return self._mav.gps_raw_int_encode(
                int(self.sim_time * 1e6), 1, 0, 0, 0, 0xFFFF, 0xFFFF, 0, 0xFFFF, 0
            )
        s = v.state
        cog = round(s.heading_deg * 100) % 36000
        return self._mav.gps_raw_int_encode(
            int(self.sim_time * 1e6),
            3,
            round(s.lat * 1e7),
            round(s.lon * 1e7),
            round(s.alt_amsl * 1000),
            80,
            120,
            round(s.ground_speed * 100),
            cog,
            12,
        )

    def _sys_status(self) -> Any:
        sensors = (
            mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
            | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS
        )
        fence = mavlink.MAV_SYS_STATUS_GEOFENCE  # present with a stored fence; never breached
        present = sensors | (fence if self.missions.stored[FENCE] else 0)
        remaining = max(0.0, 100.0 - self._armed_time / 12.0)  # a 20-minute battery
        volts = 10.5 + 2.1 * remaining / 100.0
        return self._mav.sys_status_encode(
            present,
            sensors,
            sensors | fence,
            200,
            round(volts * 1000),
            1500 if self._armed_time else 50,
            round(remaining),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _extended_sys_state(self) -> Any:
        landed = self.vehicle is None or self.vehicle.landed
        state = mavlink.MAV_LANDED_STATE_ON_GROUND if landed else mavlink.MAV_LANDED_STATE_IN_AIR
        return self._mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, state)

    def _home_position(self) -> Any | None:
        v = self.vehicle
        if v is None:
            return None
        lat, lon, alt = v.home
        return self._mav.home_position_encode(
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        )

    def _mission_current(self) -> Any:
        v = self.vehicle
        if v is None:  # no position yet: no mission to fly
            return telemetry.mission_current(self._mav, self.autopilot, 0, 0, 0, "STABILIZE")
        s = v.state
        stored = len(self.missions.stored[MISSION])
        return telemetry.mission_current(
            self._mav, self.autopilot, s.current_seq, stored, s.mission_state, s.mode
        )

    def _autopilot_version(self) -> Any:
        zeros = [0] * 8
        return self._mav.autopilot_version_encode(
            _CAPABILITIES,
            self.autopilot.version,
            0,
            0,
            0,
            zeros,
            zeros,
            zeros,
            0,
            0,
            0x4D47_0000 + self.system_id,
        )

    def _send_beacon(self, event: Event) -> None:
        """Send what the firmware emits for a broadcast now; queue what comes later."""
        v = self.vehicle
        assert v is not None  # only a placed vehicle flies
        t = self._vehicle_t0 + event.time_s
        ctx = telemetry.BeaconContext(
            self.autopilot, self.system_id, self.epoch + t, t, v.home[2],
            v.state.heading_deg,
        )  # fmt: skip
        msgs, self._relays = telemetry.beacon_messages(self._mav, event, ctx, self._relays)
        for delay, msg in msgs:
            if delay > 0:
                self._later.append((self.sim_time + delay, msg))
            else:
                self.link.send(msg)

    def is_finished(self) -> bool:
        """The stored mission has been flown to its end."""
        return (
            self.vehicle is not None and self.vehicle.state.mission_state == MISSION_STATE_COMPLETE
        )

    def report(self) -> dict[str, Any]:
        """What the vehicle did, for the CLI's summary line and --json."""
        wall = max(self._clock() - self._wall0, 1e-9)
        s = self.vehicle.state if self.vehicle is not None else None
        return {
            "autopilot": self.autopilot.name,
            "system_id": self.system_id,
            "sim_time_s": round(self.sim_time, 3),
            "wall_time_s": round(wall, 3),
            "speedup": {"asked": self.speedup, "achieved": round(self.sim_time / wall, 2)},
            "stored": {
                name: len(self.missions.stored[k])
                for k, name in ((MISSION, "mission"), (FENCE, "fence"), (RALLY, "rally"))
            },
            "mission_finished": self.is_finished(),
            "items_reached": self.log.items_reached,
            "broadcasts": self.log.broadcasts,
            "distance_m": round(s.distance_m, 1) if s else 0.0,
            "warnings": self.log.warnings,
            "link": {
                "sent": self.link.sent,
                "received": self.link.received,
                "dropped_out": self.link.dropped_out,
                "dropped_in": self.link.dropped_in,
                "loss": self.link.loss,
            },
        }


_PRODUCERS: dict[str, Callable[[MockAutopilot], Any]] = {
    "HEARTBEAT": MockAutopilot._heartbeat,
    "GLOBAL_POSITION_INT": MockAutopilot._global_position_int,
    "ATTITUDE": MockAutopilot._attitude,
    "GPS_RAW_INT": MockAutopilot._gps_raw_int,
    "SYS_STATUS": MockAutopilot._sys_status,
    "EXTENDED_SYS_STATE": MockAutopilot._extended_sys_state,
    "HOME_POSITION": MockAutopilot._home_position,
    "MISSION_CURRENT": MockAutopilot._mission_current,
    "AUTOPILOT_VERSION": MockAutopilot._autopilot_version,
}
_MESSAGE_NAMES = {getattr(mavlink, f"MAVLINK_MSG_ID_{name}"): name for name in _PRODUCERS}

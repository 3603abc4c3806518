"""The kinematic vehicle (mission.fly.vehicle) as a MAVLink autopilot that any ground station can fly.

Why: a user checks the whole chain -- upload, arm, start, progress, logs -- against something that
behaves like ArduPilot Copter or PX4 without building SITL. The autopilot speaks MAVLink 2
through pymavlink's mavutil (mission.fly.link: udpout:, udpin:, tcp:, tcpin:), heartbeats from
component 1, serves the mission protocol for missions, fences and rally points
(mission.fly.protocol, with the firmware's checks in mission.fly.acceptance), the parameter
protocol (mission.fly.params), the commands ground stations send (mission.fly.command_handlers)
and streams the telemetry MAVSDK's plugins read (mission.fly.telemetry). No input crashes it:
a handler that fails answers MAV_RESULT_FAILED and the failure is kept in the report's warnings.

Time: the vehicle integrates simulated time, `speedup` times faster than wall time. Heartbeats
and telemetry run on simulated time (as SITL's scheduler with a speedup: a log holds 1 Hz
heartbeats of simulated time), with a heartbeat at least every wall second for the link's sake;
mission-protocol retries run on wall time. A .tlog stamps records with simulated time from the
start epoch, so a replay sees the real flight's speeds and duration.

Where it starts: at --home, or else (like a vehicle that gets a GPS fix later) at the home of the
first mission uploaded (the home the firmware stores in front of the items, or else the first
position); until then it reports no fix.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mission.commands import FENCE, FRAME_MISSION, GLOBAL_FRAMES, MISSION, RALLY
from mission.firmware import Firmware
from mission.fly import command_handlers, telemetry
from mission.fly.acceptance import check_item
from mission.fly.battery import Battery
from mission.fly.dynamics import VehicleParams
from mission.fly.link import Link
from mission.fly.params import ParamServer
from mission.fly.protocol import MissionServer, WireItem
from mission.fly.vehicle import (
    MISSION_STATE_ACTIVE,
    MISSION_STATE_COMPLETE,
    MISSION_STATE_PAUSED,
    Event,
    Vehicle,
)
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

_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


def to_mission_items(fw: Firmware, items: tuple[WireItem, ...]) -> list[MissionItem]:
    """Stored wire items as the vehicle model's MissionItems (plain degrees and metres); a
    command with a position in frame 2 carries degrees * 1e7 (ArduPilot stores x / y as they
    come), flown as a relative altitude."""
    out = []
    for w in items:
        params = w.params()
        if w.frame == FRAME_MISSION and w.command in fw.position_commands:
            params = (*params[:4], w.x / 1e7, w.y / 1e7, params[6])
        out.append(MissionItem(w.command, w.frame, params, bool(w.autocontinue)))
    return out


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
        self.seed = seed
        self.wind = wind
        self.gps_noise_m = gps_noise_m
        self.exit_after_mission = exit_after_mission
        self._clock = clock
        self.mav = link.encoder
        self.system_id = link.encoder.srcSystem
        self.vehicle: Vehicle | None = None
        self.epoch = time.time() if epoch is None else epoch  # Unix time of simulated time 0
        self._vehicle_t0 = 0.0
        self._relays = 0  # RELAY_STATUS 'on' bits
        self._later: list[tuple[float, Any]] = []  # (simulated time due, message)
        self._text_id = 0  # STATUSTEXT chunk id of the last long text
        self.sim_time = 0.0
        self.parameters = ParamServer(
            self.mav, link.send, autopilot, params or VehicleParams(), self._on_params
        )
        self.battery = Battery(self.params.battery_mah, self.params.cells)
        if home is not None:
            self._place(home)
        self.missions = MissionServer(
            self.mav,
            link.send,
            lambda kind, item, count: check_item(autopilot, kind, item, count),
            autopilot.capacity,
            autopilot.protocol,
            self._on_commit,
            self.say,
            clock,
        )
        self.missions.current = self._executing
        self.streams = {name: _Stream(interval) for name, interval in telemetry.STREAMS.items()}
        self.message_names = {
            getattr(mavlink, f"MAVLINK_MSG_ID_{n}"): n
            for n in (*telemetry.STREAMS, "AUTOPILOT_VERSION")
        }
        self.log = Tally()
        self._stop = threading.Event()
        self._wall0 = clock()
        self._pace = (self._wall0, 0.0, speedup)  # wall time, simulated time, rate since then
        self._last_beat = -math.inf  # wall time of the last HEARTBEAT

    @property
    def params(self) -> VehicleParams:
        """The vehicle model's limits, as the parameters set them."""
        return self.parameters.model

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
            if now - self._last_beat >= HEARTBEAT_S:  # the link's floor under simulated time
                self._send_stream("HEARTBEAT")
            self.guarded(self.missions.poll)
            done = self.log.finished_at_wall
            if self.exit_after_mission and done is not None and now - done >= LINGER_S:
                return
            self.link.wait(_MAX_WAIT_S)
            for msg in self.link.receive():
                self.guarded(self._dispatch, msg)

    def guarded(self, handler: Callable[..., Any], *args: Any) -> Any:
        """Run a handler of received input; an exception answers MAV_RESULT_FAILED (for a
        command) and is kept as a warning instead of ending the vehicle."""
        try:
            return handler(*args)
        except Exception as exc:  # noqa: BLE001 -- the vehicle must outlive any input
            where = traceback.extract_tb(exc.__traceback__)[-1]
            self.log.warnings.append(
                f"internal error {type(exc).__name__}: {exc} ({where.filename}:{where.lineno})"
            )
            return mavlink.MAV_RESULT_FAILED

    def _advance(self, now: float) -> None:
        """Step the vehicle up to the simulated time that wall time has reached."""
        wall_ref, sim_ref, rate = self._pace
        target = sim_ref + (now - wall_ref) * rate
        for _ in range(_MAX_STEPS):
            if self.sim_time + STEP_S > target:
                break
            self.sim_time += STEP_S
            v = self.vehicle
            if v is not None:
                self.battery.drain(STEP_S, not v.landed, math.sqrt(v.body.ground_speed2()))
                for event in v.step(STEP_S):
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
        snap = None  # one snapshot for every stream due at this step
        for name, stream in self.streams.items():
            if stream.interval > 0 and t + 1e-9 >= stream.due:
                snap = snap or self.snapshot()
                self._send_stream(name, snap)

    def _send_stream(self, name: str, snap: telemetry.Snapshot | None = None) -> None:
        stream = self.streams[name]
        stream.due = max(stream.due + stream.interval, self.sim_time)
        if name == "HEARTBEAT":
            self._last_beat = self._clock()
        msg = self.stream(name, snap)
        if msg is not None:
            self.link.send(msg)

    def set_stream(self, name: str, interval: float) -> None:
        """SET_MESSAGE_INTERVAL: seconds of simulated time between messages (< 0: off)."""
        self.streams[name] = _Stream(interval, self.sim_time)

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

    def _on_params(self, params: VehicleParams) -> None:
        if self.vehicle is not None:
            self.vehicle.set_params(params)
        self.battery.capacity_mah, self.battery.cells = params.battery_mah, params.cells

    def say(self, severity: int, text: str) -> None:
        """STATUSTEXT, chunked when over 50 characters."""
        self._text_id = self._text_id % 0xFFFF + 1
        for msg in telemetry.statustext(self.mav, severity, text, self._text_id):
            self.link.send(msg)

    # --- vehicle events ---------------------------------------------------------------------

    def _on_event(self, event: Event, now: float) -> None:
        kind = event.kind
        if kind == "current_changed":
            self.link.send(self.stream("MISSION_CURRENT"))
        elif kind == "item_reached":
            self.log.items_reached += 1
            self.link.send(self.mav.mission_item_reached_encode(event.seq))
        elif kind == "beacon":
            self.log.broadcasts += 1
            self._send_beacon(event)
        elif kind == "landed":
            self.log.landings += 1
        elif kind == "mission_finished":
            self.log.finished_at_wall = now
            self.link.send(self.stream("MISSION_CURRENT"))
            if self.exit_after_mission:  # linger at real time: no idle telemetry at K x in the log
                self._pace = (now, self.sim_time, 1.0)
        elif kind == "warning":
            text = str(event.detail.get("text", ""))
            self.log.warnings.append(text)
            self.say(mavlink.MAV_SEVERITY_WARNING, text)

    def _on_commit(self, kind: int) -> None:
        if kind != MISSION:
            return
        items = to_mission_items(self.autopilot, self.missions.stored[MISSION])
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

    def _executing(self) -> int:
        """The seq of the item an AUTO mission is flying (-1: none), for a download's `current`."""
        v = self.vehicle
        if (
            v is None
            or v.mode != "AUTO"
            or v.mission_state not in (MISSION_STATE_ACTIVE, MISSION_STATE_PAUSED)
        ):
            return -1
        return v.current_seq

    # --- received messages ------------------------------------------------------------------

    def _dispatch(self, msg: Any) -> None:
        if getattr(msg, "target_system", 0) not in (0, self.system_id):
            return
        if getattr(msg, "target_component", 0) not in (0, 1):  # for a camera, gimbal, ...
            return
        kind = msg.get_type()
        if self.missions.handle(msg) or self.parameters.handle(msg):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            command_handlers.on_command(self, msg)
        elif kind == "SET_MODE":
            command_handlers.on_set_mode(self, msg)
        elif kind == "MISSION_SET_CURRENT":
            command_handlers.set_current(self, msg.seq)

    # --- sent messages ----------------------------------------------------------------------

    def snapshot(self) -> telemetry.Snapshot:
        """The vehicle as telemetry reports it now."""
        v = self.vehicle
        stored = len(self.missions.stored[MISSION])
        fence = bool(self.missions.stored[FENCE])
        if v is None:  # no position yet: no mission to fly
            return telemetry.Snapshot(
                self.sim_time,
                None,
                "STABILIZE",
                False,
                True,
                None,
                (0.0, 0.0, 0.0),
                None,
                (0, 0, 0),
                self.battery,
                fence,
            )
        s = v.state
        where = telemetry.Position(
            s.lat, s.lon, s.alt_amsl, s.alt_rel, s.vn, s.ve, s.vd, s.heading_deg
        )
        return telemetry.Snapshot(
            self.sim_time, where, s.mode, s.armed, s.landed, v.current_command, v.body.accel,
            v.home, (s.current_seq, stored, s.mission_state), self.battery, fence,
        )  # fmt: skip

    def stream(self, name: str, snap: telemetry.Snapshot | None = None) -> Any | None:
        """The message of a telemetry stream (or AUTOPILOT_VERSION) for the vehicle now."""
        if name == "AUTOPILOT_VERSION":
            return self._autopilot_version()
        return telemetry.stream_message(self.mav, self.autopilot, name, snap or self.snapshot())

    def _autopilot_version(self) -> Any:
        zeros = [0] * 8
        return self.mav.autopilot_version_encode(
            _CAPABILITIES, self.autopilot.version, 0, 0, 0, zeros, zeros, zeros, 0, 0,
            0x4D47_0000 + self.system_id,
        )  # fmt: skip

    def _send_beacon(self, event: Event) -> None:
        """Send what the firmware emits for a broadcast now; queue what comes later."""
        v = self.vehicle
        assert v is not None  # only a placed vehicle flies
        t = self._vehicle_t0 + event.time_s
        ctx = telemetry.BeaconContext(
            self.autopilot, self.system_id, self.epoch + t, t, v.home[2],
            v.state.heading_deg,
        )  # fmt: skip
        msgs, self._relays = telemetry.beacon_messages(self.mav, event, ctx, self._relays)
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
            "battery_remaining": self.battery.remaining,
            "warnings": self.log.warnings,
            "link": {
                "sent": self.link.sent,
                "received": self.link.received,
                "dropped_out": self.link.dropped_out,
                "dropped_in": self.link.dropped_in,
                "loss": self.link.loss,
            },
        }

"""A scripted vehicle for the upload tests: the vehicle's own mission protocol
(mission.fly.protocol.MissionServer) on a pymavlink link to 127.0.0.1, in a thread, that can
refuse lists (MAV_MISSION_DENIED, as ArduPilot answers a second uploader) or stall them.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.commands import FENCE, MISSION, RALLY
from mission.firmware import firmware
from mission.fly.protocol import MissionServer
from mission.mavlink_env import mavutil


class ScriptedVehicle:
    """An ArduPilot-flavoured vehicle that serves the mission protocol, refuses the lists of
    the mission types in `deny` with MAV_MISSION_DENIED at their first item and never takes an
    item of the types in `stall` (counts_seen: the MISSION_COUNTs it got, by type)."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil().mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=1, source_component=1
        )
        self.deny: set[int] = set()
        self.stall: set[int] = set()
        self.counts_seen: list[int] = []
        self.server = MissionServer(
            self.conn.mav,
            lambda msg, _to: self.conn.mav.send(msg),  # udpout: one ground station
            lambda kind, _item, _count: (
                mavlink.MAV_MISSION_DENIED if kind in self.deny else mavlink.MAV_MISSION_ACCEPTED
            ),
            {MISSION: 700, FENCE: 200, RALLY: 20},
            firmware("ardupilot").protocol,
            lambda _kind: None,
            lambda _severity, _text: None,
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self) -> None:
        beat = 0.0
        while not self._stop.is_set():
            if time.monotonic() - beat > 0.5:
                beat = time.monotonic()
                self.conn.mav.heartbeat_send(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3
                )
            while (msg := self.conn.recv_msg()) is not None:
                if getattr(msg, "target_system", 1) not in (0, 1):
                    continue
                if msg.get_type() == "MISSION_COUNT":
                    self.counts_seen.append(msg.mission_type)
                if msg.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT") and (
                    msg.mission_type in self.stall
                ):
                    continue
                self.server.handle(msg)
            self.server.poll()
            time.sleep(0.002)

    def held(self, kind: int) -> list[tuple]:
        """The stored items as comparable tuples (NaN, e.g. a yaw left to the autopilot, as None)."""

        def value(v: object) -> object:
            return None if isinstance(v, float) and math.isnan(v) else v

        return [tuple(value(v) for v in (*it[1:3], *it[4:])) for it in self.server.stored[kind]]

    @contextmanager
    def running(self) -> Iterator[ScriptedVehicle]:
        self._thread.start()
        try:
            yield self
        finally:
            self._stop.set()
            self._thread.join(timeout=5)
            self.conn.close()

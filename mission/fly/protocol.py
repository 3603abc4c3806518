"""The vehicle side of the MAVLink mission protocol: mission, geofence and rally transfers.

A ground station uploads with MISSION_COUNT, the vehicle asks for every item with
MISSION_REQUEST_INT and answers MISSION_ACK; it downloads with MISSION_REQUEST_LIST ->
MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)*. Over a lossy link the vehicle
drives the upload, so it re-requests a missing item after a wall-clock timeout and gives up
after 5 s without progress (as PX4). The timeout follows the measured round trip (four times
its smoothed value, as TCP's, 50 ms .. 1 s): short on a LAN, where each lost packet then costs
little, and long enough on a slow link that an item still on its way is not asked for again
(MAVSDK counts every repeated request against its five retries). A transfer replaces the stored
list only once every item has arrived and passed the autopilot's checks, so a ground station
that stops half way leaves the previous mission in place, never half of a new one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.commands import FENCE, GLOBAL_FRAMES, LOCAL_FRAMES, MISSION, RALLY

REREQUEST_MIN_S, REREQUEST_MAX_S = 0.05, 1.0
FIRST_RTT_S = 0.025  # round-trip guess before the first measurement: a first timeout of 100 ms
GIVE_UP_S = 5.0

# MISSION_ITEM_INT carries x / y as degrees * 1e7 in global frames, metres * 1e4 in local ones
# and the plain value of param 5 / 6 otherwise (MAV_FRAME_MISSION).


def xy_scale(frame: int) -> float:
    """How MISSION_ITEM_INT scales param 5 / 6 into its integer x / y for this frame."""
    if frame in GLOBAL_FRAMES:
        return 1e7
    return 1e4 if frame in LOCAL_FRAMES else 1.0


class WireItem(NamedTuple):
    """One stored item exactly as MISSION_ITEM_INT carries it (x, y integers)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float

    @classmethod
    def from_message(cls, msg: Any) -> WireItem:
        """From MISSION_ITEM_INT, or legacy MISSION_ITEM (float x / y, as MAVProxy may send)."""
        x, y = msg.x, msg.y
        if msg.get_type() == "MISSION_ITEM":
            scale = xy_scale(msg.frame)
            x, y = round(x * scale), round(y * scale)
        return cls(
            msg.seq,
            msg.frame,
            msg.command,
            msg.current,
            msg.autocontinue,
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            int(x),
            int(y),
            msg.z,
        )

    def params(self) -> tuple[float, float, float, float, float, float, float]:
        """The seven params in plain units (degrees, metres), as a .plan holds them."""
        scale = xy_scale(self.frame)
        return (
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x / scale,
            self.y / scale,
            self.z,
        )


# Checks an item against what the autopilot accepts; returns a MAV_MISSION_RESULT.
Validator = Callable[[int, WireItem], int]
# Sends one message built by the encoder (already addressed to the ground station).
Sender = Callable[[Any], None]


@dataclass
class _Upload:
    """An upload in progress: who sends it, how many items, what has arrived."""

    mission_type: int
    count: int
    peer: tuple[int, int]
    items: list[WireItem]
    requested_at: float
    progress_at: float
    repeated: bool = False  # the awaited item was asked for more than once: no RTT sample


class MissionServer:
    """Stores mission, fence and rally lists and serves the mission protocol for them."""

    def __init__(
        self,
        encoder: Any,
        send: Sender,
        validate: Validator,
        capacity: dict[int, int],
        on_commit: Callable[[int], None],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._mav = encoder
        self._send = send
        self._validate = validate
        self._capacity = capacity
        self._on_commit = on_commit
        self._clock = clock
        self._upload: _Upload | None = None
        self._rtt = FIRST_RTT_S
        self.stored: dict[int, tuple[WireItem, ...]] = {MISSION: (), FENCE: (), RALLY: ()}

    @property
    def rerequest_s(self) -> float:
        """How long the vehicle waits for a requested item before asking again."""
        return min(max(4.0 * self._rtt, REREQUEST_MIN_S), REREQUEST_MAX_S)

    def handle(self, msg: Any) -> bool:
        """Serve one received message; False if it is not part of the mission protocol."""
        handler = self._HANDLERS.get(msg.get_type())
        if handler is None:
            return False
        handler(self, msg)
        return True

    def poll(self) -> None:
        """Re-request the awaited item after a timeout; abandon a stalled upload."""
        up = self._upload
        if up is None:
            return
        now = self._clock()
        if now - up.progress_at > GIVE_UP_S:
            self._upload = None
            self._ack(up.peer, up.mission_type, mavlink.MAV_MISSION_OPERATION_CANCELLED)
        elif now - up.requested_at > self.rerequest_s:
            self._request(up, repeat=True)

    # --- upload (ground station -> vehicle) -------------------------------------------------

    def _on_count(self, msg: Any) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.mission_type
        if kind not in self.stored:
            self._ack(peer, kind, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        if msg.count > self._capacity[kind]:
            self._upload = None
            self._ack(peer, kind, mavlink.MAV_MISSION_NO_SPACE)
            return
        if msg.count == 0:
            self._upload = None
            self._commit(peer, kind, ())
            return
        now = self._clock()
        self._upload = _Upload(kind, msg.count, peer, [], now, now)
        self._request(self._upload)

    def _on_item(self, msg: Any) -> None:
        up = self._upload
        if up is None or msg.mission_type != up.mission_type or msg.seq != len(up.items):
            return  # a duplicate or a stray item: the awaited one is re-requested on timeout
        item = WireItem.from_message(msg)
        verdict = self._validate(up.mission_type, item)
        if verdict != mavlink.MAV_MISSION_ACCEPTED:
            self._upload = None
            self._ack(up.peer, up.mission_type, verdict)
            return
        up.items.append(item)
        up.progress_at = self._clock()
        if not up.repeated:  # Karn: only an item asked for once times the round trip
            self._rtt += 0.125 * (up.progress_at - up.requested_at - self._rtt)
        if len(up.items) == up.count:
            self._upload = None
            self._commit(up.peer, up.mission_type, tuple(up.items))
        else:
            self._request(up)

    def _on_ack(self, msg: Any) -> None:
        up = self._upload
        if (
            up is not None
            and msg.mission_type == up.mission_type
            and msg.type != mavlink.MAV_MISSION_ACCEPTED
        ):
            self._upload = None  # the ground station cancelled its upload

    def _request(self, up: _Upload, repeat: bool = False) -> None:
        up.requested_at = self._clock()
        up.repeated = repeat
        self._send(self._mav.mission_request_int_encode(*up.peer, len(up.items), up.mission_type))

    def _commit(self, peer: tuple[int, int], kind: int, items: tuple[WireItem, ...]) -> None:
        self.stored[kind] = items
        self._ack(peer, kind, mavlink.MAV_MISSION_ACCEPTED)
        self._on_commit(kind)

    def _ack(self, peer: tuple[int, int], kind: int, result: int) -> None:
        self._send(self._mav.mission_ack_encode(*peer, result, kind))

    # --- download (vehicle -> ground station) and clear ------------------------------------

    def _on_request_list(self, msg: Any) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        items = self.stored.get(msg.mission_type)
        if items is None:
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        self._send(self._mav.mission_count_encode(*peer, len(items), msg.mission_type))

    def _on_request(self, msg: Any) -> None:
        """MISSION_REQUEST_INT gets MISSION_ITEM_INT; legacy MISSION_REQUEST gets MISSION_ITEM."""
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        items = self.stored.get(msg.mission_type, ())
        if msg.seq >= len(items):
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        it = items[msg.seq]
        if msg.get_type() == "MISSION_REQUEST_INT":
            x, y, encode = it.x, it.y, self._mav.mission_item_int_encode
        else:
            scale = xy_scale(it.frame)
            x, y, encode = it.x / scale, it.y / scale, self._mav.mission_item_encode
        self._send(
            encode(
                *peer,
                it.seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                x,
                y,
                it.z,
                msg.mission_type,
            )
        )

    def _on_clear(self, msg: Any) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        kinds = (
            list(self.stored)
            if msg.mission_type == mavlink.MAV_MISSION_TYPE_ALL
            else [msg.mission_type]
        )
        if any(k not in self.stored for k in kinds):
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        for kind in kinds:
            self.stored[kind] = ()
            self._on_commit(kind)
        self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_ACCEPTED)

    _HANDLERS: dict[str, Callable[[MissionServer, Any], None]] = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_ACK": _on_ack,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_CLEAR_ALL": _on_clear,
    }

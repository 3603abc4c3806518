"""The vehicle side of the MAVLink mission protocol: mission, geofence and rally transfers.

A ground station uploads with MISSION_COUNT, the vehicle asks for every item with the firmware's
request message (ArduPilot MISSION_REQUEST, PX4 MISSION_REQUEST_INT) and answers MISSION_ACK; it
downloads with MISSION_REQUEST_LIST -> MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)*.
The firmware's rules (mission.firmware.MissionProtocol) decide the timing -- re-request after
its retry time, cancel after its upload timeout, both on wall time -- and the answers to an item
out of sequence, to an item or MISSION_COUNT from another uploader and to a download during an
upload. One upload at a time: the uploader is its system, component and network address, so two
ground stations with MAVSDK's default ids still never feed one upload, and every reply goes to
the uploader alone. A transfer replaces the stored list only once every item has arrived and
passed the autopilot's checks: the vehicle holds the old list or the new one, never a mix.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.commands import FENCE, GLOBAL_FRAMES, LOCAL_FRAMES, MISSION, RALLY
from mission.firmware import MissionProtocol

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


# Checks an item (of an upload of `count` items) against what the autopilot accepts; returns a
# MAV_MISSION_RESULT.
Validator = Callable[[int, WireItem, int], int]
# Sends one message built by the encoder to a network address (None: wherever the link sends).
Sender = Callable[[Any, Any], None]
# Sends a STATUSTEXT (severity, text).
Say = Callable[[int, str], None]


class Peer(NamedTuple):
    """Who a message comes from: MAVLink system and component, and its network address."""

    system: int
    component: int
    address: Any

    @classmethod
    def of(cls, msg: Any) -> Peer:
        return cls(msg.get_srcSystem(), msg.get_srcComponent(), getattr(msg, "source", None))


@dataclass
class _Upload:
    """An upload in progress: who sends it, how many items, what has arrived."""

    mission_type: int
    count: int
    peer: Peer
    items: list[WireItem]
    requested_at: float
    progress_at: float


class MissionServer:
    """Stores mission, fence and rally lists and serves the mission protocol for them."""

    def __init__(
        self,
        encoder: Any,
        send: Sender,
        validate: Validator,
        capacity: dict[int, int],
        rules: MissionProtocol,
        on_commit: Callable[[int], None],
        say: Say,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._mav = encoder
        self._send = send
        self._validate = validate
        self._capacity = capacity
        self.rules = rules
        self._on_commit = on_commit
        self._say = say
        self._clock = clock
        self._upload: _Upload | None = None
        self.current = lambda: -1  # seq of the item being flown: the `current` flag of a download
        self.stored: dict[int, tuple[WireItem, ...]] = {MISSION: (), FENCE: (), RALLY: ()}

    @property
    def uploading(self) -> bool:
        return self._upload is not None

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
        if now - up.progress_at > self.rules.give_up_s:
            self._upload = None
            self._ack(up.peer, up.mission_type, mavlink.MAV_MISSION_OPERATION_CANCELLED)
        elif now - up.requested_at > self.rules.rerequest_s:
            self._request(up)

    # --- upload (ground station -> vehicle) -------------------------------------------------

    def _on_count(self, msg: Any) -> None:
        peer = Peer.of(msg)
        kind = msg.mission_type
        up = self._upload
        if up is not None and up.peer != peer:  # one uploader at a time
            self._ack(peer, kind, self.rules.busy_count)
            return
        if kind not in self.stored:
            self._ack(peer, kind, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        self._upload = None  # the uploader may start again (its MISSION_COUNT came twice)
        if msg.count > self._capacity[kind]:
            self._ack(peer, kind, mavlink.MAV_MISSION_NO_SPACE)
            self._say(
                mavlink.MAV_SEVERITY_WARNING, f"Only {self._capacity[kind]} items are supported"
            )
            return
        if msg.count == 0:
            self._commit(peer, kind, ())
            return
        now = self._clock()
        self._upload = _Upload(kind, msg.count, peer, [], now, now)
        self._request(self._upload)

    def _on_item(self, msg: Any) -> None:
        up = self._upload
        peer = Peer.of(msg)
        if up is None or msg.mission_type != up.mission_type:
            return  # a late duplicate after the upload, or a stray item: nothing to do with it
        if peer != up.peer:  # another ground station: never part of this upload
            if self.rules.foreign_item is None:
                self._say(mavlink.MAV_SEVERITY_CRITICAL, "REJ. MIS ITEM: partner id mismatch")
            else:
                self._ack(peer, up.mission_type, self.rules.foreign_item)
            return
        if msg.seq != len(up.items):
            if self.rules.out_of_sequence is not None:
                self._ack(peer, up.mission_type, self.rules.out_of_sequence)
            return  # the awaited item is asked for again after the retry time
        item = WireItem.from_message(msg)
        verdict = self._validate(up.mission_type, item, up.count)
        if verdict != mavlink.MAV_MISSION_ACCEPTED:
            self._upload = None
            self._ack(up.peer, up.mission_type, verdict)
            return
        up.items.append(item)
        up.progress_at = self._clock()
        if len(up.items) == up.count:
            self._upload = None
            self._commit(up.peer, up.mission_type, tuple(up.items))
        else:
            self._request(up)

    def _on_ack(self, msg: Any) -> None:
        up = self._upload
        if (
            up is not None
            and Peer.of(msg) == up.peer
            and msg.mission_type == up.mission_type
            and msg.type != mavlink.MAV_MISSION_ACCEPTED
        ):
            self._upload = None  # the ground station cancelled its upload

    def _request(self, up: _Upload) -> None:
        up.requested_at = self._clock()
        peer = up.peer
        if self.rules.request == "MISSION_REQUEST":
            encode = self._mav.mission_request_encode
        else:
            encode = self._mav.mission_request_int_encode
        self._send(
            encode(peer.system, peer.component, len(up.items), up.mission_type), peer.address
        )

    def _commit(self, peer: Peer, kind: int, items: tuple[WireItem, ...]) -> None:
        self.stored[kind] = items
        self._ack(peer, kind, mavlink.MAV_MISSION_ACCEPTED)
        if self.rules.done_text and kind == MISSION:
            self._say(mavlink.MAV_SEVERITY_INFO, self.rules.done_text)
        self._on_commit(kind)

    def _ack(self, peer: Peer, kind: int, result: int) -> None:
        self._send(
            self._mav.mission_ack_encode(peer.system, peer.component, result, kind), peer.address
        )

    def _busy(self, peer: Peer, kind: int) -> bool:
        """A download or clear during an upload: refused (ArduPilot) or ignored (PX4)."""
        if self._upload is None:
            return False
        if self.rules.busy_download is None:
            self._say(mavlink.MAV_SEVERITY_INFO, "Mission download request ignored, already active")
        else:
            self._ack(peer, kind, self.rules.busy_download)
        return True

    # --- download (vehicle -> ground station) and clear ------------------------------------

    def _on_request_list(self, msg: Any) -> None:
        peer = Peer.of(msg)
        items = self.stored.get(msg.mission_type)
        if items is None:
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        if self._busy(peer, msg.mission_type):
            return
        count = self._mav.mission_count_encode(
            peer.system, peer.component, len(items), msg.mission_type
        )
        self._send(count, peer.address)

    def _on_request(self, msg: Any) -> None:
        """MISSION_REQUEST_INT gets MISSION_ITEM_INT; legacy MISSION_REQUEST gets MISSION_ITEM;
        `current` marks the item being flown (ArduPilot's get_item, PX4's send_mission_item)."""
        peer = Peer.of(msg)
        items = self.stored.get(msg.mission_type, ())
        if self._busy(peer, msg.mission_type):
            return
        if msg.seq >= len(items):
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        it = items[msg.seq]
        current = int(msg.mission_type == MISSION and it.seq == self.current())
        if msg.get_type() == "MISSION_REQUEST_INT":
            x, y, encode = it.x, it.y, self._mav.mission_item_int_encode
        else:
            scale = xy_scale(it.frame)
            x, y, encode = it.x / scale, it.y / scale, self._mav.mission_item_encode
        self._send(
            encode(
                peer.system,
                peer.component,
                it.seq,
                it.frame,
                it.command,
                current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                x,
                y,
                it.z,
                msg.mission_type,
            ),
            peer.address,
        )

    def _on_clear(self, msg: Any) -> None:
        peer = Peer.of(msg)
        kinds = (
            list(self.stored)
            if msg.mission_type == mavlink.MAV_MISSION_TYPE_ALL
            else [msg.mission_type]
        )
        if any(k not in self.stored for k in kinds):
            self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        if self._upload is not None:  # ArduPilot: MAV_MISSION_ERROR while receiving; PX4: ignored
            if self.rules.busy_download is None:
                self._say(mavlink.MAV_SEVERITY_CRITICAL, "WPM: IGN CLEAR CMD: Busy")
            else:
                self._ack(peer, msg.mission_type, mavlink.MAV_MISSION_ERROR)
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

"""Download a mission, fence or rally list from the vehicle, asking again until a deadline.

Why not MAVSDK's own download: it re-requests a lost item only after its timeout and gives up
after five tries of one item, so over a lossy link most lists never arrive (measured against
`sim-vehicle --loss 0.3`: 7 of 8 downloads of a 47-item fence ended in TIMEOUT, 5 to 24 s each).
This one speaks the MAVLink mission protocol through MAVSDK's MavlinkDirect plugin, on
MAVSDK's own link and ids: MISSION_REQUEST_LIST -> MISSION_COUNT, then MISSION_REQUEST_INT(seq)
-> MISSION_ITEM_INT for each seq, each request repeated until answered, and a MISSION_ACK at the
end. A request is repeated after four smoothed round trips (as the vehicle side does it,
mission.fly.protocol), so a lost packet costs little on a LAN and a slow radio is not flooded.
It returns MAVSDK MissionRaw items, ready to upload again.
"""

from __future__ import annotations

import json
import math
import queue
import time
from collections.abc import Callable
from typing import Any

FIRST_RTT_S = 0.025  # round-trip guess before the first answer
RETRY_MIN_S, RETRY_MAX_S = 0.02, 1.0
_ITEM_FIELDS = ("param1", "param2", "param3", "param4", "x", "y", "z")


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)


def download_list(system: Any, mission_type: int, left: Callable[[], float]) -> list[Any] | None:
    """The list of this mission_type the vehicle holds, or None once left() reaches 0."""
    from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
    from mavsdk.plugins.mission_raw import MissionItem

    direct = MavlinkDirect(system)
    sysid = system.get_system_id()
    inbox: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()

    def receive(message: Any, _user: Any) -> None:
        if message.system_id != sysid:
            return
        fields = json.loads(message.fields_json)
        if fields.get("mission_type", 0) == mission_type:
            inbox.put((message.message_name, fields))

    def send(name: str, **fields: int) -> None:
        body = {"target_system": sysid, "target_component": 1, "mission_type": mission_type}
        direct.send_message(MavlinkMessage(name, 0, 0, sysid, 1, json.dumps({**body, **fields})))

    rtt = [FIRST_RTT_S]

    def ask(name: str, wanted: str, **fields: int) -> dict[str, Any] | None:
        """Send a request until the wanted answer (for this seq) comes, or time is up."""
        tries = 0
        while left() > 0:
            send(name, **fields)
            tries += 1
            sent = time.monotonic()
            retry = min(max(4.0 * rtt[0], RETRY_MIN_S), RETRY_MAX_S)
            try:
                got_name, got = inbox.get(timeout=min(retry, left()))
            except queue.Empty:
                continue
            while True:
                if got_name == wanted and got.get("seq", fields.get("seq")) == fields.get("seq"):
                    if tries == 1:  # Karn: only an answer to a single request times the trip
                        rtt[0] += 0.125 * (time.monotonic() - sent - rtt[0])
                    return got
                try:
                    got_name, got = inbox.get_nowait()
                except queue.Empty:
                    break
        return None

    handles = [
        direct.subscribe_message(name, receive) for name in ("MISSION_COUNT", "MISSION_ITEM_INT")
    ]
    try:
        count = ask("MISSION_REQUEST_LIST", "MISSION_COUNT")
        if count is None:
            return None
        items = []
        for seq in range(int(count["count"])):
            got = ask("MISSION_REQUEST_INT", "MISSION_ITEM_INT", seq=seq)
            if got is None:
                return None
            params = [_number(got[f]) for f in _ITEM_FIELDS]
            items.append(
                MissionItem(
                    seq,
                    int(got["frame"]),
                    int(got["command"]),
                    int(got["current"]),
                    int(got["autocontinue"]),
                    *params[:4],
                    int(params[4]),
                    int(params[5]),
                    params[6],
                    mission_type,
                )  # fmt: skip
            )
        send("MISSION_ACK", type=0)
        return items
    finally:
        for handle in handles:
            direct.unsubscribe_message(handle)

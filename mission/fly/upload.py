"""Upload a mission to an autopilot through MAVSDK 4, start it and follow it, within a deadline.

Order matters: fence first, then rally points, then the mission (a later fence upload would
reset MAVSDK's mission progress). Every MAVSDK call is made asynchronously and waited for with
the time left, so a dead link can never hang the caller; an upload that stops half way is
cancelled, never reported as done. Success is MAVSDK's SUCCESS only, i.e. the vehicle's
MISSION_ACK(ACCEPTED) after the last item. On a lossy link MAVSDK gives up after five retries of
one item, or when that final ack is lost; the whole upload is then tried again while time is
left (the vehicle replaces a list only when a transfer completes, so a retry is harmless).
Checking by download instead would cost more: MAVSDK re-requests a lost item only after its own
timeout, while during an upload the vehicle re-requests at once.

    with Session("udpin://0.0.0.0:14550", timeout_s=30) as s:
        s.connect()
        s.upload(plan_text("area.plan"))
        s.start()
        for done, total in s.follow(): ...
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from geo.errors import InputError

_POLL_S = 0.1  # how often follow() looks at the mission progress
_RETRY_PAUSE_S = 0.05  # before trying a transfer again: MAVSDK may still be closing the last one
_LOST_S = 5.0  # a vehicle silent this long is lost (MAVSDK itself says so after 3 s)


class LinkError(Exception):
    """The vehicle could not be reached or refused: one line for the user, exit status 1."""


def plan_text(path: str | Path) -> str:
    """The QGroundControl .plan text MAVSDK imports: the file itself when it is a .plan,
    else (QGC WPL 110 from Mission Planner, MAVProxy, ...) the mission rewritten as one."""
    from mission.formats import read_mission
    from mission.formats.plan import dumps_plan

    mission = read_mission(path)  # InputError on anything unreadable
    text = Path(path).read_text(encoding="utf-8-sig")
    return text if text.lstrip().startswith("{") else dumps_plan(mission)


def mavsdk_url(url: str) -> str:
    """MAVSDK's 'udpin://host:port' also from mavutil's 'udpin:host:port' spelling."""
    if "://" in url:
        return url
    scheme, _, rest = url.partition(":")
    return f"{scheme}://{rest}"


@dataclass
class Deadline:
    """Wall-clock budget shared by every step."""

    seconds: float
    start: float = field(default_factory=time.monotonic)

    def left(self) -> float:
        return max(0.0, self.start + self.seconds - time.monotonic())

    def expired(self) -> bool:
        return self.left() <= 0.0


def _await(
    begin: Callable[[Callable[..., None]], None], deadline: Deadline
) -> tuple[Any, ...] | None:
    """Start an async MAVSDK call and wait for its final callback; None if time ran out.

    Callbacks come on MAVSDK's thread, where exceptions are swallowed, so this one only stores
    its arguments. Progress callbacks (result NEXT) are passed to `begin`'s caller separately.
    """
    done = threading.Event()
    box: list[tuple[Any, ...]] = []

    def callback(*args: Any) -> None:
        box.append(args)
        done.set()

    begin(callback)
    return box[0] if done.wait(deadline.left()) else None


_NOT_RETRIED_REASONS = {
    "TOO_MANY_MISSION_ITEMS": "too many items for its storage",
    "UNSUPPORTED": "an unsupported command or frame",
    "DENIED": "upload denied",
    "INVALID_ARGUMENT": "an invalid parameter",
    "NO_MISSION_AVAILABLE": "no items",
    "INT_MESSAGES_NOT_SUPPORTED": "it does not speak MISSION_ITEM_INT",
    "CURRENT_INVALID": "no current item",
    "MISSION_TYPE_NOT_CONSISTENT": "mixed mission types",
}


@dataclass
class _Kind:
    """One of the three lists MAVSDK transfers, with its upload call."""

    name: str
    items: list[Any]
    upload: Callable[[list[Any], Callable[..., None]], None]


class Session:
    """A ground station session: one MAVSDK instance, one vehicle, one deadline."""

    def __init__(self, url: str, timeout_s: float, verbose: bool = False) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe

        log_subscribe(lambda level, message, file, line: not verbose)  # MAVSDK's chatter, off
        self.url = mavsdk_url(url)
        self.deadline = Deadline(timeout_s)
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.system: Any = None
        self.mission_raw: Any = None
        self.report: dict[str, Any] = {"connect": url}

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.sdk.destroy()

    # --- steps ------------------------------------------------------------------------------

    def connect(self) -> None:
        """Open the link and wait for an autopilot on it."""
        from mavsdk import ConnectionResult
        from mavsdk.plugins.mission_raw import MissionRaw

        result = self.sdk.add_any_connection(self.url)
        if result != ConnectionResult.SUCCESS:
            raise InputError(f"--connect {self.url}: MAVSDK cannot open it: {result.name}")
        self.system = self.sdk.first_autopilot(self.deadline.left())
        if self.system is None:
            raise LinkError(f"no vehicle found on {self.url} within {self.deadline.seconds:g} s")
        self.mission_raw = MissionRaw(self.system)
        self.report["vehicle"] = {
            "system_id": self.system.get_system_id(),
            "autopilot": self.system.autopilot_type().name.lower(),
        }

    def upload(self, plan: str, source: str = "mission") -> dict[str, int]:
        """Import .plan text with MAVSDK (for this vehicle's firmware) and upload all of it."""
        from mission.formats.mavsdk_import import import_plan_text

        mr = self.mission_raw
        data = import_plan_text(mr, plan, source)
        if not data.mission_items:
            raise InputError(f"{source}: the mission has no items")
        kinds = [
            _Kind("fence", data.geofence_items, mr.upload_geofence_async),
            _Kind("rally points", data.rally_items, mr.upload_rally_points_async),
            _Kind("mission", data.mission_items, self._upload_mission_async),
        ]
        began = time.monotonic()
        counts = {}
        for kind in kinds:
            if kind.items:
                counts[kind.name] = len(kind.items)
                self._transfer(kind)
        self.report["uploaded"] = counts
        self.report["upload_s"] = round(time.monotonic() - began, 3)
        return counts

    def start(self) -> None:
        """Arm, then start the mission (MAVSDK switches to the mission mode).

        MAVSDK retries a command three times; over a lossy link that can still time out, and
        both commands are safe to repeat, so a timeout is retried while time is left.
        """
        from mavsdk.plugins.action import Action, ActionResult
        from mavsdk.plugins.mission_raw import MissionRawResult

        action = Action(self.system)
        self._command(
            "arm the vehicle", action.arm_async, ActionResult.SUCCESS, ActionResult.TIMEOUT
        )
        self._command(
            "start the mission",
            self.mission_raw.start_mission_async,
            MissionRawResult.SUCCESS,
            MissionRawResult.TIMEOUT,
        )
        self.report["started"] = True

    def _command(
        self, what: str, begin: Callable[[Callable[..., None]], None], ok: Any, timeout: Any
    ) -> None:
        while True:
            got = _await(begin, self.deadline)
            if got is None or (got[0] == timeout and self.deadline.expired()):
                raise LinkError(f"timed out after {self.deadline.seconds:g} s trying to {what}")
            if got[0] == ok:
                return
            if got[0] != timeout:
                raise LinkError(f"vehicle refused to {what}: {got[0].name}")

    def follow(self) -> Iterator[tuple[int, int]]:
        """Yield (items done, total) once per item of progress, until the mission is finished."""
        mr = self.mission_raw
        done = 0
        silent_since: float | None = None
        began = time.monotonic()
        while True:
            progress = mr.mission_progress()
            while progress.total > 0 and done < min(progress.current, progress.total):
                done += 1
                yield done, progress.total
            if mr.is_mission_finished():
                self.report["finished"] = True
                self.report["flight_wall_s"] = round(time.monotonic() - began, 3)
                return
            if self.system.is_connected():
                silent_since = None
            else:
                silent_since = silent_since or time.monotonic()
                if time.monotonic() - silent_since > _LOST_S:
                    raise LinkError(f"lost the vehicle at item {done} of {progress.total}")
            if self.deadline.expired():
                raise LinkError(
                    f"timed out after {self.deadline.seconds:g} s: mission at item {done} of {progress.total}"
                )
            time.sleep(min(_POLL_S, self.deadline.left()))

    # --- transfers --------------------------------------------------------------------------

    def _upload_mission_async(self, items: list[Any], callback: Callable[..., None]) -> None:
        """The mission upload with progress, so a refusal can name the item the vehicle refused."""
        from mavsdk.plugins.mission_raw import MissionPlan, MissionRawResult

        def on_result(result: Any, data: Any, _user: Any) -> None:
            if result == MissionRawResult.NEXT:
                self._last_progress = data.progress
            else:
                callback(result, None)

        self._last_progress = 0.0
        self.mission_raw.upload_mission_with_progress_async(MissionPlan(items), on_result)

    def _transfer(self, kind: _Kind) -> None:
        """Upload one list, again after a timeout while time is left; raise on a refusal."""
        from mavsdk.plugins.mission_raw import MissionRawResult

        attempts = 0
        while True:
            attempts += 1
            got = _await(lambda cb: kind.upload(kind.items, cb), self.deadline)
            if got is None:
                self._cancel()
                break
            result = got[0]
            if result == MissionRawResult.SUCCESS:
                self.report.setdefault("attempts", {})[kind.name] = attempts
                return
            if result.name in _NOT_RETRIED_REASONS:
                raise LinkError(
                    f"vehicle refused the {kind.name}: {self._refusal(kind, result.name)}"
                )
            if self.deadline.expired():
                break
            time.sleep(min(_RETRY_PAUSE_S, self.deadline.left()))
        raise LinkError(
            f"timed out after {self.deadline.seconds:g} s uploading the {kind.name}"
            f" ({len(kind.items)} items, {attempts} attempts): not uploaded"
        )

    def _refusal(self, kind: _Kind, result: str) -> str:
        """Why, in words; for the mission also which item (the last one the vehicle asked for)."""
        reason = f"{_NOT_RETRIED_REASONS[result]} ({result})"
        if kind.name != "mission" or result == "TOO_MANY_MISSION_ITEMS":
            return reason
        seq = round(self._last_progress * (len(kind.items) + 1)) - 1
        if not 0 <= seq < len(kind.items):
            return reason
        return f"item seq {seq} (command {kind.items[seq].command}): {reason}"

    def _cancel(self) -> None:
        from mavsdk.plugins.mission_raw.mission_raw import MissionRawError

        try:
            self.mission_raw.cancel_mission_upload()
        except MissionRawError:
            pass  # nothing in flight any more

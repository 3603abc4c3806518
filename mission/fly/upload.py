"""Upload a mission to an autopilot through MAVSDK 4, start it and follow it, within deadlines.

All or nothing: the vehicle replaces a list (mission, fence, rally points) only when a transfer
completes, but a plan is three lists. So the fence and rally points the vehicle holds are
downloaded first (a list it already holds is not sent again), the new ones go up before the
mission (an empty one in a .plan clears the vehicle's), and if the mission (or rally points)
then fail, the lists already changed are put back as they were. The mission goes last because
any MAVSDK transfer resets its mission progress to that list's length (MAVSDK
`mission_raw_impl.cpp`: `upload_mission_items_async`, `convert_items`); downloads go through
mission.fly.list_download, which leaves it alone. What the vehicle holds after a failure is stated, per list: 'old', 'new' or
'unknown' (a restore that failed too).

Every MAVSDK call is made asynchronously and waited for with the time left, so a dead link can
never hang the caller and Ctrl-C is honoured within a poll. Success is MAVSDK's SUCCESS only,
i.e. the vehicle's MISSION_ACK(ACCEPTED) after the last item. On a lossy link MAVSDK gives up
after five retries of one item, or when that final ack is lost; the upload is then tried again
while time is left. When the final ack may have been lost (the vehicle had asked for the last
item), the list is downloaded to learn whether the vehicle took it. Phases have their own
budgets: `timeout_s` for finding the vehicle, each upload and each command; a flight gets its
estimated time (mission.fly.flight_time) times FOLLOW_FACTOR plus FOLLOW_MARGIN_S.

    with Session("udpin://0.0.0.0:14550", timeout_s=30) as s:
        s.connect()
        plan = load_plan("area.plan")
        s.upload(plan.text, whole=plan.whole)
        s.start()
        for done, total in s.follow(flight_time.estimate_s(plan.mission)): ...
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from geo.errors import InputError
from mission.commands import FENCE, MISSION, RALLY
from mission.firmware import FIRMWARES
from mission.model import Mission

_POLL_S = 0.1  # how often follow() looks at the mission progress
_RETRY_PAUSE_S = 0.05  # before trying a transfer again: MAVSDK may still be closing the last one
_LOST_S = 5.0  # a vehicle silent this long is lost (MAVSDK itself says so after 3 s)
RESTORE_S = 20.0  # checking and putting back the old lists after a failure, on top of timeout_s
FOLLOW_FACTOR = 1.5  # a flight may take this much longer than estimated (wind, slow turns) ...
FOLLOW_MARGIN_S = 60.0  # ... plus this
DISARM_S = 30.0  # after the mission's end, until a vehicle that landed reports disarmed
_WAKE_S = 1.0  # extra wait for a MAVSDK callback that has its own timeout
# MAVSDK's own transfer timeout (default 0.5 s) fires before ArduPilot re-requests an item
# (1 s, libraries/GCS_MAVLink/MissionItemProtocol.cpp update()) and counts against MAVSDK's
# five retries, so under loss uploads failed that the vehicle would have completed: wait longer
# than the slowest firmware's re-request, and let the vehicle drive the retries.
MAVSDK_TIMEOUT_S = max(fw.protocol.rerequest_s for fw in FIRMWARES.values()) + 0.5


class LinkError(Exception):
    """The vehicle could not be reached or refused: one line for the user, exit status 1."""


class _TransferFailed(LinkError):
    """One list did not go up; `maybe_taken`: the vehicle may hold it all the same."""

    def __init__(self, message: str, maybe_taken: bool) -> None:
        super().__init__(message)
        self.maybe_taken = maybe_taken


@dataclass(frozen=True)
class PlanFile:
    """A mission file ready for upload: MAVSDK's input text and what it holds."""

    text: str  # QGroundControl .plan text
    mission: Mission
    whole: bool  # a .plan: its fence and rally points replace the vehicle's, even when empty


def load_plan(path: str | Path) -> PlanFile:
    """The .plan text MAVSDK imports: the file itself when it is a .plan, else (QGC WPL 110
    from Mission Planner, MAVProxy, ...) the mission rewritten as one."""
    from mission.formats import read_mission
    from mission.formats.plan import dumps_plan

    mission = read_mission(path)  # InputError on anything unreadable
    text = Path(path).read_text(encoding="utf-8-sig")
    if text.lstrip().startswith("{"):
        return PlanFile(text, mission, True)
    return PlanFile(dumps_plan(mission), mission, False)


def _set_mavsdk_timeout(sdk: Any, seconds: float) -> None:
    """Mavsdk::set_timeout_s, which mavsdk 4's Python binding does not wrap (its C library
    exports it as mavsdk_set_timeout_s)."""
    import ctypes

    setter = sdk._lib.mavsdk_set_timeout_s
    setter.argtypes = [ctypes.c_void_p, ctypes.c_double]
    setter.restype = None
    setter(sdk._handle, seconds)


def mavsdk_url(url: str) -> str:
    """MAVSDK's 'udpin://host:port' also from mavutil's 'udpin:host:port' spelling."""
    if "://" in url:
        return url
    scheme, _, rest = url.partition(":")
    return f"{scheme}://{rest}"


@dataclass
class Deadline:
    """Wall-clock budget of one phase."""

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
    its arguments. The wait is in short slices so that Ctrl-C (KeyboardInterrupt, raised in
    the main thread between slices) ends it at once.
    """
    done = threading.Event()
    box: list[tuple[Any, ...]] = []

    def callback(*args: Any) -> None:
        box.append(args)
        done.set()

    begin(callback)
    while not done.wait(min(_POLL_S, deadline.left())):
        if deadline.expired():
            return None
    return box[0]


_NOT_RETRIED_REASONS = {
    "TOO_MANY_MISSION_ITEMS": "too many items for its storage",
    "UNSUPPORTED": "an unsupported command or frame",
    "DENIED": "upload denied (another ground station is uploading)",
    "INVALID_ARGUMENT": "an invalid parameter",
    "NO_MISSION_AVAILABLE": "no items",
    "INT_MESSAGES_NOT_SUPPORTED": "it does not speak MISSION_ITEM_INT",
    "CURRENT_INVALID": "no current item",
    "MISSION_TYPE_NOT_CONSISTENT": "mixed mission types",
    "INVALID_SEQUENCE": "items out of sequence",
}


def _key(item: Any) -> tuple[Any, ...]:
    """What a list item is, for comparing an upload with a download (NaN equal to NaN)."""
    fields = ("frame", "command", "autocontinue", "param1", "param2", "param3", "param4")
    values = [getattr(item, f) for f in fields] + [item.x, item.y, item.z]
    return tuple(None if isinstance(v, float) and math.isnan(v) else v for v in values)


def _same(a: list[Any], b: list[Any]) -> bool:
    return [_key(i) for i in a] == [_key(i) for i in b]


@dataclass
class _Kind:
    """One of the three lists MAVSDK transfers, with its calls."""

    name: str
    items: list[Any]
    upload: Callable[[list[Any], Callable[..., None]], None]
    mission_type: int  # MAV_MISSION_TYPE, for downloads


class Session:
    """A ground station session: one MAVSDK instance, one vehicle, a budget per phase."""

    def __init__(self, url: str, timeout_s: float, verbose: bool = False) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe

        log_subscribe(lambda level, message, file, line: not verbose)  # MAVSDK's chatter, off
        self.url = mavsdk_url(url)
        self.timeout_s = timeout_s
        self.deadline = Deadline(timeout_s)
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        _set_mavsdk_timeout(self.sdk, MAVSDK_TIMEOUT_S)
        self.system: Any = None
        self.mission_raw: Any = None
        self.telemetry: Any = None
        self.report: dict[str, Any] = {"connect": url}
        self.sorties: list[dict[str, Any]] = []  # one report per mission uploaded
        self._last_progress = 0.0

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.sdk.destroy()

    @property
    def sortie(self) -> dict[str, Any]:
        """The report of the mission uploaded last."""
        return self.sorties[-1]

    def _phase(self, seconds: float | None = None) -> Deadline:
        self.deadline = Deadline(self.timeout_s if seconds is None else seconds)
        return self.deadline

    # --- steps ------------------------------------------------------------------------------

    def connect(self) -> None:
        """Open the link and wait for an autopilot on it."""
        from mavsdk import ConnectionResult
        from mavsdk.plugins.mission_raw import MissionRaw
        from mavsdk.plugins.telemetry import Telemetry

        began = time.monotonic()
        deadline = self._phase()
        result = self.sdk.add_any_connection(self.url)
        if result != ConnectionResult.SUCCESS:
            raise InputError(f"--connect {self.url}: MAVSDK cannot open it: {result.name}")
        handles: list[Any] = []

        def begin(callback: Callable[..., None]) -> None:
            handles.append(self.sdk.first_autopilot_async(deadline.left(), callback))

        try:
            got = _await(begin, Deadline(deadline.left() + _WAKE_S))
        finally:
            for handle in handles:
                self.sdk.cancel_first_autopilot(handle)
        self.system = got[0] if got else None
        if self.system is None:
            raise LinkError(f"no vehicle found on {self.url} within {deadline.seconds:g} s")
        self.mission_raw = MissionRaw(self.system)
        self.telemetry = Telemetry(self.system)
        self.report["vehicle"] = {
            "system_id": self.system.get_system_id(),
            "autopilot": self.system.autopilot_type().name.lower(),
        }
        self.report["connect_s"] = round(time.monotonic() - began, 3)

    def upload(self, plan: str, source: str = "mission", whole: bool = True) -> dict[str, int]:
        """Import .plan text with MAVSDK (for this vehicle's firmware) and upload all of it, or
        leave the vehicle as it was; LinkError saying what it holds when that fails.

        whole: the plan's fence and rally points replace the vehicle's, an empty list clearing
        them (QGroundControl's .plan); else only non-empty ones are sent (a .waypoints file
        carries the mission alone, and Mission Planner leaves fence and rally as they are).
        """
        from mission.formats.mavsdk_import import import_plan_text

        began = time.monotonic()  # the report's upload_s: this whole call, MAVSDK's import too
        mr = self.mission_raw
        data = import_plan_text(mr, plan, source)
        if not data.mission_items:
            raise InputError(f"{source}: the mission has no items")
        kinds = [
            _Kind("fence", data.geofence_items, mr.upload_geofence_async, FENCE),
            _Kind("rally points", data.rally_items, mr.upload_rally_points_async, RALLY),
            _Kind("mission", data.mission_items, self._upload_mission_async, MISSION),
        ]
        kinds = [k for k in kinds if k.items or whole]
        self.sorties.append(
            {"source": source, "uploaded": {k.name: len(k.items) for k in kinds if k.items}}
        )
        self._phase()
        holds = {k.name: "old" for k in kinds}
        old: dict[str, list[Any]] = {}
        changed: list[_Kind] = []
        try:
            for kind in kinds[:-1]:  # read everything before changing anything
                old[kind.name] = self._download(kind, self.deadline, "read the vehicle's")
            for kind in kinds:
                if kind.name in old and _same(old[kind.name], kind.items):  # nothing to send
                    self.sortie.setdefault("unchanged", []).append(kind.name)
                    continue
                self._put(kind)
                changed.append(kind)
                holds[kind.name] = "new"
        except LinkError as exc:
            self._restore(changed, old, holds)
            self._finish_upload(began, holds)
            raise LinkError(f"not uploaded: {exc}; {holding(holds)}") from None
        except KeyboardInterrupt:
            self._cancel()
            current = next((k for k in kinds if k not in changed), None)
            if current is not None:
                holds[current.name] = "unknown"  # the interrupted transfer may have completed
            self._finish_upload(began, holds)
            raise
        self._finish_upload(began, dict.fromkeys(holds, "new"))
        return self.sortie["uploaded"]

    def _put(self, kind: _Kind) -> None:
        """Make the vehicle hold this list: upload it, or clear the vehicle's when it is empty."""
        if not kind.items:
            self._clear(kind, self.deadline)
            self.sortie.setdefault("cleared", []).append(kind.name)
            return
        try:
            self._transfer(kind)
        except _TransferFailed as exc:
            if not (exc.maybe_taken and self._holds_new(kind)):
                raise
            self.sortie.setdefault("checked_by_download", []).append(kind.name)

    def _finish_upload(self, began: float, holds: dict[str, str]) -> None:
        self.sortie["upload_s"] = round(time.monotonic() - began, 3)
        self.sortie["vehicle_holds"] = holds

    def start(self) -> None:
        """Arm, then start the mission (MAVSDK switches to the mission mode).

        MAVSDK retries a command three times; over a lossy link that can still time out, and
        both commands are safe to repeat, so a timeout is retried while time is left. A start
        whose acks were lost may have been taken: the vehicle can fly the mission (or all of
        it, landing and disarming) before a retry, MAVSDK's own or ours, which may then be
        refused (the kinematic vehicle at `--speedup 200` answered DENIED, landed and disarmed,
        having flown all of it). So a MISSION_ITEM_REACHED heard since the first start command
        (sent only while the vehicle flies its mission, which holds the new one: upload()
        checked it) counts as started whatever the answers were.
        """
        from mavsdk.plugins.action import Action, ActionResult
        from mavsdk.plugins.mission_raw import MissionRawResult

        action = Action(self.system)
        self._phase()
        try:
            self._command(
                "arm the vehicle", action.arm_async, ActionResult.SUCCESS, ActionResult.TIMEOUT
            )
        except LinkError as exc:
            time.sleep(_WAKE_S)  # MAVSDK sends the arm even when its switch to Hold was refused
            if self.telemetry.armed():
                raise LinkError(f"{exc}, yet the vehicle is armed now") from None
            raise
        self._phase()
        with _heard(self.system, "MISSION_ITEM_REACHED") as reached:
            answered = self._command(
                "start the mission",
                self.mission_raw.start_mission_async,
                MissionRawResult.SUCCESS,
                MissionRawResult.TIMEOUT,
                taken=reached.is_set,
            )
        if not answered:
            self.sortie["start_heard_as"] = "MISSION_ITEM_REACHED"
        self.sortie["started"] = True

    def _command(
        self,
        what: str,
        begin: Callable[[Callable[..., None]], None],
        ok: Any,
        timeout: Any,
        taken: Callable[[], bool] = lambda: False,
    ) -> bool:
        """Send until `ok` (True); taken() says the command was obeyed whatever the answer
        (False: an answer may be to one of MAVSDK's own retries, so even the first can follow
        a lost ack)."""
        while True:
            got = _await(begin, self.deadline)
            if got is not None and got[0] == ok:
                return True
            if taken():
                return False
            if got is None or (got[0] == timeout and self.deadline.expired()):
                raise LinkError(f"timed out after {self.deadline.seconds:g} s trying to {what}")
            if got[0] != timeout:
                raise LinkError(f"vehicle refused to {what}: {got[0].name}")

    def follow(self, estimate_s: float) -> Iterator[tuple[int, int]]:
        """Yield (items done, total) every poll until the mission is finished; give up after
        the estimated flight time times FOLLOW_FACTOR plus FOLLOW_MARGIN_S."""
        mr = self.mission_raw
        deadline = self._phase(estimate_s * FOLLOW_FACTOR + FOLLOW_MARGIN_S)
        self.sortie["estimate_s"] = round(estimate_s, 1)
        total = self.sortie["uploaded"]["mission"]
        silent_since: float | None = None
        done = 0
        while True:
            progress = mr.mission_progress()
            if progress.total > 0:
                total = progress.total
                done = max(done, min(progress.current, total))
            if mr.is_mission_finished():
                self.sortie["finished"] = True
                self.sortie["flight_wall_s"] = round(time.monotonic() - deadline.start, 3)
                yield total, total
                return
            yield done, total
            if self.system.is_connected():
                silent_since = None
            else:
                silent_since = silent_since or time.monotonic()
                if time.monotonic() - silent_since > _LOST_S:
                    raise LinkError(f"lost the vehicle at item {done} of {total}")
            if deadline.expired():
                raise LinkError(
                    f"timed out after {deadline.seconds:.0f} s (estimated flight"
                    f" {estimate_s:.0f} s): mission at item {done} of {total}"
                )
            time.sleep(min(_POLL_S, deadline.left()))

    def wait_disarmed(self) -> None:
        """After a mission that ends on the ground: wait until the vehicle reports disarmed."""
        deadline = self._phase(DISARM_S)
        while self.telemetry.armed():
            if deadline.expired():
                raise LinkError(
                    f"the vehicle is still armed {DISARM_S:g} s after its mission ended: "
                    "a sortie must end landed (RTL or LAND) before the next one"
                )
            time.sleep(_POLL_S)
        self.sortie["disarmed"] = True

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

    def _transfer(self, kind: _Kind, deadline: Deadline | None = None) -> None:
        """Upload one list, again after a timeout while time is left; raise on a refusal."""
        from mavsdk.plugins.mission_raw import MissionRawResult

        deadline = deadline or self.deadline
        attempts = 0
        while True:
            attempts += 1
            got = _await(lambda cb: kind.upload(kind.items, cb), deadline)
            if got is None:
                self._cancel()
                break
            result = got[0]
            if result == MissionRawResult.SUCCESS:
                self.sortie.setdefault("attempts", {})[kind.name] = attempts
                return
            if result.name in _NOT_RETRIED_REASONS:
                raise _TransferFailed(
                    f"vehicle refused the {kind.name}: {self._refusal(kind, result.name)}", False
                )
            if deadline.expired():
                break
            time.sleep(min(_RETRY_PAUSE_S, deadline.left()))
        raise _TransferFailed(
            f"timed out after {deadline.seconds:g} s uploading the {kind.name}"
            f" ({len(kind.items)} items, {attempts} attempts)",
            self._may_have_completed(kind),
        )

    def _may_have_completed(self, kind: _Kind) -> bool:
        """Whether the vehicle had asked for the last item (so only the final ack was lost).
        MAVSDK reports (seq + 1) / (count + 1) when the vehicle asks for item seq."""
        if kind.name != "mission":
            return True  # no progress from MAVSDK: assume it may have
        n = len(kind.items)
        return self._last_progress * (n + 1) >= n - 0.5

    def _download(self, kind: _Kind, deadline: Deadline, what: str) -> list[Any]:
        """The list the vehicle holds now (mission.fly.list_download: MAVSDK's own gives up)."""
        from mission.fly.list_download import download_list

        items = download_list(self.system, kind.mission_type, deadline.left)
        if items is None:
            raise _TransferFailed(
                f"could not {what} {kind.name} within {deadline.seconds:g} s", False
            )
        return items

    def _held(self, kind: _Kind) -> list[Any] | None:
        """After a failure: the list the vehicle holds now, None when it cannot be read."""
        try:
            return self._download(kind, Deadline(RESTORE_S), "check the vehicle's")
        except LinkError:
            return None

    def _holds_new(self, kind: _Kind) -> bool:
        """After a failed upload: does the vehicle hold the new list all the same?"""
        held = self._held(kind)
        return held is not None and _same(held, kind.items)

    def _restore(
        self, changed: list[_Kind], old: dict[str, list[Any]], holds: dict[str, str]
    ) -> None:
        """Put back, newest first, the lists this upload changed; `holds` says how it went."""
        for kind in reversed(changed):
            previous = _Kind(kind.name, _as_upload(old[kind.name]), kind.upload, kind.mission_type)
            try:
                if previous.items:
                    self._transfer(previous, Deadline(RESTORE_S))
                else:
                    self._clear(kind, Deadline(RESTORE_S))
                holds[kind.name] = "old"
            except LinkError:  # on a lossy link often only the final ack was lost: look
                holds[kind.name] = self._which_held(kind, previous)

    def _which_held(self, new: _Kind, previous: _Kind) -> str:
        """After a failed restore: 'old' or 'new' as a download of the list shows, else
        'unknown' (the download failed too, or the vehicle holds neither)."""
        held = self._held(new)
        if held is not None and _same(held, previous.items):
            return "old"
        return "new" if held is not None and _same(held, new.items) else "unknown"

    def _clear(self, kind: _Kind, deadline: Deadline) -> None:
        """Empty a list the vehicle had empty before: MISSION_CLEAR_ALL (MAVSDK cannot upload
        an empty list), through the Geofence plugin for the fence, raw for rally points."""
        from mavsdk.plugins.geofence import Geofence, GeofenceResult

        if kind.name == "fence":
            got = _await(Geofence(self.system).clear_geofence_async, deadline)
            if got is None or got[0] != GeofenceResult.SUCCESS:
                raise LinkError(f"could not clear the {kind.name}")
            return
        self._clear_raw(kind, deadline)

    def _clear_raw(self, kind: _Kind, deadline: Deadline) -> None:
        """MISSION_CLEAR_ALL for rally points (mission_type 2), sent until a download is empty."""
        from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage

        direct = MavlinkDirect(self.system)
        sysid = self.system.get_system_id()
        message = MavlinkMessage(
            "MISSION_CLEAR_ALL", 0, 0, sysid, 1,
            f'{{"target_system": {sysid}, "target_component": 1, "mission_type": 2}}',
        )  # fmt: skip
        while not deadline.expired():
            direct.send_message(message)
            if not self._download(kind, deadline, "check the vehicle's"):
                return
        raise LinkError(f"could not clear the {kind.name}")

    def _refusal(self, kind: _Kind, result: str) -> str:
        """Why, in words; for the mission also which item (the last one the vehicle asked for)."""
        reason = f"{_NOT_RETRIED_REASONS[result]} ({result})"
        if kind.name != "mission" or result in ("TOO_MANY_MISSION_ITEMS", "DENIED"):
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


@contextmanager
def _heard(system: Any, name: str) -> Iterator[threading.Event]:
    """An event set once the vehicle sends a message of this name, while the block runs."""
    from mavsdk.plugins.mavlink_direct import MavlinkDirect

    direct = MavlinkDirect(system)
    sysid = system.get_system_id()
    event = threading.Event()

    def receive(message: Any, _user: Any) -> None:
        if message.system_id == sysid:
            event.set()

    handle = direct.subscribe_message(name, receive)
    try:
        yield event
    finally:
        direct.unsubscribe_message(handle)


def _as_upload(items: list[Any]) -> list[Any]:
    """Downloaded items made uploadable again: MAVSDK wants exactly one flagged current."""
    for k, item in enumerate(items):
        item.current = int(k == 0)
    return items


def holding(holds: dict[str, str]) -> str:
    """'the vehicle holds its old mission and old fence', in one phrase."""
    words = {"old": "its old", "new": "the new", "unknown": "an unknown (old or new)"}
    parts = [f"{words[state]} {name}" for name, state in reversed(holds.items())]
    text = ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]
    return f"the vehicle holds {text}"

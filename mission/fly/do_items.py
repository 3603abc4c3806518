"""DO items of a mission as the autopilot runs them: speed changes and the beacon commands.

Why apart from the sequencing: what a DO command does (a broadcast now, a repeating one, a
distance trigger, new speed limits) is independent of which NAV item the vehicle flies; the
vehicle hands each DO item here when the NAV item before it completes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mission import commands as cmd
from mission.firmware import Firmware
from mission.fly.dynamics import Body
from mission.fly.trigger import DistanceTrigger
from mission.model import MissionItem

# Params (1-based) a DO item cannot run without: NaN or infinite there, it is skipped with a warning.
_REQUIRED_PARAMS = {
    cmd.DO_SET_RELAY: (1, 2),
    cmd.DO_SET_SERVO: (1, 2),
    cmd.DO_REPEAT_RELAY: (1, 2, 3),
    cmd.DO_REPEAT_SERVO: (1, 2, 3, 4),
    cmd.DO_SEND_SCRIPT_MESSAGE: (1,),
}


def param(value: float, default: float) -> float:
    """A float param; NaN (QGroundControl's null) means MAVLink's "use the current / default value"."""
    return default if math.isnan(value) else float(value)


def whole(value: float) -> int | None:
    """An integer param (index, count, PWM); None when it is no finite number to act on."""
    return int(value) if math.isfinite(value) else None


@dataclass
class _Timer:
    """A beacon that repeats: IMAGE_START_CAPTURE, DO_REPEAT_RELAY, DO_REPEAT_SERVO."""

    next_time: float
    period: float
    remaining: float  # inf: until stopped
    seq: int
    command: int
    detail: dict[str, Any]


# emit(kind, seq, at, t, **detail): an event at a position (None: here) and time (None: now).
Emit = Callable[..., None]


class DoItems:
    """The payload side of the vehicle: runs DO items and fires the beacon (as 'beacon' events)."""

    def __init__(
        self, firmware: Firmware, body: Body, emit: Emit, warn: Callable[[str], None]
    ) -> None:
        self.firmware = firmware
        self.body = body
        self._emit = emit
        self._warn = warn
        self.reset()

    def reset(self) -> None:
        """A new mission: no trigger, no repeating beacon, the broadcast count from 1 again."""
        self.trigger = DistanceTrigger()
        self._timers: list[_Timer] = []
        self._broadcasts = 0

    def run(self, seq: int, item: MissionItem, now: float) -> None:
        """Execute one DO item at simulated time `now`."""
        c, p = item.command, item.params
        if c in self.firmware.refused:
            self._warn(f"item {seq}: {self.firmware.label} does not support command {c}; skipped")
            return
        if c in _REQUIRED_PARAMS and not self._has_params(seq, item):
            return
        if c == cmd.DO_CHANGE_SPEED:
            self.body.change_speed(whole(p[0]), param(p[1], -1.0))  # NaN, <= 0: no change
        elif c == cmd.DO_SET_CAM_TRIGG_DIST:
            self.trigger.set(
                max(param(p[0], self.trigger.distance), 0.0), seq, self.body.estimate()
            )
            if p[2] == 1.0:
                self.beacon(seq, c, "camera", trigger="once")
        elif c == cmd.DO_DIGICAM_CONTROL:
            if p[4] == 1.0:
                self.beacon(seq, c, "camera", trigger="shot")
        elif c == cmd.IMAGE_START_CAPTURE:
            count = whole(p[2]) or 0
            interval = param(p[1], 0.0)
            self.beacon(seq, c, "camera", trigger="capture")
            if count != 1 and interval > 0.0:
                remaining = math.inf if count <= 0 else count - 1
                self._timers.append(
                    _Timer(
                        now + interval,
                        interval,
                        remaining,
                        seq,
                        c,
                        {"kind": "camera", "trigger": "interval"},
                    )
                )
        elif c == cmd.IMAGE_STOP_CAPTURE:
            self._timers = [t for t in self._timers if t.command != cmd.IMAGE_START_CAPTURE]
        elif c == cmd.DO_SET_RELAY:
            self.beacon(seq, c, "relay", relay=int(p[0]), state=int(p[1]))
        elif c == cmd.DO_SET_SERVO:
            self.beacon(seq, c, "servo", servo=int(p[0]), pwm=int(p[1]))
        elif c in (cmd.DO_REPEAT_RELAY, cmd.DO_REPEAT_SERVO):
            if c == cmd.DO_REPEAT_RELAY:
                count, period = int(p[1]), max(float(p[2]), 0.0)
                detail = {"kind": "relay", "relay": int(p[0]), "state": 1, "period": period}
            else:
                count, period = int(p[2]), max(float(p[3]), 0.0)
                detail = {"kind": "servo", "servo": int(p[0]), "pwm": int(p[1]), "period": period}
            if count > 0:
                self.beacon(seq, c, **detail)
                if count > 1:
                    self._timers.append(_Timer(now + period, period, count - 1, seq, c, detail))
        elif c == cmd.DO_SEND_SCRIPT_MESSAGE:
            self.beacon(
                seq, c, "script", id=int(p[0]), p2=float(p[1]), p3=float(p[2]), p4=float(p[3])
            )
        else:
            self._warn(f"item {seq}: command {c} not modelled; skipped")

    def _has_params(self, seq: int, item: MissionItem) -> bool:
        """Whether the params a DO item cannot run without are finite numbers (else: a warning)."""
        bad = [k for k in _REQUIRED_PARAMS[item.command] if not math.isfinite(item.params[k - 1])]
        if bad:
            which = ", ".join(f"p{k}" for k in bad)
            self._warn(
                f"item {seq}: {cmd.command_name(item.command)} without a value for {which}; skipped"
            )
        return not bad

    def beacon(
        self,
        seq: int,
        command: int,
        kind: str,
        at: Sequence[float] | None = None,
        t: float | None = None,
        **detail: Any,
    ) -> None:
        """One broadcast: a 'beacon' event numbered from 1 in the mission."""
        self._broadcasts += 1
        self._emit(
            "beacon",
            seq,
            at,
            t,
            command=command,
            name=cmd.command_name(command),
            kind=kind,
            index=self._broadcasts,
            **detail,
        )

    def tick(self, before: list[float], now: float, h: float) -> None:
        """After a tick of h seconds ending at `now`: distance-triggered and timed broadcasts."""
        if self.trigger.distance > 0.0:
            for x, y, z, f in self.trigger.crossings(before, self.body.estimate()):
                self.beacon(
                    self.trigger.seq,
                    cmd.DO_SET_CAM_TRIGG_DIST,
                    "camera",
                    at=(x, y, z),
                    t=now - (1.0 - f) * h,
                    trigger="distance",
                )
        if self._timers:
            self._run_timers(now)

    def _run_timers(self, now: float) -> None:
        keep = []
        for timer in self._timers:
            while timer.remaining > 0 and timer.next_time <= now + 1e-9:
                self.beacon(timer.seq, timer.command, t=timer.next_time, **timer.detail)
                timer.remaining -= 1
                timer.next_time += timer.period
            if timer.remaining > 0:
                keep.append(timer)
        self._timers = keep

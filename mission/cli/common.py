"""What every command shares: JSON reports, progress on stderr, argument types, flag names."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from geo.errors import InputError
from mission.atomic import atomic_write
from mission.report import to_jsonable

T = TypeVar("T")

# Library errors name MissionOptions fields; the CLI shows the flag that sets each one.
# (firmware has no entry: its flag's choices refuse a bad one before the library sees it.)
PARAMETER_FLAGS = {
    "flight.altitude": "--altitude",
    "flight.speed": "--speed",
    "flight.simplify_tolerance": "--simplify-tolerance",
    "flight.end": "--end",
    "beacon.mode": "--beacon",
    "beacon.every": "--beacon-every",
    "beacon.hold": "--beacon-hold",
    "beacon.command": "--beacon-command",
    "beacon.relay": "--relay",
    "beacon.servo": "--servo",
    "beacon.pwm": "--pwm",
    "beacon.script_id": "--script-id",
    "limits.max_items": "--max-items",
    "limits.endurance_min": "--endurance",
    "limits.acceleration": "--acceleration",
    "size.max_cells": "--max-cells",
    "size.max_points": "--max-points",
    "max_sorties": "--max-sorties",
    "allow_high": "--allow-high",
    "localization.range_m": "--range",
    "target_share": "--target-share",
    "placement": "--placement",
    "choose another base": "choose another -o",
}
_PARAMETER = re.compile(r"(?<![\w.-])(" + "|".join(map(re.escape, PARAMETER_FLAGS)) + r")(?![\w.])")


def with_flags(error: InputError) -> InputError:
    """The library's error as the CLI says it: each parameter named by its flag."""
    return InputError(_PARAMETER.sub(lambda m: PARAMETER_FLAGS[m.group(1)], str(error)))


def dumps(report: Any) -> str:
    """JSON text of a report; refuses NaN and infinity, which JSON cannot carry."""
    return json.dumps(to_jsonable(report), indent=1, allow_nan=False)


def emit_report(report: Any, as_json: bool, report_file: str | None = None) -> None:
    """Print the machine-readable report on stdout (--json) and/or into a file (--report); a
    report nobody asked for is not serialized (it is a good part of a big plan's time)."""
    if not (as_json or report_file):
        return
    text = dumps(report)
    if report_file:
        atomic_write(report_file, text + "\n")
    if as_json:
        sys.stdout.write(text + "\n")


def terminal_size() -> tuple[int, int]:
    """Columns and lines for a progress bar: stderr's terminal, 80 x 24 where it says 0 x 0.

    A pseudo-terminal nobody sized (`script`, `ssh -t` from a script, CI runners) reports 0 x 0,
    and tqdm then draws nothing at all.
    """
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (OSError, ValueError):
        size = os.terminal_size((0, 0))
    return (size.columns or 80) - 1, (size.lines or 24) - 1  # tqdm's own margin: the last column


def progress_bar(desc: str, total: int | None = None, items: Iterable[T] | None = None) -> Any:
    """A tqdm bar on stderr (over `items`, or updated by hand), drawn only on a terminal."""
    from tqdm import tqdm

    columns, lines = terminal_size()
    return tqdm(
        items, desc=desc, total=total, file=sys.stderr, disable=None, leave=False,
        ncols=columns, nrows=lines,
    )  # fmt: skip


def progress(items: Iterable[T], desc: str, total: int | None = None) -> Iterator[T]:
    """Iterate with a progress bar on stderr when stderr is a terminal."""
    yield from progress_bar(desc, total, items)


def add_obstacles_argument(parser: argparse.ArgumentParser) -> None:
    """--obstacles FILE (repeatable), as plan, compare, localize and replay read it."""
    parser.add_argument(
        "--obstacles",
        action="append",
        default=[],
        metavar="FILE",
        help="GeoJSON whose polygons are all obstacles (repeatable), e.g. OSM buildings",
    )


def add_conditions_arguments(parser: argparse.ArgumentParser) -> None:
    """--wind and --gps-noise, the conditions simulate and sim-vehicle fly the vehicle in."""
    parser.add_argument(
        "--wind",
        type=wind_vector,
        default=(0.0, 0.0),
        metavar="E,N",
        help="constant wind in m/s blowing towards east, north (default 0,0)",
    )
    parser.add_argument(
        "--gps-noise",
        type=non_negative,
        default=0.0,
        metavar="M",
        help="GPS position error, metres rms (default 0)",
    )


def finite(text: str) -> float:
    """argparse type: a finite number (NaN and infinity would reach the mission file)."""
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


def non_negative(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = finite(text)
    if value < 0:
        raise ValueError(text)
    return value


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite(text)
    if value <= 0:
        raise ValueError(text)
    return value


def airframe_speed(text: str) -> float:
    """argparse type: a speed > 0 the default copter can fly (mission.plan.MAX_SPEED_M_S)."""
    from mission.plan import MAX_SPEED_M_S

    value = positive(text)
    if value > MAX_SPEED_M_S:
        raise argparse.ArgumentTypeError(f"{text}: above the {MAX_SPEED_M_S:g} m/s of the copter")
    return value


def finite_list(count: tuple[int, ...]) -> Callable[[str], tuple[float, ...]]:
    """argparse type: comma-separated finite numbers, as many as one of `count`."""

    def numbers(text: str) -> tuple[float, ...]:
        values = tuple(finite(v) for v in text.split(","))
        if len(values) not in count:
            raise ValueError(text)
        return values

    return numbers


def non_negative_int(text: str) -> int:
    """argparse type: a whole number >= 0."""
    value = int(text)
    if value < 0:
        raise ValueError(text)
    return value


def wind_vector(text: str) -> tuple[float, float]:
    """argparse type: 'E,N' wind in m/s towards east and north (e.g. 3,-1), each below 100."""
    east, north = finite_list((2,))(text)
    if not all(abs(v) < 100 for v in (east, north)):
        raise ValueError(text)
    return east, north

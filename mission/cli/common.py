"""What every command shares: JSON reports, progress on stderr, argument types."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterable, Iterator
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from mission.atomic import atomic_write

T = TypeVar("T")


def to_jsonable(value: Any) -> Any:
    """numpy scalars and arrays, dataclasses, tuples and paths as plain JSON values."""
    if is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(asdict(value))
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(report: Any) -> str:
    """JSON text of a report; refuses NaN and infinity, which JSON cannot carry."""
    return json.dumps(to_jsonable(report), indent=1, allow_nan=False)


def emit_report(report: Any, as_json: bool, report_file: str | None = None) -> None:
    """Print the machine-readable report on stdout (--json) and/or into a file (--report)."""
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


def non_negative(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = float(text)
    if not 0 <= value < float("inf"):
        raise ValueError(text)
    return value


def positive(text: str) -> float:
    """argparse type: a number > 0."""
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise ValueError(text)
    return value

"""Independent batches of heavy work spread over the machine's cores.

A 10^6-cell plan fences 94 batches of 64 sorties, each batch its own: two cores fence the 4 km
bench scene's 15 batches in 1.5 s instead of 2.6 s. The workers are forked from this process, so they start at once with everything it
holds (the shared arguments are not pickled, and the caller's main module is not imported again,
which spawned or forkserver workers do: a script without a main guard would plan again in each);
each batch and its result travel by pickle. A fork copies one thread only, so a process that runs
other threads (whose locks the copy would hold forever), or a platform that does not fork
cleanly, runs the batches here.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

# Below this many batches per worker, starting the workers and sending batches and results costs
# about what it saves. The 4 km bench scene's 949 sorties fence as 15 batches: 2.6 s here, 1.5 s
# on two workers (/work/prof/fence_ab.py).
MIN_BATCHES = 4


def cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def can_fork() -> bool:
    """Whether forking this process is safe: Linux, and no thread but this one."""
    return sys.platform == "linux" and threading.active_count() == 1


def batches(items: Sequence[T], size: int) -> list[Sequence[T]]:
    """`items` in consecutive batches of `size` (the last one shorter)."""
    return [items[k : k + size] for k in range(0, len(items), size)]


def map_batches(
    fn: Callable[..., R],
    batches: Sequence[T],
    shared: tuple[Any, ...] = (),
    prepare: Callable[..., tuple[Any, ...]] | None = None,
) -> list[R]:
    """[fn(*shared, batch) for batch in batches], in that order, `shared` first made
    prepare(*shared) once in each process that runs batches (what does not pickle, such as
    prepared geometries, is made there). In worker processes when there are MIN_BATCHES or more
    for each of at least two, else here. Batches and results must pickle."""
    workers = min(cores(), len(batches) // MIN_BATCHES)
    if workers < 2 or not can_fork():
        shared = prepare(*shared) if prepare else shared
        return [fn(*shared, batch) for batch in batches]
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(
        workers, mp_context=context, initializer=_receive, initargs=(fn, shared, prepare)
    ) as pool:
        return list(pool.map(_run, batches))


_WORK: tuple[Callable[..., Any], tuple[Any, ...]] | None = None  # a worker's fn and shared


def _receive(
    fn: Callable[..., Any], shared: tuple[Any, ...], prepare: Callable[..., Any] | None
) -> None:
    global _WORK
    _WORK = (fn, prepare(*shared) if prepare else shared)


def _run(batch: Any) -> Any:
    assert _WORK is not None
    fn, shared = _WORK
    return fn(*shared, batch)

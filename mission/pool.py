"""Independent batches of heavy work spread over the machine's cores.

A 10^6-cell plan fences 94 batches of 64 sorties, each batch its own: on two cores they take half
the time. The workers are forkserver processes (forked from a clean server, not from this
process: no copy of its threads or locks; spawned where there is no forkserver), so the function
and its shared arguments travel by pickle, once per worker, and each result comes back so.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

# Below this many batches per worker the workers' start (an interpreter and the imports, about
# half a second each) costs more than it saves.
MIN_BATCHES = 8


def cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def map_batches(
    fn: Callable[..., R],
    batches: Sequence[T],
    shared: tuple[Any, ...] = (),
    prepare: Callable[..., tuple[Any, ...]] | None = None,
) -> list[R]:
    """[fn(*shared, batch) for batch in batches], in that order, `shared` first made
    prepare(*shared) once in each process that runs batches (what does not pickle, such as
    prepared geometries, is made there). In worker processes when there are MIN_BATCHES or more
    for each of at least two, else here. `fn` and `prepare` must be module-level functions (the
    workers import them)."""
    workers = min(cores(), len(batches) // MIN_BATCHES)
    if workers < 2:
        shared = prepare(*shared) if prepare else shared
        return [fn(*shared, batch) for batch in batches]
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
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

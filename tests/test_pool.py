"""mission.pool: batches in worker processes give what they give here, in order."""

from __future__ import annotations

import os

import mission.pool as pool


def pid_and_square(base: int, made: tuple[int, int], batch: int) -> tuple[int, int, int]:
    """The process, its prepared value and the batch's result."""
    return os.getpid(), made[0], base + batch * batch


def prepare(base: int) -> tuple[int, tuple[int, int]]:
    """Made once per process that runs batches: its pid goes with the result."""
    return base, (os.getpid(), base)


def test_few_batches_run_here_with_shared_prepared_once() -> None:
    out = pool.map_batches(pid_and_square, list(range(5)), (10,), prepare)
    assert [r[2] for r in out] == [10 + k * k for k in range(5)]
    assert {r[0] for r in out} == {r[1] for r in out} == {os.getpid()}


def test_many_batches_run_in_workers_in_order(monkeypatch) -> None:
    monkeypatch.setattr(pool, "cores", lambda: 2)
    monkeypatch.setattr(pool, "can_fork", lambda: True)  # pytest-xdist runs threads
    batches = list(range(2 * pool.MIN_BATCHES))
    out = pool.map_batches(pid_and_square, batches, (10,), prepare)
    assert [r[2] for r in out] == [10 + k * k for k in batches]
    workers = {r[0] for r in out}
    assert os.getpid() not in workers and 1 <= len(workers) <= 2
    assert all(r[0] == r[1] for r in out)  # each worker's shared value made in that worker

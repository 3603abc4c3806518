"""A plan's sortie files are replaced as a set: after any failure the directory holds exactly
the old set (issue 10: a full disk left out_1/out_2 new and out_3..5 old)."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

import mission.atomic
from geo.errors import InputError
from mission.cli import main
from tests.paths import EXAMPLE


def _snapshot(directory: Path) -> dict[str, bytes]:
    """Every entry of the directory, hidden ones included, with its bytes."""
    return {p.name: p.read_bytes() if p.is_file() else b"<dir>" for p in directory.iterdir()}


def _fail_on_write(monkeypatch: pytest.MonkeyPatch, nth: int) -> None:
    """The nth file written by the output layer fails as on a full disk."""
    real = mission.atomic._write
    calls = {"n": 0}

    def write(path: Path, data: str | bytes) -> None:
        calls["n"] += 1
        if calls["n"] == nth:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data)

    monkeypatch.setattr(mission.atomic, "_write", write)


def _plan(out: Path, *options: str) -> int:
    """The paper scene split into a set of several sorties by a small store (a later
    --max-items wins): plan's transects mission would fit one 650-item store."""
    argv = [str(EXAMPLE), "--cell-size", "25", "-o", str(out / "paper.plan"), "--max-items", "100"]
    return main([*argv, *options])


def test_a_full_disk_mid_set_leaves_exactly_the_old_set(tmp_path, monkeypatch, capsys) -> None:
    assert _plan(tmp_path) == 0
    old = _snapshot(tmp_path)
    assert len(old) >= 3 and all(name.startswith("paper_") for name in old)
    capsys.readouterr()
    _fail_on_write(monkeypatch, 3)
    assert _plan(tmp_path, "--altitude", "40") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0], err
    assert _snapshot(tmp_path) == old


def test_a_failure_with_no_earlier_outputs_leaves_nothing(tmp_path, monkeypatch, capsys) -> None:
    _fail_on_write(monkeypatch, 2)
    assert _plan(tmp_path) == 2
    assert _snapshot(tmp_path) == {}


def test_a_shorter_split_replaces_the_whole_longer_one(tmp_path, capsys) -> None:
    assert _plan(tmp_path) == 0
    old = _snapshot(tmp_path)
    assert _plan(tmp_path, "--max-items", "250") == 0
    new = _snapshot(tmp_path)
    assert len(new) > 1 and len(new) < len(old)
    assert sorted(new) == sorted(f"paper_{k}.plan" for k in range(1, len(new) + 1))


def test_a_failed_rename_puts_the_old_set_back(tmp_path, monkeypatch, capsys) -> None:
    assert _plan(tmp_path) == 0
    old = _snapshot(tmp_path)
    real = mission.atomic.os.replace
    calls = {"n": 0}

    def flaky_replace(src, dst) -> None:
        # the first renames move the old files aside; fail while the new ones go in
        calls["n"] += 1
        if calls["n"] == len(old) + 2:
            raise OSError(errno.EIO, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(mission.atomic.os, "replace", flaky_replace)
    assert _plan(tmp_path, "--altitude", "40") == 2
    monkeypatch.setattr(mission.atomic.os, "replace", real)
    assert _snapshot(tmp_path) == old


def test_every_new_file_is_synced_before_any_rename(tmp_path, monkeypatch) -> None:
    """The fsyncs run from threads, but all of them end before the set is swapped in."""
    events: list[str] = []
    real_fsync, real_replace = mission.atomic.os.fsync, mission.atomic.os.replace

    def fsync(fd: int) -> None:
        real_fsync(fd)
        events.append("sync")

    def replace(src, dst) -> None:
        events.append("rename")
        real_replace(src, dst)

    monkeypatch.setattr(mission.atomic.os, "fsync", fsync)
    monkeypatch.setattr(mission.atomic.os, "replace", replace)
    files = [(tmp_path / f"out_{k}.plan", f"sortie {k}\n") for k in range(20)]
    mission.atomic.replace_set(files)
    assert events == ["sync"] * 20 + ["rename"] * 20
    assert [p.read_text() for p, _ in files] == [t for _, t in files]


def test_a_failed_sync_leaves_nothing(tmp_path, monkeypatch) -> None:
    def fsync(fd: int) -> None:
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(mission.atomic.os, "fsync", fsync)
    files = [(tmp_path / f"out_{k}.plan", "x") for k in range(3)]
    with pytest.raises(InputError, match="out_0.plan: cannot write: Input/output error"):
        mission.atomic.replace_set(files)
    assert _snapshot(tmp_path) == {}


def test_texts_are_made_one_at_a_time_and_a_failing_one_leaves_the_old_set(tmp_path) -> None:
    """A file's data may be a callable: each is made just before its file is written (a set of
    big sorties is never all in memory); one that raises leaves the old files as they were."""
    made: list[int] = []
    on_disk: list[int] = []

    def text(k: int):
        def make() -> str:
            on_disk.append(sum(1 for p in tmp_path.rglob("*") if p.is_file()))
            made.append(k)
            return f"sortie {k}\n"

        return make

    paths = [tmp_path / f"out_{k}.plan" for k in range(4)]
    mission.atomic.replace_set([(p, text(k)) for k, p in enumerate(paths)])
    assert made == [0, 1, 2, 3] and on_disk == [0, 1, 2, 3]  # made as the one before is on disk
    assert [p.read_text() for p in paths] == [f"sortie {k}\n" for k in range(4)]

    def broken() -> str:
        raise InputError("out_2.plan: a value is infinite; cannot write a .plan")

    new = [(p, f"new {k}\n") for k, p in enumerate(paths)]
    new[2] = (paths[2], broken)
    with pytest.raises(InputError, match="infinite"):
        mission.atomic.replace_set(new)
    assert _snapshot(tmp_path) == {p.name: f"sortie {k}\n".encode() for k, p in enumerate(paths)}


def _numbered(k: int) -> str:
    return f"sortie {k}\n"


def _infinite(k: int) -> str:
    raise InputError(f"out_{k}.plan: a value is infinite; cannot write a .plan")


def test_a_set_written_by_worker_processes_is_the_set_written_here(tmp_path, monkeypatch):
    """Many files go to workers (mission.pool), each text made there; a text that fails in a
    worker leaves the old set, as here."""
    import functools

    import mission.pool

    monkeypatch.setattr(mission.atomic, "_WRITE_BATCH", 1)
    monkeypatch.setattr(mission.pool, "MIN_BATCHES", 4)
    monkeypatch.setattr(mission.pool, "cores", lambda: 2)
    monkeypatch.setattr(mission.pool, "can_fork", lambda: True)  # pytest-xdist runs threads
    paths = [tmp_path / f"out_{k}.plan" for k in range(8)]
    mission.atomic.replace_set([(p, functools.partial(_numbered, k)) for k, p in enumerate(paths)])
    assert [p.read_text() for p in paths] == [f"sortie {k}\n" for k in range(8)]
    new = [(p, f"new {k}\n") for k, p in enumerate(paths)]
    new[5] = (paths[5], functools.partial(_infinite, 5))
    with pytest.raises(InputError, match="out_5.plan: a value is infinite"):
        mission.atomic.replace_set(new)
    assert _snapshot(tmp_path) == {p.name: f"sortie {k}\n".encode() for k, p in enumerate(paths)}

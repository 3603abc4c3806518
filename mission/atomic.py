"""Output files that appear whole or not at all: a failed run never leaves a partial file, and a
set of files (the sorties of one plan) is replaced as a set: all new or all old."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from geo.errors import InputError
from mission.pool import batches, map_batches

# Threads that fsync a set's files: concurrent syncs share the file system's journal commits,
# where one sync after another waits for a commit each (a thousand sorties, a thousand commits).
SYNC_THREADS = 8

# A file's contents, or what makes them when the file is written: a set of big files (the
# sorties of a 10^6-cell plan: 400 MB of text) is then never in memory all at once.
Data = str | bytes | Callable[[], str | bytes]


def _directory(path: Path) -> Path:
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"{path}: cannot write: directory {directory} does not exist")
    return directory


def _cannot(path: Path, exc: OSError) -> InputError:
    return InputError(f"{path}: cannot write: {exc.strerror or exc}")


def _write(path: Path, data: Data) -> None:
    """The file's bytes, not yet synced (_sync_all syncs the set)."""
    if callable(data):
        data = data()
    with open(path, "wb") as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)
    os.chmod(path, 0o644)


# Files written by one task: a plan of thousands of sorties makes and writes its texts on every
# core (mission.pool; each text is made from its mission where it is written).
_WRITE_BATCH = 64


def _write_batch(directory: str, files: list[tuple[int, Data]]) -> tuple[int, OSError] | None:
    """Write each (k, data) as directory/k; the first that fails and its error, or None. The
    data must pickle when the batches go to workers (strings, partials of module functions)."""
    for k, data in files:
        try:
            _write(Path(directory) / str(k), data)
        except OSError as exc:
            return k, exc
    return None


def _sync(path: Path) -> OSError | None:
    """fsync one written file: its data on disk, or the error."""
    try:
        fd = os.open(path, os.O_WRONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        return exc
    return None


def _sync_all(written: Sequence[Path], shown: Sequence[Path]) -> None:
    """fsync every written file from SYNC_THREADS threads, all done before this returns; the
    first failure named by its visible path (`shown`)."""
    with ThreadPoolExecutor(max_workers=max(1, min(SYNC_THREADS, len(written)))) as pool:
        errors = list(pool.map(_sync, written))
    for path, exc in zip(shown, errors):
        if exc is not None:
            raise _cannot(path, exc)


def atomic_write(path: str | Path, data: str | bytes) -> None:
    """Write a file through a temporary sibling and a rename: never a partial output file."""
    replace_set([(Path(path), data)])


def replace_set(files: Sequence[tuple[Path, Data]], remove: Sequence[Path] = ()) -> None:
    """Put every file of `files` in place and delete `remove`, as one change: all or nothing.

    Each file's data is made (if callable) just before it is written. The new files are
    written whole into a hidden directory beside the first one (the same
    file system, so a full disk or an error fails there, before anything visible changes);
    the files they replace and those in `remove` are moved aside, the new ones renamed in, and
    only then the old ones deleted. On any failure the old set is put back. Everything must lie
    in one directory (the sorties of one plan do).
    """
    if not files and not remove:
        return
    first = Path(files[0][0] if files else remove[0])
    directory = _directory(first)
    paths = [Path(p) for p, _ in files]
    if len({d.resolve() for d in {p.parent for p in [*paths, *map(Path, remove)]}}) > 1:
        raise ValueError("replace_set: every file must lie in one directory")
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{first.name}.", suffix=".tmp", dir=directory))
    except OSError as exc:
        raise _cannot(first, exc) from None
    new, old = work / "new", work / "old"
    moved: list[Path] = []  # visible paths whose old file now sits in `old`
    placed: list[Path] = []  # visible paths that now hold a new file
    try:
        new.mkdir()
        old.mkdir()
        numbered = [(k, data) for k, (_, data) in enumerate(files)]
        for failed in map_batches(_write_batch, batches(numbered, _WRITE_BATCH), (str(new),)):
            if failed is not None:
                raise _cannot(paths[failed[0]], failed[1]) from None
        _sync_all([new / str(k) for k in range(len(files))], paths)
        for path in dict.fromkeys([*paths, *map(Path, remove)]):
            if path.exists():
                os.replace(path, old / str(len(moved)))
                moved.append(path)
        for k, path in enumerate(paths):
            os.replace(new / str(k), path)
            placed.append(path)
    except BaseException as exc:
        for path in placed:
            path.unlink(missing_ok=True)
        for k, path in enumerate(moved):
            os.replace(old / str(k), path)
        shutil.rmtree(work, ignore_errors=True)
        if isinstance(exc, OSError):
            raise _cannot(first, exc) from None
        raise
    shutil.rmtree(work, ignore_errors=True)


def check_writable(path: str | Path) -> None:
    """Fail early, before long work, if an output file could not be written."""
    path = Path(path)
    directory = _directory(path)
    if not os.access(directory, os.W_OK):
        raise InputError(f"{path}: cannot write: directory {directory} is not writable")
    if path.is_dir():
        raise InputError(f"{path}: cannot write: it is a directory")

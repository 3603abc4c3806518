"""Output files that appear whole or not at all: a failed run never leaves a partial file."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from geo.errors import InputError


def atomic_write(path: str | Path, data: str | bytes) -> None:
    """Write a file through a temporary sibling and a rename: never a partial output file."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"{path}: cannot write: directory {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise InputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        os.unlink(tmp)
        raise InputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        os.unlink(tmp)
        raise


def check_writable(path: str | Path) -> None:
    """Fail early, before long work, if an output file could not be written."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"{path}: cannot write: directory {directory} does not exist")
    if not os.access(directory, os.W_OK):
        raise InputError(f"{path}: cannot write: directory {directory} is not writable")
    if path.is_dir():
        raise InputError(f"{path}: cannot write: it is a directory")

"""The one exception type for bad user input, so the CLI can print one line and exit 2."""

from pathlib import Path


class InputError(ValueError):
    """Bad input: the message is one line naming the file, the feature and what is wrong."""


def read_text(path: Path, kind: str, encoding: str = "utf-8") -> str:
    """A user's text file, or an InputError saying why it cannot be read as `kind`."""
    try:
        return path.read_text(encoding=encoding)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not {kind}: not UTF-8 text") from None

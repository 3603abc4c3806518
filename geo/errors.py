"""The one exception type for bad user input, so the CLI can print one line and exit 2."""

import json
from pathlib import Path
from typing import Any


class InputError(ValueError):
    """Bad input: the message is one line naming the file, the feature and what is wrong.

    Line breaks and other unprintable characters a file's own text brings in (a feature's name,
    a geometry type) are shown escaped, so the message stays one line whatever the input."""

    def __init__(self, message: object) -> None:
        text = str(message)
        if not text.isprintable():
            text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
        super().__init__(text)


def read_text(path: Path, kind: str, encoding: str = "utf-8") -> str:
    """A user's text file, or an InputError saying why it cannot be read as `kind`."""
    try:
        return path.read_text(encoding=encoding)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not {kind}: not UTF-8 text") from None


def parse_json(text: str, source: str, kind: str) -> Any:
    """JSON text as Python values, or an InputError: the decoder's own errors, nesting deeper
    than Python's recursion limit, and integers longer than int's 4,300-digit limit."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not {kind}: {exc.msg} at line {exc.lineno}") from None
    except RecursionError:
        raise InputError(f"{source}: not {kind}: nested too deeply") from None
    except ValueError as exc:  # "Exceeds the limit (4300 digits) for integer string conversion"
        raise InputError(f"{source}: not {kind}: {str(exc).split(';')[0]}") from None

"""The names of a split plan's sortie files, in one place for the writer and every reader.

`mission-gen plan` writes one sortie as OUT.ext and several as OUT_1.ext .. OUT_N.ext; `upload`
and `simulate` take OUT (the base name) and find the set again, in numeric order (OUT_10 after
OUT_9, which a plain sort would put after OUT_1).
"""

from __future__ import annotations

import glob
import re
from pathlib import Path

from geo.errors import InputError

# the formats a sortie set is looked for in, by preference (a .plan carries fence and rally)
READ_EXTENSIONS = (".plan", ".waypoints")


def sortie_paths(base: Path, ext: str, count: int) -> list[Path]:
    """The files a set of `count` sorties is written to: OUT.ext, or OUT_1.ext .. OUT_N.ext."""
    if count == 1:
        return [base.with_name(base.name + ext)]
    return [base.with_name(f"{base.name}_{k}{ext}") for k in range(1, count + 1)]


def numbered_files(base: Path, ext: str) -> list[tuple[int, Path]]:
    """(k, OUT_k.ext) for the files present beside OUT, in numeric order of k."""
    pattern = re.compile(re.escape(base.name) + r"_(\d+)" + re.escape(ext) + "$")
    found = []
    for path in base.parent.glob(f"{glob.escape(base.name)}_*{ext}"):
        match = pattern.match(path.name)
        if match and path.is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


def find_sortie_files(name: str) -> list[Path]:
    """The mission files `name` stands for: the file itself, or the sortie set of a base name.

    InputError (naming `name`) when there is none, when a set has a gap (OUT_1, OUT_3: a
    sortie would be skipped) or when both OUT.ext and OUT_k.ext exist (two runs' outputs).
    """
    path = Path(name)
    if path.is_file():
        return [path]
    for ext in READ_EXTENSIONS:
        single = path.with_name(path.name + ext)
        numbered = numbered_files(path, ext)
        if single.is_file() and numbered:
            raise InputError(
                f"{name}: both {single.name} and {numbered[0][1].name} exist; name one file"
            )
        if numbered:
            ks = [k for k, _path in numbered]
            if ks != list(range(1, len(ks) + 1)):
                missing = sorted(set(range(1, max(ks) + 1)) - set(ks))
                raise InputError(
                    f"{name}: sortie {missing[0]} of {max(ks)} is missing "
                    f"({path.name}_{missing[0]}{ext})"
                )
            return [p for _k, p in numbered]
        if single.is_file():
            return [single]
    tried = ", ".join(f"{path.name}{e} or {path.name}_1{e}" for e in READ_EXTENSIONS)
    raise InputError(f"{name}: no such mission file, nor a sortie set ({tried})")


def mission_files(names: list[str]) -> list[Path]:
    """Every file the command-line names stand for, in the order given."""
    return [p for name in names for p in find_sortie_files(name)]

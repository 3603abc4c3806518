"""Where a plan's files go: names per format and sortie, stale sorties of earlier runs, and
writing them all or none.

BASE.plan for one sortie, BASE_1.plan .. BASE_n.plan for several; the GeoJSON holds every sortie
in one BASE.mission.geojson (a double extension, so it can never be the input AREA.geojson).
`waypoints` also writes the fence and rally files Mission Planner keeps beside a .waypoints
(mission.formats.fence_files), one per plan since every sortie has the same fence.
"""

from __future__ import annotations

import glob
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from geo.errors import InputError
from mission.atomic import Data, check_writable, replace_set

FORMATS = {"plan": ".plan", "waypoints": ".waypoints", "geojson": ".mission.geojson"}
# The other kinds of file a format writes, with their extensions; and the kinds of one file a plan.
COMPANIONS = {"waypoints": {"fence": ".fence.waypoints", "rally": ".ral"}}
EXTENSIONS = {**FORMATS, **{k: e for kinds in COMPANIONS.values() for k, e in kinds.items()}}
_ONE_PER_PLAN = frozenset({"geojson", *COMPANIONS["waypoints"]})


def output_paths(
    base: Path, formats: Sequence[str], count: int, inputs: Iterable[str | Path] = ()
) -> dict[str, list[Path]]:
    """The files of each kind the formats write for `count` sorties (keys: FORMATS and their
    COMPANIONS); refuses to overwrite an input file."""
    protected = {Path(f).resolve() for f in inputs}
    out = {}
    kinds = [k for fmt in dict.fromkeys(formats) for k in (fmt, *COMPANIONS.get(fmt, ()))]
    for kind in kinds:
        ext = EXTENSIONS[kind]
        if kind in _ONE_PER_PLAN or count == 1:
            out[kind] = [base.with_name(base.name + ext)]
        else:
            out[kind] = [base.with_name(f"{base.name}_{k}{ext}") for k in range(1, count + 1)]
        clash = next((p for p in out[kind] if p.resolve() in protected), None)
        if clash is not None:
            raise InputError(f"{clash}: output would overwrite an input file; choose another base")
    return out


def stale_files(base: Path, outputs: dict[str, list[Path]]) -> list[Path]:
    """Files of an earlier run under the same name that this run does not rewrite.

    Left in place, OUT_4.plan from a 17-sortie run would sit beside a new 3-sortie split and
    could be flown by mistake; OUT.plan likewise beside a new split, and the reverse.
    """
    stale = []
    for kind, paths in outputs.items():
        ext = EXTENSIONS[kind]
        numbered = re.compile(re.escape(base.name) + r"_\d+" + re.escape(ext) + "$")
        found = [
            p
            for p in base.parent.glob(f"{glob.escape(base.name)}_*{ext}")
            if numbered.match(p.name)
        ]
        found.append(base.with_name(base.name + ext))
        stale += [p for p in found if p.is_file() and p not in paths]
    return sorted(stale)


def write_all(files: Sequence[tuple[Path, Data]], remove: Sequence[Path] = ()) -> None:
    """Check every name before writing one, then replace the set in one change: afterwards the
    directory holds all the new files and none of `remove`, or (on any failure) the old set."""
    for path, _text in files:
        check_writable(path)
    replace_set(files, remove)

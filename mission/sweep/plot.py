"""The sweep as a picture: complete length and localizable share against cell size.

Two panels over one cell-size axis, one line per combination of the other swept values, so the
trade-off the table lists is visible at a glance. matplotlib is imported here only, its Figure
drawn without pyplot (no display, no backend chosen for the caller), and the file appears whole
or not at all.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

from geo.errors import InputError
from mission.atomic import atomic_write, check_writable
from mission.sweep.choose import planned
from mission.sweep.run import Row

FORMATS = (".png", ".svg")


def check_plot_path(path: str | Path) -> None:
    """Refuse, before the sweep, a picture that could not be written."""
    if Path(path).suffix.lower() not in FORMATS:
        raise InputError(f"--plot {path}: the picture must be a {' or '.join(FORMATS)} file")
    check_writable(path)


def _label(row: Row, varied: Sequence[str]) -> str:
    names = {"resolution": "r {:g} m", "planner": "{}", "local": "{}", "seed": "seed {}"}
    return ", ".join(names[k].format(getattr(row, k)) for k in varied) or "sweep"


def plot(rows: Sequence[Row], path: str | Path, title: str, target_share: float) -> None:
    """Write the picture of `rows` to `path` (.png or .svg, by its extension), the target share
    as a dashed line."""
    from matplotlib.figure import Figure  # no pyplot: no display, no global backend

    varied = [
        k
        for k in ("resolution", "planner", "local", "seed")
        if len({getattr(r, k) for r in rows}) > 1
    ]
    lines: dict[str, list[Row]] = {}
    for r in rows:
        if planned(r):
            lines.setdefault(_label(r, varied), []).append(r)
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for label, group in lines.items():
        group = sorted(group, key=lambda r: r.cell_size)
        sizes = [r.cell_size for r in group]
        top.plot(sizes, [r.complete_length_m / 1000 for r in group], marker="o", label=label)
        bottom.plot(sizes, [100 * r.localizable_share for r in group], marker="o", label=label)
    bottom.axhline(100 * target_share, color="grey", linestyle="--", label="target")
    top.set_ylabel("complete trajectory (km)")
    bottom.set_ylabel("localizable share (%)")
    bottom.set_xlabel("cell size l (m)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if len(lines) > 1:
        top.legend(fontsize="small")
    fig.suptitle(title)
    out = io.BytesIO()
    fig.savefig(out, format=Path(path).suffix.lower().lstrip("."), dpi=100)
    atomic_write(path, out.getvalue())

"""`plan --map FILE.png|svg|pdf`: the plan drawn as the paper draws it (Figs. 3-5).

Empty / mixed / full cells, the connectivity graph, the global trajectory with its backtracks as
double lines and a star at the first and a triangle at the last cell, the complete trajectory,
obstacles and their clearance, the fence, home, and the nodes coloured by localized or not; in
local metres (x east, y north, equal aspect) with a scale bar.

matplotlib is imported here only, with its Agg canvas (no screen needed): `--help` and a plan
without --map never pay its start-up (bench/startup.py).
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely

from geo.errors import InputError
from mission.atomic import atomic_write
from mission.render.picture import Picture, east_north, picture

if TYPE_CHECKING:
    from mission.plan import MissionPlan

MAP_FORMATS = ("png", "svg", "pdf")  # what the Agg, SVG and PDF backends write
WIDTH_IN = 11.0  # figure width; the height follows the area's aspect
DPI = 120
CELL_COLOURS = {"empty": "#ffffff", "mixed": "#f6d7a7", "full": "#b9b9b9"}
GLOBAL_COLOUR = "#1f4fbf"


def map_format(path: str | Path) -> str:
    """The picture format of `path` from its extension; refuses any other (before planning)."""
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in MAP_FORMATS:
        raise InputError(
            f"{path}: --map: cannot draw a {('.' + ext) if ext else 'file without extension'} "
            f"picture; use .png, .svg or .pdf"
        )
    return ext


def write_map(plan: MissionPlan, path: str | Path) -> None:
    """Draw `plan` and write it to `path` whole (temp file and rename)."""
    fmt = map_format(path)
    fig = draw(east_north(picture(plan), plan.frame), plan.report)
    buffer = io.BytesIO()
    extra = {"pil_kwargs": {"optimize": True}} if fmt == "png" else {}  # smaller, same pixels
    fig.savefig(buffer, format=fmt, dpi=DPI, bbox_inches="tight", **extra)
    atomic_write(path, buffer.getvalue())


def _polygon_path(geometry: shapely.Geometry) -> Any:
    """One matplotlib Path for (multi)polygons, holes included (rings oriented for nonzero fill)."""
    from matplotlib.path import Path as MplPath

    verts, codes = [], []
    for part in shapely.get_parts(shapely.orient_polygons(geometry)):
        if not isinstance(part, shapely.Polygon) or part.is_empty:
            continue
        for ring in (part.exterior, *part.interiors):
            xy = np.asarray(ring.coords)
            verts.append(xy)
            codes += [MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY]
    if not verts:
        return None
    return MplPath(np.vstack(verts), codes)


def _add_geometry(ax: Any, geometry: shapely.Geometry, **style: Any) -> None:
    from matplotlib.patches import PathPatch

    path = _polygon_path(geometry)
    if path is not None:
        ax.add_patch(PathPatch(path, **style))


def _runs(points: np.ndarray, flags: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The polyline cut into runs of legs with the same flag: (runs with it, runs without)."""
    if len(flags) == 0:
        return [], []
    cuts = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1  # first leg of each new run
    starts, ends = np.r_[0, cuts], np.r_[cuts, len(flags)]
    runs = [points[a : b + 1] for a, b in zip(starts.tolist(), ends.tolist())]
    on = flags[starts]
    return [r for r, f in zip(runs, on) if f], [r for r, f in zip(runs, on) if not f]


def _nice_length(span: float) -> float:
    """A round scale-bar length near a fifth of the span: 1, 2 or 5 times a power of ten."""
    target = max(span / 5, 1e-9)
    power = 10 ** math.floor(math.log10(target))
    return max(m * power for m in (1, 2, 5) if m * power <= target)


def _cells(ax: Any, pic: Picture) -> None:
    from matplotlib.collections import PolyCollection

    for name, boxes in pic.cells.items():
        if not len(boxes):
            continue
        ax.add_collection(
            PolyCollection(
                boxes,
                facecolors=CELL_COLOURS[name],
                edgecolors="#9a9a9a",
                linewidths=0.3,
                zorder=1,
                label=f"{name} cells ({len(boxes)})",
            )
        )


def _scene(ax: Any, pic: Picture) -> None:
    """Clearance, obstacles, area and fence."""
    from matplotlib.collections import PolyCollection

    if not pic.clearance.is_empty:
        _add_geometry(
            ax,
            pic.clearance,
            facecolor="#e8a0a0",
            edgecolor="none",
            alpha=0.6,
            zorder=2,
            label=f"clearance {pic.clearance_m:g} m",
        )
    if len(pic.obstacles):
        _add_geometry(
            ax,
            shapely.union_all(pic.obstacles),
            facecolor="#4a4a4a",
            edgecolor="black",
            linewidth=0.5,
            zorder=2.1,
            label="obstacles",
        )
    _add_geometry(ax, pic.area, facecolor="none", edgecolor="black", linewidth=1.2, zorder=2.2)
    inclusions = [f.vertices for f in pic.fence if f.inclusion]
    label = "geofence"
    if len(inclusions) > 1:  # a fence per sortie: where any of them lets the vehicle fly
        merged = shapely.union_all(shapely.make_valid([shapely.Polygon(v) for v in inclusions]))
        label = f"geofence (union of the sorties' {len(inclusions)})"
        inclusions = [np.asarray(r.coords) for r in shapely.get_parts(shapely.boundary(merged))]
    fence = [*inclusions, *(f.vertices for f in pic.fence if not f.inclusion)]
    if fence:
        ax.add_collection(
            PolyCollection(
                fence,
                closed=True,
                facecolors="none",
                edgecolors="#d01c1c",
                linestyles="--",
                linewidths=0.8,
                zorder=5,
                label=label,
            )
        )


def _trajectories(ax: Any, pic: Picture) -> None:
    """Connectivity graph, complete trajectory, global trajectory with backtracks and joins."""
    from matplotlib.collections import LineCollection

    ax.add_collection(
        LineCollection(
            pic.edges, colors="#8fb8de", linewidths=0.5, zorder=3, label="connectivity graph"
        )
    )
    local, transit = _runs(pic.complete, pic.broadcast)
    ax.add_collection(
        LineCollection(
            local, colors="#2e9e44", linewidths=0.4, zorder=3.5, label="complete trajectory: local"
        )
    )
    ax.add_collection(
        LineCollection(
            transit, colors="#6b3fa0", linewidths=0.8, zorder=3.6, label="... transit, beacon off"
        )
    )
    moves = pic.moves
    plain = ~pic.backtracks & ~pic.joins
    ax.add_collection(
        LineCollection(
            moves[plain], colors=GLOBAL_COLOUR, linewidths=1.4, zorder=4, label="global trajectory"
        )
    )
    if pic.backtracks.any():  # a double line: a white core on a wide stroke
        from matplotlib import patheffects
        from matplotlib.lines import Line2D

        double = {
            "color": "white",
            "linewidth": 1.2,
            "path_effects": [
                patheffects.Stroke(linewidth=3.4, foreground=GLOBAL_COLOUR),
                patheffects.Normal(),
            ],
        }
        back = moves[pic.backtracks & ~pic.joins]
        ax.add_collection(LineCollection(back, zorder=4.1, **double))
        ax.add_line(  # the legend's sample (a collection's path effects do not reach it)
            Line2D([], [], label=f"backtracks ({int(pic.backtracks.sum())})", **double)
        )
    if pic.joins.any():
        ax.add_collection(
            LineCollection(
                moves[pic.joins],
                colors=GLOBAL_COLOUR,
                linewidths=1.0,
                linestyles=":",
                zorder=4,
                label="join between components",
            )
        )


def _markers(ax: Any, pic: Picture) -> None:
    """First and last cell, home, nodes."""
    if len(pic.useless):
        ax.scatter(*pic.useless.T, s=6, c="#9a9a9a", zorder=6,
                   label=f"useless nodes ({len(pic.useless)})")  # fmt: skip
    if len(pic.useful):
        ok = pic.localized
        ax.scatter(*pic.useful[ok].T, s=9, c="#1a9641", edgecolors="black", linewidths=0.3,
                   zorder=6.1, label=f"localized nodes ({int(ok.sum())})")  # fmt: skip
        ax.scatter(*pic.useful[~ok].T, s=18, c="#e31a1c", marker="x", linewidths=1.0,
                   zorder=6.2, label=f"nodes not localized ({int((~ok).sum())})")  # fmt: skip
    first, last = pic.walk[0], pic.walk[-1]
    ax.scatter(*first, s=260, marker="*", c="gold", edgecolors="black", zorder=7,
               label="first cell")  # fmt: skip
    ax.scatter(*last, s=150, marker="^", c="gold", edgecolors="black", zorder=7,
               label="last cell")  # fmt: skip
    ax.scatter(*pic.home, s=120, marker="s", c="white", edgecolors="black", linewidths=1.5,
               zorder=7, label="home")  # fmt: skip


def draw(pic: Picture, report: Any) -> Any:
    """The matplotlib Figure of a picture (Agg canvas), titled with the report's figures."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    x0, y0, x1, y1 = pic.area.bounds
    pad = 0.03 * max(x1 - x0, y1 - y0)
    aspect = (y1 - y0 + 2 * pad) / (x1 - x0 + 2 * pad)
    fig = Figure(figsize=(WIDTH_IN, max(3.0, min(3 * WIDTH_IN, WIDTH_IN * 0.75 * aspect))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _cells(ax, pic)
    _scene(ax, pic)
    _trajectories(ax, pic)
    _markers(ax, pic)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    bar = _nice_length(x1 - x0)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            bar,
            f"{bar:g} m",
            "lower left",
            pad=0.4,
            sep=3,
            frameon=False,
            size_vertical=(y1 - y0) / 150,
            bbox_to_anchor=(1.01, 0.0),
            bbox_transform=ax.transAxes,
        )  # fmt: skip
    )
    ax.annotate("N", xy=(1.05, 0.22), xytext=(1.05, 0.12), xycoords="axes fraction",
                ha="center", va="center", fontsize=11, fontweight="bold",
                arrowprops={"arrowstyle": "-|>", "color": "black"})  # fmt: skip
    ax.set_title(_title(report), fontsize=9, loc="left")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return fig


def _title(report: Any) -> str:
    p, m, loc = report.planning, report.mission, report.localization
    c = p.cells
    lines = [
        f"{Path(p.source).name}: {c.empty} empty / {c.mixed} mixed / {c.full} full cells at "
        f"{p.cell_size_m:g} m, {p.method}",
        f"complete trajectory {p.complete_length_m / 1000:.1f} km; mission "
        f"{m.length_m / 1000:.1f} km in {len(m.sorties)} sortie(s)",
    ]
    if loc is not None and loc.subject == "nodes" and loc.useful:
        lines[-1] += f"; {loc.localized} of {loc.useful} useful nodes localized"
    elif loc is not None and loc.localized_share is not None:
        lines[-1] += f"; {loc.localized_share:.1%} of the covered area localized"
    return "\n".join(lines)

"""`mission-gen localize AREA (--mission PLAN... | --tlog LOG...)`: does it localize?

The virtual beacons of the missions (predicted from their items) or of flight logs (their
broadcast messages), heard by the area's sensor nodes (or, with none, samples of its free area)
within the radio range: how many nodes can be localized, and how well (planning.localize).
"""

from __future__ import annotations

import argparse
import sys

from mission.cli.common import add_obstacles_argument, non_negative, positive
from planning.localize import ErrorStats, LocalizationReport, LocalizeSettings

DEFAULTS = LocalizeSettings()


def add_range_argument(parser: argparse.ArgumentParser) -> None:
    """--range: the radio range R, as every command that measures localization reads it."""
    parser.add_argument(
        "--range",
        type=positive,
        default=DEFAULTS.range_m,
        metavar="M",
        help=f"radio range R in 3-D, metres (default {DEFAULTS.range_m:g})",
    )


def add_radio_arguments(parser: argparse.ArgumentParser, seed: bool = True) -> None:
    """--range, --range-noise and (unless the caller sweeps seeds itself) --seed: what
    `compare` and `sweep` share with this command."""
    add_range_argument(parser)
    parser.add_argument(
        "--range-noise",
        type=non_negative,
        default=0.0,
        metavar="M",
        help="standard deviation of each measured range, metres (default 0)",
    )
    if seed:
        parser.add_argument("--seed", type=int, default=0, help="seed of shadowing and range noise")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("area", metavar="AREA", help="GeoJSON scene: area, obstacles, nodes")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument(
        "--mission",
        nargs="+",
        metavar="PLAN",
        help="mission files (.plan, .waypoints): the sorties of one plan",
    )
    source.add_argument("--tlog", nargs="+", metavar="LOG", help="flight logs (.tlog)")
    add_obstacles_argument(parser)
    add_radio_arguments(parser)
    parser.add_argument(
        "--shadowing-db",
        type=non_negative,
        default=0.0,
        metavar="DB",
        help="log-normal shadowing, standard deviation in dB (default 0: none)",
    )
    parser.add_argument(
        "--path-loss-exponent",
        type=positive,
        default=DEFAULTS.path_loss_exponent,
        metavar="N",
        help="path-loss exponent with --shadowing-db (default 2, free space)",
    )
    parser.add_argument("--min-spread", type=non_negative, default=DEFAULTS.min_spread_m,
                        metavar="M", help="collinearity threshold: the heard beacons' smallest "
                        "singular value (centred positions) must reach M metres (default "
                        f"{DEFAULTS.min_spread_m:g})")  # fmt: skip
    parser.add_argument("--localized-within", type=non_negative,
                        default=DEFAULTS.localized_within, metavar="F",
                        help="an estimate within F x R of the node counts as localized "
                        f"(default {DEFAULTS.localized_within:g})")  # fmt: skip
    parser.add_argument(
        "--blocking",
        action="store_true",
        help="obstacles are taller than the flight level: they block the radio",
    )
    parser.add_argument(
        "--sample-spacing",
        type=positive,
        metavar="M",
        help="spacing of the free-area samples when the area has no nodes "
        "(default R / 10, coarser on large areas)",
    )
    parser.add_argument(
        "--per-node", action="store_true", help="every node's result in the JSON report"
    )
    parser.add_argument("--json", action="store_true", help="the report as JSON on stdout")


def settings(args: argparse.Namespace) -> LocalizeSettings:
    return LocalizeSettings(
        range_m=args.range, shadowing_db=args.shadowing_db,
        path_loss_exponent=args.path_loss_exponent, range_noise_m=args.range_noise,
        min_spread_m=args.min_spread, localized_within=args.localized_within,
        blocking=args.blocking, sample_spacing_m=args.sample_spacing, seed=args.seed,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from geo.scene import load_scene
    from mission.cli.common import emit_report
    from mission.localize import files_beacons, located, log_beacons
    from planning.workspace import Workspace

    scene = load_scene(args.area, args.obstacles)
    frame = scene.frame()
    ws = Workspace.from_scene(scene, frame)
    notes: list[str] = []
    if args.mission:
        beacons = files_beacons(args.mission, frame)
    else:
        beacons, notes = log_beacons(args.tlog, frame)
    report = located(ws, frame, beacons, settings(args), args.per_node)
    if args.json:
        emit_report(report, True)
    else:
        print("\n".join(summary_lines(report)))
    for note in notes:
        print(f"mission-gen localize: note: {note}", file=sys.stderr)
    if not report.beacons:
        print("mission-gen localize: warning: no virtual beacon in the input", file=sys.stderr)
    elif beacons[:, 2].min() >= args.range:
        print(
            f"mission-gen localize: warning: every beacon flies {beacons[:, 2].min():g} m or "
            f"higher, beyond --range {args.range:g} m of the ground",
            file=sys.stderr,
        )
    return 0


def _share(part: int, share: float | None) -> str:
    return f"{part} ({100 * share:.1f} %)" if share is not None else f"{part}"


def _errors(label: str, e: ErrorStats) -> str:
    if e.mean_m is None or e.mean_frac_r is None:
        return f"{label}: -"
    return (
        f"{label}: mean {e.mean_m:.2f} m, p95 {e.p95_m:.2f} m, max {e.max_m:.2f} m "
        f"({100 * e.mean_frac_r:.1f} / {100 * (e.p95_frac_r or 0):.1f} / "
        f"{100 * (e.max_frac_r or 0):.1f} % of R)"
    )


def summary_lines(r: LocalizationReport) -> list[str]:
    """The human-readable report."""
    s = r.settings
    if r.subject == "nodes":
        who = f"nodes: {r.nodes}, useful {r.useful}"
    else:
        who = f"covered area: {r.useful} samples of the free area, {r.sample_spacing_m:.1f} m apart"
    model = f"range R {s.range_m:g} m"
    model += f", shadowing {s.shadowing_db:g} dB" if s.shadowing_db else ""
    model += f", range noise {s.range_noise_m:g} m" if s.range_noise_m else ""
    model += ", tall obstacles block" if s.blocking else ""
    heard = "-" if r.heard_median is None else f"{r.heard_median:g}"
    return [
        f"virtual beacons: {r.beacons}; {model}",
        who,
        f"beacons heard by the median node: {heard}",
        f"localizable (>= 3 beacons, spread >= {s.min_spread_m:g} m): "
        + _share(r.localizable, r.localizable_share),
        f"localized (within {s.localized_within:g} R): " + _share(r.localized, r.localized_share),
        _errors("multilateration error", r.error),
        _errors("centroid error", r.centroid_error),
    ]

"""`mission-gen upload MISSION... --connect URL [--start] [--wait]`: upload, fly, follow via MAVSDK.

Several files, or the base name of a split plan (OUT finds OUT_1.plan .. OUT_N.plan), are flown
in order: upload, arm, start, follow to the landing, wait for the disarm, pause for the battery
swap (--battery-swap S, stated on stderr), next sortie. Each upload is all or nothing, and after
a failure the one error line says what the vehicle holds (also `vehicle_holds` in --json).

Exit 0 when the vehicle took every mission (and, with --start / --wait, flew them); 1 with one
line when the vehicle cannot be reached in time or refuses; 2 for an unreadable mission (every
file is read before connecting); 130 on Ctrl-C, within a second in every phase.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING, Any

from geo.errors import InputError
from mission.cli.common import emit_report, non_negative, positive, progress_bar

if TYPE_CHECKING:
    from mission.fly.upload import Session

PROGRESS_EVERY_S = 5.0  # off a terminal: one progress line this often


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "mission",
        nargs="+",
        metavar="MISSION",
        help="mission files (.plan, QGC WPL 110 .waypoints) or the base name of a split plan "
        "(OUT: OUT_1.plan .. OUT_N.plan, or OUT.plan), flown in the order given",
    )
    p.add_argument(
        "--connect",
        default="udpin://0.0.0.0:14550",
        metavar="URL",
        help="MAVSDK connection URL (default udpin://0.0.0.0:14550, where vehicles send)",
    )
    p.add_argument(
        "--start", action="store_true", help="arm and start the mission after the upload"
    )
    p.add_argument(
        "--wait",
        action="store_true",
        help="follow the mission until it is finished (for its estimated flight time x1.5 + 60 s)",
    )
    p.add_argument(
        "--timeout",
        type=positive,
        default=60.0,
        metavar="S",
        help="give up finding the vehicle, on an upload or a command after S seconds (default 60)",
    )
    p.add_argument(
        "--battery-swap",
        type=non_negative,
        default=60.0,
        metavar="S",
        help="pause between sorties, landed and disarmed, to swap the battery (default 60)",
    )
    p.add_argument("--verbose", action="store_true", help="show MAVSDK's own log on stderr")
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")


def _say(text: str) -> None:
    print(f"mission-gen upload: {text}", file=sys.stderr, flush=True)


def _follow(session: Session, estimate_s: float, tag: str) -> None:
    """A live progress bar on a terminal; otherwise a plain line every PROGRESS_EVERY_S and one
    at the end."""
    steps = session.follow(estimate_s)
    if sys.stderr.isatty():
        desc = tag.rstrip(": ") or "mission"
        with progress_bar(desc, session.sortie["uploaded"]["mission"]) as bar:
            for done, of in steps:
                bar.total = of
                bar.update(done - bar.n)
        return
    began = time.monotonic()
    last = began
    for done, of in steps:
        now = time.monotonic()
        if done == of or now - last >= PROGRESS_EVERY_S:
            last = now
            _say(f"{tag}item {done} of {of} done ({now - began:.0f} s)")


def _summary(report: dict[str, Any], start: bool) -> str:
    sorties = report["sorties"]
    where = f" in {report['upload_s']:.2f} s (vehicle found in {report['connect_s']:.2f} s)"
    done = "; mission finished" if report["finished"] else ("; mission started" if start else "")
    if len(sorties) == 1:
        what = ", ".join(f"{n} {kind} items" for kind, n in report["uploaded"].items())
        return f"{what} uploaded{where}{done}"
    items = report["uploaded"]["mission"]
    return f"{len(sorties)} sorties, {items} mission items in all, uploaded{where}{done}"


def _totals(session: Session) -> dict[str, Any]:
    """The session's report with every sortie's and the totals over them."""
    sorties = session.sorties
    counts: dict[str, int] = {}
    for s in sorties:
        for kind, n in s["uploaded"].items():
            counts[kind] = counts.get(kind, 0) + n
    return {
        **session.report,
        "uploaded": counts,
        "upload_s": round(sum(s.get("upload_s", 0.0) for s in sorties), 3),
        "started": bool(sorties) and all(s.get("started") for s in sorties),
        "finished": bool(sorties) and all(s.get("finished") for s in sorties),
        "sorties": sorties,
    }


def run(args: argparse.Namespace) -> int:
    from mission.fly.flight_time import estimate_s
    from mission.fly.upload import LinkError, Session, holding, load_plan
    from mission.formats.sortie_set import mission_files

    files = mission_files(args.mission)
    if len(files) > 1 and not (args.start and args.wait):
        raise InputError(
            f"{' '.join(args.mission)}: {len(files)} sortie files; flying them in order needs"
            " --start --wait (each upload replaces the mission before)"
        )
    plans = [load_plan(path) for path in files]  # bad input fails before any connection
    n = len(plans)
    tag = ""
    with Session(args.connect, args.timeout, verbose=args.verbose) as session:
        try:
            session.connect()
            for k, (path, plan) in enumerate(zip(files, plans), start=1):
                tag = f"sortie {k} of {n}: " if n > 1 else ""
                session.upload(plan.text, source=str(path), whole=plan.whole)
                if n > 1:
                    s = session.sortie
                    what = ", ".join(f"{c} {kind} items" for kind, c in s["uploaded"].items())
                    _say(f"{tag}{path.name}: {what} uploaded in {s['upload_s']:.2f} s")
                if args.start:
                    session.start()
                if args.wait:
                    _follow(session, estimate_s(plan.mission), tag)
                if k < n:
                    session.wait_disarmed()
                    _say(
                        f"{tag}landed and disarmed; battery swap: sortie {k + 1} starts in"
                        f" {args.battery_swap:g} s"
                    )
                    time.sleep(args.battery_swap)
        except LinkError as exc:
            _say(f"{tag}{exc}")
            report = _totals(session)
            report["error"] = str(exc)
            emit_report(report, args.json)
            return 1
        except KeyboardInterrupt:
            holds = session.sorties[-1].get("vehicle_holds") if session.sorties else None
            _say(f"{tag}interrupted" + (f"; {holding(holds)}" if holds else ""))
            report = _totals(session)
            report["error"] = "interrupted"
            emit_report(report, args.json)
            return 130
    report = _totals(session)
    _say(_summary(report, args.start))
    emit_report(report, args.json)
    return 0

"""`mission-gen upload MISSION --connect URL [--start] [--wait] [--timeout S]` through MAVSDK.

Exit 0 when the vehicle holds the whole mission (and, with --start / --wait, flew it); 1 with
one line when the vehicle cannot be reached in time or refuses; 2 for an unreadable mission.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from mission.cli.common import emit_report, positive, progress_bar

if TYPE_CHECKING:
    from mission.fly.upload import Session


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "mission", help="mission file: .plan (QGroundControl) or QGC WPL 110 (.waypoints)"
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
    p.add_argument("--wait", action="store_true", help="follow the mission until it is finished")
    p.add_argument(
        "--timeout",
        type=positive,
        default=60.0,
        metavar="S",
        help="give up after S seconds in all (default 60)",
    )
    p.add_argument("--verbose", action="store_true", help="show MAVSDK's own log on stderr")
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")


def _follow(session: Session, total: int) -> None:
    """A live progress bar on a terminal, one plain line per item otherwise."""
    steps = session.follow()
    if not sys.stderr.isatty():
        for done, of in steps:
            print(f"mission-gen upload: item {done} of {of} done", file=sys.stderr, flush=True)
        return
    with progress_bar("mission", total) as bar:
        for done, of in steps:
            bar.total = of
            bar.update(done - bar.n)


def run(args: argparse.Namespace) -> int:
    from mission.fly.upload import LinkError, Session, plan_text

    text = plan_text(args.mission)
    with Session(args.connect, args.timeout, verbose=args.verbose) as session:
        try:
            session.connect()
            counts = session.upload(text, source=args.mission)
            if args.start:
                session.start()
            if args.wait:
                _follow(session, counts["mission"])
        except LinkError as exc:
            print(f"mission-gen upload: {exc}", file=sys.stderr)
            session.report["error"] = str(exc)
            emit_report(session.report, args.json)
            return 1
    report = session.report
    what = ", ".join(f"{n} {kind} items" for kind, n in report["uploaded"].items())
    done = (
        "; mission finished"
        if report.get("finished")
        else ("; mission started" if args.start else "")
    )
    print(
        f"mission-gen upload: {what} uploaded in {report['upload_s']:.2f} s{done}", file=sys.stderr
    )
    emit_report(report, args.json)
    return 0

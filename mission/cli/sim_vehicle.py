"""`mission-gen sim-vehicle --connect URL`: the kinematic vehicle as a MAVLink autopilot.

Any ground station (MAVSDK, MAVProxy, QGroundControl) can upload, start and follow a mission
on it. The default URL sends to 127.0.0.1:14550, where ground stations listen.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from geo.errors import InputError
from mission.atomic import check_writable
from mission.cli.common import (
    add_conditions_arguments,
    airframe_speed,
    emit_report,
    finite_list,
    positive,
)


def _fraction(text: str) -> float:
    value = float(text)
    if not 0.0 <= value < 1.0:
        raise ValueError(text)
    return value


def _system_id(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 255:
        raise ValueError(text)
    return value


# argparse names the type in its one-line error ("invalid fraction value: '2'")
_fraction.__name__, _system_id.__name__ = "fraction (0 <= P < 1)", "system id (1..255)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--connect",
        default="udpout:127.0.0.1:14550",
        metavar="URL",
        help="udpout:HOST:PORT (default udpout:127.0.0.1:14550), udpin:HOST:PORT, tcp:, tcpin:",
    )
    p.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),  # mission.firmware.FIRMWARES (not imported for --help)
        default="ardupilot",
        help="identity, mode numbers and mission checks to mimic (default ardupilot)",
    )
    p.add_argument(
        "--speedup",
        type=positive,
        default=1.0,
        metavar="K",
        help="simulated time runs K times faster than wall time (default 1)",
    )
    p.add_argument(
        "--loss",
        type=_fraction,
        default=0.0,
        metavar="P",
        help="drop this fraction of packets both ways, seeded (default 0)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of packet loss and GPS noise (default 0)"
    )
    p.add_argument(
        "--tlog", metavar="PATH", help="record every message sent and received as a .tlog"
    )
    p.add_argument(
        "--home",
        type=finite_list((2, 3)),
        metavar="LAT,LON[,ALT]",
        help="start position (default: the home of the first uploaded mission)",
    )
    p.add_argument(
        "--speed", type=airframe_speed, default=5.0, metavar="M/S", help="cruise speed (default 5)"
    )
    add_conditions_arguments(p)
    p.add_argument(
        "--sysid",
        type=_system_id,
        default=1,
        metavar="ID",
        help="MAVLink system id, 1..255 (default 1)",
    )
    p.add_argument(
        "--exit-after-mission",
        action="store_true",
        help="exit once the mission has been flown to its end",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout at exit")


@contextmanager
def _signals_stop(stop: Any) -> Iterator[None]:
    """While inside, SIGINT / SIGTERM end the run cleanly (the .tlog is written, the report
    printed); the previous handlers come back after. Signals reach the main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = (signal.SIGINT, signal.SIGTERM)
    before = [signal.signal(sig, lambda _signum, _frame: stop()) for sig in sigs]
    try:
        yield
    finally:
        for sig, handler in zip(sigs, before):
            signal.signal(sig, handler)


def check_host(url: str) -> None:
    """An unresolvable host in --connect, said in one line before any socket is opened."""
    import socket

    host = url.replace("://", ":", 1).partition(":")[2].rpartition(":")[0]
    if not host:
        return  # the link names what is wrong with the URL
    try:
        socket.getaddrinfo(host, None)
    except (OSError, UnicodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise InputError(f"--connect {url}: cannot resolve host {host!r}: {reason}") from None


def run(args: argparse.Namespace) -> int:
    from mission.firmware import FIRMWARES
    from mission.fly.autopilot import MockAutopilot
    from mission.fly.dynamics import VehicleParams
    from mission.fly.link import Link, open_link

    if args.tlog:
        check_writable(args.tlog)
    check_host(args.connect)
    home = None
    if args.home is not None:
        from mission.formats._checks import check_position

        lat, lon, *alt = args.home
        home = (lat, lon, alt[0] if alt else 0.0)
        check_position(f"--home {','.join(f'{v:g}' for v in args.home)}", *home)
    conn = open_link(args.connect, args.sysid)
    link = Link(conn, args.sysid, loss=args.loss, seed=args.seed)
    params = VehicleParams(speed=args.speed)
    vehicle = MockAutopilot(
        link,
        FIRMWARES[args.autopilot],
        speedup=args.speedup,
        home=home,
        params=params,
        seed=args.seed,
        wind=tuple(args.wind),
        gps_noise_m=args.gps_noise,
        exit_after_mission=args.exit_after_mission,
    )
    writer = None
    if args.tlog:
        from mission.logs.tlog import TlogWriter

        writer = TlogWriter(args.tlog, stream=True)  # a killed vehicle leaves a readable log
        link.record = lambda frame: writer.write_frame(frame, vehicle.epoch + vehicle.sim_time)
    print(
        f"mission-gen sim-vehicle: {args.autopilot} system {args.sysid} on {args.connect}"
        f" (speedup {args.speedup:g}, loss {args.loss:g})",
        file=sys.stderr,
        flush=True,
    )
    try:
        with _signals_stop(vehicle.stop):
            vehicle.run()
    finally:
        link.close()
        if writer is not None:
            writer.close()
    report = vehicle.report()
    print(
        f"mission-gen sim-vehicle: stopped after {report['sim_time_s']:.0f} s simulated"
        f" ({report['wall_time_s']:.1f} s wall); mission {'finished' if report['mission_finished'] else 'not finished'},"
        f" {report['items_reached']} items reached, {report['broadcasts']} broadcasts",
        file=sys.stderr,
    )
    emit_report(report, args.json)
    return 0

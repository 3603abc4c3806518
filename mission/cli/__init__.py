"""`mission-gen`: parse, call, print. Each command is a module with add_arguments() and run().

`mission-gen AREA.geojson` is `mission-gen plan AREA.geojson`. Command modules import their heavy
libraries (MAVSDK, pymavlink) inside run(), so that planning starts fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from geo.errors import InputError
from mission import __version__

COMMANDS = {
    "plan": ("mission.cli.plan", "plan a beacon trajectory and write a MAVLink mission"),
    "compare": ("mission.cli.compare", "print the paper's Tables 1 and 2 for several cell sizes"),
    "simulate": ("mission.cli.simulate", "fly a mission offline against the kinematic vehicle"),
    "sim-vehicle": ("mission.cli.sim_vehicle", "run the kinematic vehicle as a MAVLink autopilot"),
    "upload": ("mission.cli.upload", "upload a mission to an autopilot through MAVSDK"),
    "replay": ("mission.cli.replay", "audit a flight log against the area and the plan"),
    "localize": (
        "mission.cli.localize",
        "measure which nodes a mission's virtual beacons localize",
    ),
    "sweep": ("mission.cli.sweep", "plan many cell sizes, planners and patterns; the Pareto front"),
}


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> tuple[argparse.ArgumentParser, dict[str, object]]:
    parser = _Parser(
        prog="mission-gen",
        description="Obstacle-avoiding mobile-beacon missions for WSN localization.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    for name, (modname, help_text) in COMMANDS.items():
        try:
            module = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
            continue  # a command not built yet is simply not offered
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        modules[name] = module
    return parser, modules


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and not args_list[0].startswith("-") and args_list[0] not in COMMANDS:
        args_list.insert(0, "plan")
    parser, modules = _parser()
    try:
        args = parser.parse_args(args_list)
    except SystemExit as exc:  # --help, or a usage error already reported in one line
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except InputError as exc:
        print(f"mission-gen {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mission-gen {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

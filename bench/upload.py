"""Time a 650-item mission upload through MAVSDK to `mission-gen sim-vehicle` over 127.0.0.1.

Goal: under 2 s (650 items is ArduPilot Copter's storage on common 16 KB boards, home included).
Baseline, measured in the same run on the same link: MAVSDK downloading the same 650 items back,
the same number of round trips driven from the ground station's side. Also shown: the whole
`mission-gen upload` process (interpreter, MAVSDK start-up, vehicle discovery, upload), and the
upload time the command reports against the time measured around its call here (their ratio
must be 1: the report once said 0.06 s for uploads that took seconds).

    python bench/upload.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _root import ROOT  # noqa: I001  (first: puts the checkout ahead of bench/)

from mission.commands import FRAME_GLOBAL_RELATIVE_ALT  # noqa: E402
from mission.firmware import FIRMWARES  # noqa: E402
from mission.fly.upload import Session  # noqa: E402
from mission.formats.plan import dumps_plan  # noqa: E402
from mission.model import Mission, MissionItem  # noqa: E402

GOAL_S = 2.0
ITEMS = FIRMWARES["ardupilot"].mission_capacity  # on the vehicle, home included
HOME = (36.0, 120.12, 10.0)


def _plan_text() -> str:
    """Waypoints on a 20 m grid that fill an ArduPilot vehicle (home stored in front of them)."""
    items = tuple(
        MissionItem(
            16,
            FRAME_GLOBAL_RELATIVE_ALT,
            (0, 0, 0, 0, HOME[0] + 1.8e-4 * (i % 25), HOME[1] + 2.2e-4 * (i // 25), 30.0),
        )
        for i in range(ITEMS - FIRMWARES["ardupilot"].first_seq)
    )
    return dumps_plan(Mission(items, HOME))


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _account(plan: Path, url: str) -> tuple[float, float, float]:
    """`mission-gen upload` run in this process: wall time, and the connect and upload times
    its report gives (what is left is reading the file and MAVSDK's start-up)."""
    import contextlib
    import io
    import json

    from mission.cli import main as cli

    out = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert cli(["upload", str(plan), "--connect", url, "--json"]) == 0
    wall = time.perf_counter() - t0
    report = json.loads(out.getvalue())
    return wall, report["connect_s"], report["upload_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    text = _plan_text()
    port = _free_port()
    url = f"udpin://127.0.0.1:{port}"
    vehicle = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mission",
            "sim-vehicle",
            "--connect",
            f"udpout:127.0.0.1:{port}",
            "--home",
            ",".join(map(str, HOME)),
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        uploads, downloads, reported = [], [], []
        with Session(url, timeout_s=60) as session:
            session.connect()
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                counts = session.upload(text, source="bench")
                uploads.append(time.perf_counter() - t0)
                reported.append(session.sortie["upload_s"])
                assert counts["mission"] == ITEMS, counts
                t0 = time.perf_counter()
                held = session.mission_raw.download_mission()
                downloads.append(time.perf_counter() - t0)
                assert len(held) == ITEMS
        with tempfile.TemporaryDirectory() as tmp:
            plan = Path(tmp) / "bench650.plan"
            plan.write_text(text)
            t0 = time.perf_counter()
            done = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "mission",
                    "upload",
                    str(plan),
                    "--connect",
                    url,
                    "--timeout",
                    "30",
                ],
                check=True,
                cwd=ROOT,
                stderr=subprocess.PIPE,
                text=True,
            )
            process_s = time.perf_counter() - t0
            accounts = [_account(plan, url) for _ in range(args.repeat)]
    finally:
        vehicle.kill()
        vehicle.wait(timeout=10)
    up, down = statistics.median(uploads), statistics.median(downloads)
    print(f"upload of {ITEMS} items to sim-vehicle, median of {args.repeat}: {up:.3f} s")
    print(
        f"  goal {GOAL_S:g} s: {up / GOAL_S:.3f} of the goal ({'met' if up < GOAL_S else 'NOT met'})"
    )
    print(
        f"  baseline, MAVSDK download of the same items on the same link: {down:.3f} s (upload / download = {up / down:.2f})"
    )
    rep = statistics.median(reported)
    print(f"  reported upload time / measured: {rep:.3f} / {up:.3f} s = {rep / up:.2f}")
    print(f"  whole `mission-gen upload` process, discovery included: {process_s:.2f} s")
    print(f"    its own line: {done.stderr.strip().splitlines()[-1]}")
    wall, found, sent = (statistics.median(a[k] for a in accounts) for k in range(3))
    print(
        f"  `mission-gen upload` in this process, median of {args.repeat}: {wall:.3f} s ="
        f" vehicle found {found:.3f} + upload {sent:.3f} + the rest {wall - found - sent:.3f}"
    )


if __name__ == "__main__":
    main()

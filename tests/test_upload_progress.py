"""`mission-gen upload --start --wait` progress: a live bar on a terminal, even a pseudo-terminal
that reports no size (0 x 0, as `script` or `docker exec -t` make), and otherwise a plain line
every few seconds (not one per item: a 600-item sortie would print 600 lines).

Real processes (the terminal must be the uploader's own); 127.0.0.1 only; every wait bounded.
"""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mission.cli.upload import PROGRESS_EVERY_S
from mission.formats.plan import dumps_plan
from tests.link_util import ROOT, free_udp_port, sim_vehicle
from tests.vehicle_util import LAND, TAKEOFF, WAYPOINT, mission, nav

BAR = re.compile(r"mission:\s+\d+%\|[^|]*\|\s*(\d+)/(\d+)")


def _plan(tmp_path: Path) -> Path:
    """Ten items that take about 3 s of wall time at --speedup 40."""
    corners = [(60, 0), (60, 60), (0, 60), (0, 0)] * 2
    path = tmp_path / "square.plan"
    path.write_text(
        dumps_plan(
            mission(nav(TAKEOFF), *[nav(WAYPOINT, x, y) for x, y in corners], nav(LAND, here=True))
        )
    )
    return path


def _upload_argv(plan: Path, port: int) -> list[str]:
    connect = f"udpin://127.0.0.1:{port}"
    return [
        sys.executable,
        "-m",
        "mission",
        "upload",
        str(plan),
        "--connect",
        connect,
        "--start",
        "--wait",
        "--timeout",
        "40",
    ]


def _run_on_pty(argv: list[str], timeout: float) -> tuple[int, str]:
    """Run argv with a fresh pseudo-terminal as stdin, stdout and stderr; everything it wrote."""
    master, slave = pty.openpty()
    assert tuple(os.get_terminal_size(slave)) == (0, 0)  # nobody sized it
    proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, cwd=ROOT)
    os.close(slave)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            if not select.select([master], [], [], 0.2)[0]:
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the process has closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        return proc.wait(timeout=5), b"".join(chunks).decode("utf-8", "replace")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        os.close(master)


@pytest.mark.timeout(60)
def test_a_terminal_shows_a_live_bar(tmp_path: Path) -> None:
    port = free_udp_port()
    vehicle_args = (
        "--connect",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        "40",
        "--exit-after-mission",
    )
    with sim_vehicle(tmp_path, *vehicle_args):
        rc, text = _run_on_pty(_upload_argv(_plan(tmp_path), port), timeout=45)
    assert rc == 0, text[-2000:]
    frames = [BAR.search(part) for part in text.split("\r")]
    counts = [(int(m[1]), int(m[2])) for m in frames if m]
    assert counts, f"no progress bar drawn: {text[-2000:]!r}"
    total = counts[-1][1]
    assert counts[-1] == (total, total) and total >= 10
    assert (
        len({done for done, _ in counts if 0 < done < total}) >= 3
    )  # redrawn as the mission went on
    assert "item 1 of" not in text  # no plain lines on a terminal
    assert text.strip().splitlines()[-1].strip(" \r").endswith("mission finished")


@pytest.mark.timeout(90)
def test_a_non_terminal_gets_a_plain_line_every_few_seconds(tmp_path: Path) -> None:
    port = free_udp_port()
    vehicle_args = (
        "--connect",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        "10",
        "--exit-after-mission",
    )
    with sim_vehicle(tmp_path, *vehicle_args):
        t0 = time.monotonic()
        done = subprocess.run(
            _upload_argv(_plan(tmp_path), port),
            capture_output=True,
            text=True,
            timeout=75,
            cwd=ROOT,
        )
        wall = time.monotonic() - t0
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert "\r" not in done.stderr and lines[-1].endswith("mission finished")
    line = re.compile(r"mission-gen upload: item (\d+) of (\d+) done \((\d+) s\)$")
    steps = [line.match(text) for text in lines[:-1]]
    assert all(steps), lines
    items = [int(m[1]) for m in steps]
    total = int(steps[-1][2])
    seconds = [int(m[3]) for m in steps]
    assert items[-1] == total >= 10 and items == sorted(items)
    assert 2 <= len(steps) <= wall / PROGRESS_EVERY_S + 2 and len(steps) < total  # not one per item
    assert all(b - a >= PROGRESS_EVERY_S - 1 for a, b in zip(seconds[:-2], seconds[1:-1]))

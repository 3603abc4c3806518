"""MAVProxy as a real ground station of sim-vehicle: it fetches and lists the parameters,
downloads the mission and the fence, and puts the copter in BRAKE. 127.0.0.1 only, bounded."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mission.cli import main
from mission.firmware import FIRMWARES
from mission.formats import read_mission
from mission.mavlink_env import mavutil
from tests.link_util import EXAMPLE, expected_items, free_udp_port, sim_vehicle


@pytest.mark.timeout(150)
def test_mavproxy_lists_params_downloads_mission_and_fence_and_sets_brake(tmp_path, capsys):
    plan = tmp_path / "paper50.plan"
    assert main([str(EXAMPLE), "--cell-size", "50", "--resolution", "50", "-o", str(plan)]) == 0
    port = free_udp_port()
    with sim_vehicle(tmp_path, "--connect", f"udpin:127.0.0.1:{port}", "--home", "36.0,120.12,10"):
        assert (
            main(
                ["upload", str(plan), "--connect", f"udpout://127.0.0.1:{port}", "--timeout", "30"]
            )
            == 0
        )
        capsys.readouterr()
        commands = (
            "set requireexit True; repeat add 3 param show WPNAV_SPEED; "
            "repeat add 3 param show RTL_ALT; repeat add 4 wp list; "
            "repeat add 6 fence list; repeat add 8 mode BRAKE; repeat add 10 exit"
        )
        proxy = subprocess.run(
            [
                str(Path(sys.executable).parent / "mavproxy.py"),
                f"--master=udpout:127.0.0.1:{port}",
                "--non-interactive",
                f"--state-basedir={tmp_path}",
                "--default-modules=wp,mode,cmdlong,arm,fence,rally,misc,param",
                f"--cmd={commands}",
            ],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=tmp_path,
        )
        gcs = mavutil().mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250)
        mode = None
        end = time.monotonic() + 10
        while mode != 17 and time.monotonic() < end:
            gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
            beat = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            mode = None if beat is None else beat.custom_mode
        gcs.close()
    out = proxy.stdout
    n_params = len(FIRMWARES["ardupilot"].params)
    assert f"Received {n_params} parameters" in out, out[-3000:]
    assert re.search(r"^WPNAV_SPEED\s+500\.0$", out, re.M) and re.search(
        r"^RTL_ALT\s+1500\.0$", out, re.M
    )
    mission = read_mission(plan)
    assert f"Requesting {len(mission.items) + 1} waypoints" in out  # home is item 0
    fence = expected_items(plan, "geofence_items")
    assert f"Requesting {len(fence)} fence items" in out
    assert len(re.findall(r"^500[12] 0 ", out, re.M)) == len(fence)
    assert mode == 17, out[-2000:]  # ArduCopter BRAKE

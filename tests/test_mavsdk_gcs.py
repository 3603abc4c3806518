"""MAVSDK 4 as the ground station of sim-vehicle, in both flavours: every call it makes returns
SUCCESS (MAVSDK 4 raises on any other result). The script runs in its own process so that a
blocked MAVSDK call can never hang the test run; 127.0.0.1 only, every wait bounded."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.link_util import ROOT, free_udp_port, output, sim_vehicle

SCRIPT = r"""
import json, math, sys, time
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import Telemetry

port = int(sys.argv[1])
done = []
sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
system = sdk.first_autopilot(15.0)
assert system is not None, "no autopilot"
tel, act, par, mis = Telemetry(system), Action(system), Param(system), Mission(system)


def wait(what, predicate, timeout=40.0):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.1)
    done.append(what)


wait("is_armable", lambda: tel.health().is_armable and tel.health().is_global_position_ok)
p = tel.position()
assert abs(p.latitude_deg - 36.0) < 1e-4, p
done.append(f"telemetry armed={tel.armed()} mode={tel.flight_mode()} in_air={tel.in_air()} "
            f"battery={tel.battery().remaining_percent:.0f}")
params = par.get_all_params()
assert len(params.float_params) + len(params.int_params) > 10
done.append("get_all_params")
act.set_takeoff_altitude(8.0)
assert abs(act.get_takeoff_altitude() - 8.0) < 1e-3
act.set_return_to_launch_altitude(25.0)
assert abs(act.get_return_to_launch_altitude() - 25.0) < 1e-3
done.append("takeoff and RTL altitude")
nan = float("nan")
items = [MissionItem(latitude_deg=36.0 + k * 4e-4, longitude_deg=120.12 + (k % 2) * 4e-4,
                     relative_altitude_m=12.0, speed_m_s=5.0, is_fly_through=True,
                     acceptance_radius_m=2.0) for k in range(1, 7)]
mis.upload_mission(MissionPlan(items))
got = mis.download_mission().mission_items
key = lambda it: (round(it.latitude_deg, 7), round(it.longitude_deg, 7), it.relative_altitude_m,
                  it.is_fly_through)
assert [key(i) for i in got] == [key(i) for i in items], (got, items)
done.append("mission upload and download equal")
act.arm()
act.takeoff()
wait("in air", lambda: tel.in_air())
mis.start_mission()
wait("mission progress", lambda: mis.mission_progress().current >= 1 if hasattr(mis, "mission_progress") else True)
mis.pause_mission()
done.append(f"paused in {tel.flight_mode()}")
act.hold()
mis.start_mission()
act.set_current_speed(7.0)
mis.set_current_mission_item(3)
done.append("resume, speed, set current")
time.sleep(1.0)
act.return_to_launch()
time.sleep(1.0)
act.land()
wait("landed", lambda: not tel.in_air(), timeout=90.0)
act.disarm()
done.append("disarmed")
print(json.dumps(done))
"""


@pytest.mark.timeout(200)
@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_every_mavsdk_call_succeeds(tmp_path, flavour):
    port = free_udp_port()
    args = (
        "--connect",
        f"udpout:127.0.0.1:{port}",
        "--autopilot",
        flavour,
        "--speedup",
        "5",
        "--home",
        "36.0,120.12,10",
    )
    with sim_vehicle(tmp_path, *args) as vehicle:
        gcs = subprocess.run(
            [sys.executable, "-c", SCRIPT, str(port)],
            capture_output=True,
            text=True,
            timeout=150,
            cwd=ROOT,
        )
        _, vehicle_err = output(vehicle)
    assert gcs.returncode == 0, gcs.stderr[-3000:] + vehicle_err[-2000:]
    steps = json.loads(gcs.stdout.strip().splitlines()[-1])
    assert steps[-1] == "disarmed" and "mission upload and download equal" in steps
    assert "internal error" not in vehicle_err

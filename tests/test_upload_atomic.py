"""`mission-gen upload` is all or nothing: a refused or lost upload leaves the vehicle's old fence,
rally points and mission (or all the new ones), never a mix, and the one error line says which.

A vehicle that refuses the mission with MAV_MISSION_DENIED, as ArduPilot does to a second
uploader, is tests.upload_vehicle.ScriptedVehicle; the lossy case runs `sim-vehicle --loss 0.1`
(at 30 % ArduPilot's 1 s re-request per lost item leaves even a whole upload of plan A out
of reach; at 10 % plan A goes up in about 30 s and the short budgets below still fail).
127.0.0.1 only, every wait bounded, every process and thread stopped.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from mission.cli import main
from mission.commands import FENCE, MISSION, RALLY
from mission.formats import read_mission
from mission.formats.plan import dumps_plan
from tests.link_util import EXAMPLE, as_tuples, download, expected_items, free_udp_port, sim_vehicle
from tests.upload_vehicle import ScriptedVehicle

RALLY_POINTS = ((36.0005, 120.1205, 25.0), (35.9995, 120.1195, 30.0))


@pytest.fixture(scope="module")
def plans(tmp_path_factory) -> tuple[Path, Path]:
    """Two one-sortie paper plans with different missions and fences (B lacks A's first
    obstacle), B with rally points."""
    tmp = tmp_path_factory.mktemp("atomic")
    a = tmp / "a.plan"
    assert main([str(EXAMPLE), "--cell-size", "50", "--resolution", "50", "-o", str(a)]) == 0
    other = tmp / "other.plan"
    options = ["--cell-size", "50", "--resolution", "50", "--altitude", "40"]
    assert main([str(EXAMPLE), *options, "-o", str(other)]) == 0
    m = read_mission(other)
    b = tmp / "b.plan"
    b.write_text(
        dumps_plan(dataclasses.replace(m, fence=m.fence[:1] + m.fence[2:], rally=RALLY_POINTS))
    )
    assert read_mission(a).items != m.items and read_mission(a).fence != read_mission(b).fence
    return a, b


def _upload(capsys, plan: Path, port: int, *args: str) -> tuple[int, dict, list[str]]:
    rc = main(["upload", str(plan), "--connect", f"udpin://127.0.0.1:{port}", "--json", *args])
    out = capsys.readouterr()
    return rc, json.loads(out.out), out.err.splitlines()


@pytest.mark.timeout(120)
def test_a_refused_mission_puts_the_old_fence_back(plans, capsys) -> None:
    a, b = plans
    port = free_udp_port()
    with ScriptedVehicle(port).running() as vehicle:
        rc, report, err = _upload(capsys, a, port, "--timeout", "20")
        assert rc == 0, err
        old = {kind: vehicle.held(kind) for kind in (MISSION, FENCE, RALLY)}
        assert old[MISSION] and old[FENCE] and not old[RALLY]

        vehicle.deny = {MISSION}
        rc, report, err = _upload(capsys, b, port, "--timeout", "20")
        assert rc == 1 and len(err) == 1, err
        assert "not uploaded: vehicle refused the mission" in err[0] and "DENIED" in err[0]
        assert err[0].endswith(
            "the vehicle holds its old mission, its old rally points and its old fence"
        )
        holds = report["sorties"][-1]["vehicle_holds"]
        assert holds == {"fence": "old", "rally points": "old", "mission": "old"}
        # the fence and rally points of B did go up before the mission was refused ...
        assert report["sorties"][-1]["attempts"] == {"fence": 1, "rally points": 1}
        # ... and were put back: A's fence, no rally points (cleared), A's mission
        assert {kind: vehicle.held(kind) for kind in (MISSION, FENCE, RALLY)} == old


@pytest.mark.timeout(120)
def test_a_vehicle_without_a_fence_gets_none_back(plans, capsys) -> None:
    _, b = plans
    port = free_udp_port()
    with ScriptedVehicle(port).running() as vehicle:
        vehicle.deny = {MISSION}
        rc, report, err = _upload(capsys, b, port, "--timeout", "20")
        assert rc == 1 and len(err) == 1 and "not uploaded" in err[0]
        assert report["sorties"][-1]["vehicle_holds"] == {
            "fence": "old",
            "rally points": "old",
            "mission": "old",
        }
        assert vehicle.held(FENCE) == vehicle.held(RALLY) == vehicle.held(MISSION) == []


@pytest.mark.timeout(120)
def test_a_refused_fence_changes_nothing_and_a_held_fence_is_not_sent_again(plans, capsys) -> None:
    a, b = plans
    port = free_udp_port()
    with ScriptedVehicle(port).running() as vehicle:
        assert _upload(capsys, a, port, "--timeout", "20")[0] == 0
        old = {kind: vehicle.held(kind) for kind in (MISSION, FENCE)}
        rc, report, _ = _upload(capsys, a, port, "--timeout", "20")
        assert rc == 0 and report["sorties"][0]["unchanged"] == ["fence", "rally points"]
        assert "fence" not in report["sorties"][0]["attempts"]
        vehicle.deny = {FENCE}
        rc, report, err = _upload(capsys, b, port, "--timeout", "20")
        assert rc == 1 and "not uploaded: vehicle refused the fence" in err[0]
        assert {kind: vehicle.held(kind) for kind in (MISSION, FENCE)} == old


@pytest.mark.timeout(700)  # about 350 s alone: ArduPilot re-requests every lost item after 1 s
def test_under_10_percent_loss_a_failed_upload_leaves_old_or_new_never_a_mix(
    plans, tmp_path, capsys
) -> None:
    """Short budgets make uploads fail under loss; each time, what the vehicle holds (downloaded
    with fast re-requests, independently of MAVSDK) is all old or all new, as reported."""
    a, b = plans
    lists = {name: (kind, key) for name, kind, key in (
        ("mission", 0, "mission_items"), ("fence", 1, "geofence_items"),
        ("rally points", 2, "rally_items"))}  # fmt: skip
    want = {
        plan: {name: expected_items(plan, key) for name, (_, key) in lists.items()}
        for plan in (a, b)
    }
    port = free_udp_port()
    failures = 0
    with sim_vehicle(tmp_path, "--connect", f"udpout:127.0.0.1:{port}", "--loss", "0.1",
                     "--seed", "3"):  # fmt: skip
        for _ in range(5):  # A, whole, to start from
            if _upload(capsys, a, port, "--timeout", "60")[0] == 0:
                break
        else:
            pytest.fail("plan A never went up at 10 % loss within 5 x 60 s")
        current = a
        for trial, timeout in enumerate(("4", "6", "3", "8", "5")):
            plan = b if current == a else a
            rc, report, err = _upload(capsys, plan, port, "--timeout", timeout)
            assert len(err) == 1, err
            held = {name: as_tuples(download(port, 60, kind)) for name, (kind, _) in lists.items()}
            if rc == 0:
                current = plan
            else:
                failures += 1
                assert "not uploaded" in err[0], err
                holds = report["sorties"][-1]["vehicle_holds"]
                assert set(holds.values()) == {"old"}, (trial, holds, err)
            assert held == want[current], (trial, rc, err)
    assert failures >= 2  # the test saw what it is about

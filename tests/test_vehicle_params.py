"""The parameter protocol: the firmware's names and units, backed by the vehicle model, so that a
speed set over MAVLink changes the flight."""

from __future__ import annotations

import math
import struct

import pytest

from mission.firmware import FIRMWARES
from tests.link_util import HOME, Ground, autopilot, command, fly_for, mavlink


def _values(conn) -> dict[str, tuple[float, int, int, int]]:
    return {
        m.param_id: (m.param_value, m.param_type, m.param_count, m.param_index)
        for m in conn.take("PARAM_VALUE")
    }


@pytest.mark.parametrize(
    "flavour, names",
    [
        (
            "ardupilot",
            {
                "WPNAV_SPEED",
                "WPNAV_ACCEL",
                "WPNAV_SPEED_UP",
                "WPNAV_SPEED_DN",
                "RTL_ALT",
                "FENCE_ENABLE",
                "CAM1_TRIGG_DIST",
                "BATT_CAPACITY",
            },
        ),
        (
            "px4",
            {
                "MPC_XY_CRUISE",
                "MPC_ACC_HOR",
                "RTL_RETURN_ALT",
                "MIS_TAKEOFF_ALT",
                "GF_ACTION",
                "BAT1_CAPACITY",
                "TRIG_DISTANCE",
            },
        ),
    ],
)
def test_the_list_holds_the_firmware_names_each_once_with_count_and_index(flavour, names):
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    ap._dispatch(gcs(gcs.mav.param_request_list_encode(1, 1)))
    got = _values(conn)
    assert names <= set(got)
    n = len(FIRMWARES[flavour].params)
    assert len(got) == n and {v[2] for v in got.values()} == {n}
    assert sorted(v[3] for v in got.values()) == list(range(n))


def test_ardupilot_units_are_centimetres_of_the_model_metres():
    ap, conn = autopilot("ardupilot", home=HOME)
    gcs = Ground()
    for name in ("RTL_ALT", "WPNAV_SPEED"):
        ap._dispatch(gcs(gcs.mav.param_request_read_encode(1, 1, name.encode(), -1)))
    got = _values(conn)
    assert got["RTL_ALT"][0] == pytest.approx(ap.params.rtl_alt * 100)
    assert got["WPNAV_SPEED"][0] == pytest.approx(ap.params.speed * 100)
    ap._dispatch(gcs(gcs.mav.param_request_read_encode(1, 1, b"", 0)))  # by index
    assert set(_values(conn)) == {FIRMWARES["ardupilot"].params[0].name}
    ap._dispatch(gcs(gcs.mav.param_request_read_encode(1, 1, b"NO_SUCH_PARAM", -1)))
    assert _values(conn) == {}  # as the firmware: no answer


def _distance_after(flavour: str, speed_param: str | None, value: float) -> float:
    ap, conn = autopilot(flavour, home=HOME)
    gcs = Ground()
    if speed_param:
        ap._dispatch(gcs(gcs.mav.param_set_encode(1, 1, speed_param.encode(), value, 9)))
        assert _values(conn)[speed_param][0] == pytest.approx(value)
    assert command(ap, conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(ap, conn, mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 6, 10.0) == 0
    fly_for(ap, 15.0)
    far = (HOME[0] + 0.01, HOME[1])
    assert (
        command(ap, conn, mavlink.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, *far, HOME[2] + 10.0)
        == 0
    )
    fly_for(ap, 30.0)
    return ap.vehicle.distance_m


@pytest.mark.parametrize(
    "flavour, name, fast", [("ardupilot", "WPNAV_SPEED", 1000.0), ("px4", "MPC_XY_CRUISE", 10.0)]
)
def test_setting_the_cruise_speed_changes_the_flight(flavour, name, fast):
    slow = _distance_after(flavour, None, 0.0)
    assert _distance_after(flavour, name, fast) > 1.6 * slow


def test_a_value_out_of_range_or_nan_is_not_taken():
    ap, conn = autopilot("ardupilot", home=HOME)
    gcs = Ground()
    before = ap.params.rtl_alt
    ap._dispatch(gcs(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 1e9, 9)))
    assert _values(conn)["RTL_ALT"][0] == pytest.approx(before * 100)  # answered, kept
    ap._dispatch(gcs(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", math.nan, 9)))
    assert _values(conn) == {} and ap.params.rtl_alt == before
    ap._dispatch(gcs(gcs.mav.param_set_encode(1, 1, b"RTL_ALT", 3000.0, 9)))
    assert ap.params.rtl_alt == pytest.approx(30.0)


def test_px4_integers_travel_as_their_bytes():
    ap, conn = autopilot("px4", home=HOME)
    gcs = Ground()
    raw = struct.unpack("<f", struct.pack("<i", 3))[0]
    ap._dispatch(gcs(gcs.mav.param_set_encode(1, 1, b"GF_ACTION", raw, 6)))
    value, kind, _, _ = _values(conn)["GF_ACTION"]
    assert kind == 6 and struct.unpack("<i", struct.pack("<f", value))[0] == 3

"""No input crashes the vehicle: a seeded random stream of commands, mission-protocol and
parameter messages (NaN, infinities, out-of-range and unknown values), flown in between, and
the vehicle keeps heartbeating with no handler failing (the autopilot keeps any failure as an
"internal error" warning, so a swallowed exception still fails this test)."""

from __future__ import annotations

import math
import random
import time

import pytest

from mission.firmware import FIRMWARES
from mission.fly.command_handlers import COMMANDS
from tests.link_util import HOME, Ground, autopilot, fly_for

BUDGET_S = 8.0  # wall seconds per flavour
_FLOATS = (math.nan, math.inf, -math.inf, 0.0, 1.0, -1.0, 2.0, 3.0, 17.0, 1e9, -1e9, 1e38, 0.5)


def _f(rng: random.Random) -> float:
    return rng.choice(_FLOATS) if rng.random() < 0.7 else rng.uniform(-1000, 1000)


def _message(rng: random.Random, gcs: Ground, names: list[str]):
    m = gcs.mav
    kind = rng.randrange(9)
    u16 = lambda: rng.choice((0, 1, 2, 3, 5, 650, 2000, 65535, rng.randrange(65536)))  # noqa: E731
    mtype = rng.choice((0, 0, 0, 1, 2, 3, 255))
    if kind <= 1:
        number = rng.choice([*COMMANDS, rng.randrange(65536)])
        if kind == 0:
            return m.command_long_encode(1, 1, number, 0, *(_f(rng) for _ in range(7)))
        xy = [
            rng.choice((0, 2**31 - 1, -(2**31), rng.randrange(-(2**31), 2**31))) for _ in range(2)
        ]
        return m.command_int_encode(
            1, 1, rng.randrange(20), number, 0, 0, *(_f(rng) for _ in range(4)), *xy, _f(rng)
        )
    if kind == 2:
        return m.mission_count_encode(1, 1, u16(), mtype)
    if kind == 3:
        xy = [
            rng.choice((0, 900000000, -900000000, 2**31 - 1, rng.randrange(-(2**31), 2**31)))
            for _ in range(2)
        ]
        return m.mission_item_int_encode(
            1,
            1,
            u16() % 8,
            rng.randrange(20),
            rng.choice([16, 17, 19, 20, 21, 22, 177, 178, 206, 203, 2000, 5001, 5100, u16()]),
            rng.randrange(2),
            rng.randrange(2),
            *(_f(rng) for _ in range(4)),
            *xy,
            _f(rng),
            mtype,
        )
    if kind == 4:
        return rng.choice((m.mission_request_int_encode, m.mission_request_encode))(
            1, 1, u16(), mtype
        )
    if kind == 5:
        return rng.choice(
            (
                m.mission_clear_all_encode(1, 1, mtype),
                m.mission_set_current_encode(1, 1, u16()),
                m.mission_request_list_encode(1, 1, mtype),
                m.mission_ack_encode(1, 1, rng.randrange(16), mtype),
            )
        )
    if kind == 6:
        return m.set_mode_encode(
            1, rng.randrange(256), rng.choice((0, 3, 4, 5, 6, 9, 17, 2**32 - 1))
        )
    if kind == 7:
        name = rng.choice([*names, "NOPE"]).encode()
        return m.param_set_encode(1, 1, name, _f(rng), rng.choice((2, 4, 6, 9)))
    return m.param_request_read_encode(
        1, 1, rng.choice([*names, ""]).encode(), rng.choice((-1, 0, 5, 19, 30, 32767))
    )


def _random_mission(ap, rng: random.Random, gcs: Ground) -> bool:
    """A whole upload of odd but often acceptable items, then arm and start; True if stored."""
    n = rng.randrange(1, 9)
    ap._dispatch(gcs(gcs.mav.mission_count_encode(1, 1, n, 0)))
    for seq in range(n):
        lat = rng.choice((HOME[0] + rng.uniform(-0.01, 0.01), 89.999, -89.999, 0.0))
        lon = rng.choice((HOME[1] + rng.uniform(-0.01, 0.01), 179.999, -179.999, 0.0))
        params = tuple(_f(rng) if rng.random() < 0.3 else 0.0 for _ in range(4))
        ap._dispatch(
            gcs.item(
                seq,
                rng.choice(
                    (16, 16, 17, 18, 19, 20, 21, 22, 82, 93, 177, 178, 183, 203, 206, 2000, 2001)
                ),
                rng.choice((0, 2, 3, 3, 6, 10)),
                lat=lat,
                lon=lon,
                params=params,
                alt=rng.choice((10.0, 0.0, -5.0, 500.0, 82000.0, _f(rng))),
            )
        )
    ap._dispatch(gcs(gcs.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)))
    ap._dispatch(gcs(gcs.mav.command_long_encode(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0)))
    return len(ap.missions.stored[0]) == n


@pytest.mark.timeout(60)
@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_random_input_never_stops_the_vehicle(flavour):
    rng = random.Random(20240901)
    ap, conn = autopilot(flavour, home=HOME)
    names = [p.name for p in FIRMWARES[flavour].params]
    sources = [Ground(), Ground(246, 1), Ground(source=("127.0.0.1", 40001))]
    sent = stored = 0
    end = time.monotonic() + BUDGET_S
    while time.monotonic() < end:
        stored += _random_mission(ap, rng, sources[0])
        for _ in range(50):
            gcs = rng.choice(sources)
            ap.guarded(ap._dispatch, gcs(_message(rng, gcs, names)))
            sent += 1
        conn.out.clear()
        fly_for(ap, 2.0)
        assert conn.take("HEARTBEAT"), "the vehicle stopped heartbeating"
        internal = [w for w in ap.log.warnings if w.startswith("internal error")]
        assert internal == [], internal[:3]
    assert sent > 1000 and stored > 10  # deep enough: many odd missions stored and flown

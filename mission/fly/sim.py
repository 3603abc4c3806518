"""Fly a Mission offline against the kinematic vehicle: the track at a fixed rate, events, report.

Why offline: a user checks flight time, distance and every beacon broadcast of a plan before a
real drone flies it, in a fraction of a second, with no network and no autopilot.

A flight ends when the vehicle lands, when the mission is finished (it then hovers), or when it
reaches a NAV_LOITER_UNLIM item (`--end loiter`) and holds it: a real autopilot stays there until
the pilot takes over, so there is nothing more to simulate; that item counts as reached.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from geo.errors import InputError
from mission.firmware import FIRMWARES
from mission.fly.dynamics import VehicleParams
from mission.fly.vehicle import Event, Vehicle
from mission.model import Mission

T = TypeVar("T")
CHUNK_S = 60.0  # simulated seconds per progress step
DEFAULT_MAX_TIME_S = 6 * 3600.0  # no battery lasts longer; DO_JUMP -1 loops stop here


@dataclass(frozen=True)
class Flight:
    """A simulated flight: samples at a fixed rate (arrays, one row per sample) and events."""

    mission: Mission
    home: tuple[float, float, float]
    times: np.ndarray  # (N,) s since arming
    lat: np.ndarray  # (N,) degrees (position estimate, as telemetry reports it)
    lon: np.ndarray
    alt_rel: np.ndarray  # (N,) m above home
    vel_ned: np.ndarray  # (N, 3) m/s north, east, down
    heading: np.ndarray  # (N,) degrees
    armed: np.ndarray  # (N,) bool
    modes: tuple[str, ...]  # (N,) flight mode per sample
    current_seq: np.ndarray  # (N,) int
    mission_state: np.ndarray  # (N,) int, MAVLink MISSION_STATE
    mission_count: int
    events: tuple[Event, ...]
    warnings: tuple[str, ...]
    ended: str  # 'landed', 'hovering' (done, airborne), 'loiter' (an endless hold) or 'time limit'
    distance_m: float

    @property
    def beacons(self) -> list[Event]:
        return [e for e in self.events if e.kind == "beacon"]


def _no_progress(items: Iterable[T], desc: str, total: int | None = None) -> Iterator[T]:
    return iter(items)


def fly(
    mission: Mission,
    params: VehicleParams | None = None,
    seed: int = 0,
    wind: tuple[float, float] = (0.0, 0.0),
    gps_noise_m: float = 0.0,
    sample_rate: float = 10.0,
    max_time_s: float = DEFAULT_MAX_TIME_S,
    progress: Callable[..., Iterator[Any]] = _no_progress,
) -> Flight:
    """Arm, start the mission and fly until it ends (landed, done and hovering, or loitering with
    no end) or max_time_s."""
    vehicle = Vehicle.for_mission(mission, params, seed=seed, wind=wind, gps_noise_m=gps_noise_m)
    if not vehicle.arm() or not vehicle.start_mission():
        raise InputError(f"{mission.source or 'mission'}: no mission items to fly")
    dt = 1.0 / sample_rate
    per_chunk = max(1, int(round(CHUNK_S / dt)))
    rows: list[tuple[float, ...]] = []
    modes: list[str] = []
    events: list[Event] = []
    ended = "time limit"
    _sample(vehicle, rows, modes)
    for _ in progress(range(int(math.ceil(max_time_s / (per_chunk * dt)))), "simulating"):
        for _ in range(per_chunk):
            new = vehicle.step(dt)
            _sample(vehicle, rows, modes)
            if new:
                events.extend(new)
                if not vehicle.armed:
                    ended = "landed"
                elif any(e.kind == "mission_finished" for e in new):
                    ended = "hovering"
                elif any(e.kind == "loitering" for e in new):
                    ended = "loiter"
                if ended != "time limit":
                    break
        else:
            continue
        break
    table = np.array(rows, dtype=float)
    lon, lat = vehicle.frame.to_wgs84(table[:, 1], table[:, 2])
    return Flight(
        mission=mission,
        home=vehicle.home,
        times=table[:, 0],
        lat=np.asarray(lat),
        lon=np.asarray(lon),
        alt_rel=table[:, 3],
        vel_ned=table[:, 4:7],
        heading=table[:, 7],
        armed=table[:, 8] > 0.5,
        modes=tuple(modes),
        current_seq=table[:, 9].astype(int),
        mission_state=table[:, 10].astype(int),
        mission_count=len(vehicle.items),
        events=tuple(events),
        warnings=tuple(vehicle.warnings),
        ended=ended,
        distance_m=vehicle.distance_m,
    )


def _sample(v: Vehicle, rows: list[tuple[float, ...]], modes: list[str]) -> None:
    x, y, z = v.local_position
    ve, vn, vu = v.ground_velocity
    rows.append(
        (
            v.time_s,
            x,
            y,
            z,
            vn,
            ve,
            -vu,
            v.heading_deg,
            float(v.armed),
            v.current_seq,
            v.mission_state,
        )
    )
    modes.append(v.mode)


def report(flight: Flight) -> dict[str, Any]:
    """What `mission-gen simulate` prints: time, distance, items reached, beacon broadcasts."""
    items = FIRMWARES[flight.mission.firmware].reported_seqs(flight.mission.items)
    reached = {e.seq for e in flight.events if e.kind in ("item_reached", "loitering")}
    beacons = flight.beacons
    kinds = Counter(str(b.detail.get("name")) for b in beacons)
    return {
        "mission": flight.mission.source,
        "firmware": flight.mission.firmware,
        "ended": flight.ended,
        "flight_time_s": round(float(flight.times[-1]), 2),
        "distance_m": round(flight.distance_m, 2),
        "max_alt_m": round(float(flight.alt_rel.max()), 2),
        "items": len(items),
        "items_reached": len([s for s in items if s in reached]),
        "items_not_reached": [s for s in items if s not in reached],
        "beacon_broadcasts": len(beacons),
        "beacon_commands": dict(sorted(kinds.items())),
        "broadcasts": [
            {
                "seq": b.seq,
                "time_s": round(b.time_s, 2),
                "lat": round(b.lat, 8),
                "lon": round(b.lon, 8),
                "alt_rel": round(b.alt_rel, 2),
                "command": b.detail.get("name"),
            }
            for b in beacons
        ],
        "warnings": list(dict.fromkeys(flight.warnings)),
    }

"""Checks every mission reader applies, so a bad file fails with the item it names."""

from __future__ import annotations

import math

from geo.errors import InputError

# MISSION_COUNT.count and every item's seq are uint16_t (MAVLink common.xml): no autopilot can hold
# more items, and a .tlog of the upload could not record them.
MAX_ITEMS = 65535
# Altitudes beyond this are no flight (the Karman line); they overflow the vehicle's arithmetic.
MAX_ALTITUDE_M = 100_000.0


def check_count(where: str, count: int) -> None:
    """Refuse a mission MAVLink cannot carry."""
    if count > MAX_ITEMS:
        raise InputError(f"{where}: {count} items; a MAVLink mission holds at most {MAX_ITEMS}")


def check_position(where: str, lat: float, lon: float, alt: float) -> None:
    """Refuse a position that no autopilot could fly to (NaN, out of range)."""
    if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
        raise InputError(f"{where}: position ({lat}, {lon}, {alt}) is not finite")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise InputError(f"{where}: latitude {lat} / longitude {lon} out of range")
    if abs(alt) > MAX_ALTITUDE_M:
        raise InputError(f"{where}: altitude {alt:g} m is beyond {MAX_ALTITUDE_M:g} m")

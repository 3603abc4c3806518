"""Checks every mission reader applies, so a bad file fails with the item it names."""

from __future__ import annotations

import math

from geo.errors import InputError


def check_position(where: str, lat: float, lon: float, alt: float) -> None:
    """Refuse a position that no autopilot could fly to (NaN, out of range)."""
    if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
        raise InputError(f"{where}: position ({lat}, {lon}, {alt}) is not finite")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise InputError(f"{where}: latitude {lat} / longitude {lon} out of range")

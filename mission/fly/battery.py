"""A battery that drains with the flight: what BATTERY_STATUS and SYS_STATUS report.

Why a model: a sortie longer than the battery must be seen running it down, by a ground station
on the live vehicle and in a simulated flight's log alike (both use this one model).
"""

from __future__ import annotations

from dataclasses import dataclass

HOVER_A = 15.0  # current drawn in the air, A (a 1.5 kg quadrotor)
CRUISE_A_PER_MS = 0.3  # extra current per m/s of ground speed, A
IDLE_A = 0.5  # on the ground: avionics only, A
CELL_FULL_V, CELL_EMPTY_V = 4.2, 3.5  # LiPo cell voltage at full charge and at empty


@dataclass
class Battery:
    """Charge used so far; capacity <= 0 means unknown (remaining then reads -1)."""

    capacity_mah: float
    cells: int
    consumed_mah: float = 0.0
    current_a: float = IDLE_A

    def drain(self, dt: float, airborne: bool, ground_speed: float = 0.0) -> None:
        """Spend dt seconds of flight (or of standing on the ground)."""
        self.current_a = HOVER_A + CRUISE_A_PER_MS * ground_speed if airborne else IDLE_A
        self.consumed_mah += self.current_a * dt / 3.6

    @property
    def remaining(self) -> int:
        """Percent left, 0..100, or -1 without a known capacity."""
        if self.capacity_mah <= 0:
            return -1
        return max(0, round(100.0 * (1.0 - self.consumed_mah / self.capacity_mah)))

    @property
    def voltage(self) -> float:
        """Pack voltage, linear in the charge left."""
        left = max(self.remaining, 0) / 100.0
        return self.cells * (CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * left)

"""A battery that drains with thrust: capacity in mAh, LiPo-like voltage curve."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Battery:
    """A battery discharged by the motors' thrust: voltage, current and remaining charge."""

    cells: int = 4
    capacity_mah: float = 5000.0
    consumed_mah: float = 0.0
    current_a: float = 0.0
    idle_current_a: float = 0.5
    full_throttle_current_a: float = 40.0

    def step(self, dt: float, motors: tuple[float, float, float, float], armed: bool) -> None:
        mean_u = sum(motors) / 4.0
        # Electrical power grows with thrust^1.5 (momentum theory): current ~ u^1.5.
        self.current_a = self.idle_current_a + (
            self.full_throttle_current_a * mean_u**1.5 if armed else 0.0
        )
        self.consumed_mah += self.current_a * dt / 3.6

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        if self.capacity_mah <= 0:
            return 1.0
        return max(0.0, 1.0 - self.consumed_mah / self.capacity_mah)

    @property
    def voltage_v(self) -> float:
        r = self.remaining
        # Open-circuit 3.5 V (empty) to 4.2 V (full) per cell, minus sag under load.
        cell = 3.5 + 0.7 * r - 0.002 * self.current_a
        return self.cells * cell

    @property
    def cell_voltage_v(self) -> float:
        return self.voltage_v / self.cells

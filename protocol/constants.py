"""Facts several packages must agree on, each written once.

The vehicle emulator, the world emulator, the ground station and the mission
layer all import these instead of writing their own copy; a fact changed here
changes everywhere. Rates are simulation Hz (see DESIGN.md, "Frames, units,
time").
"""

from __future__ import annotations

import math

# Standard gravity (m/s^2), CGPM 1901; PX4's CONSTANTS_ONE_G.
STANDARD_GRAVITY = 9.80665

# Radius (m) of one hunter for collisions, obstacle inflation and spacing checks.
VEHICLE_RADIUS_M = 0.25

# The world process publishes the target and obstacles at this rate.
WORLD_RATE_HZ = 20.0

# Simulation truth (a vehicle's, or the world's relay of its neighbours) older than this
# (simulation s) is ignored by whoever reads it: the vehicles and the world process.
TRUTH_TIMEOUT_S = 1.0

# The ground station streams offboard setpoints at these rates.
POSITION_SETPOINT_RATE_HZ = 20.0  # SET_POSITION_TARGET_LOCAL_NED
ATTITUDE_SETPOINT_RATE_HZ = 50.0  # SET_ATTITUDE_TARGET

# Speed factor K (simulation s per wall s, like PX4_SIM_SPEED_FACTOR): the one
# range every process accepts. 100x is what one vehicle process was measured
# to sustain (0.84 of a core, bench/bench_vehicle.py, README); below 0.05 one
# simulated second takes over 20 wall seconds.
SPEED_FACTOR_MIN = 0.05
SPEED_FACTOR_MAX = 100.0


def check_speed_factor(k: float | str) -> float:
    """``k`` as a float if it is a speed factor every process accepts, else ValueError.

    ``k`` is a number or its text (a command-line value). The message names the range and
    the value, ready to follow an option name: ``f"--speed: {exc}"``.
    """
    try:
        value = float(k)
    except (TypeError, ValueError):
        raise ValueError(f"must be a number, got {k!r}") from None
    if not (math.isfinite(value) and SPEED_FACTOR_MIN <= value <= SPEED_FACTOR_MAX):
        raise ValueError(f"must be in {SPEED_FACTOR_MIN:g}..{SPEED_FACTOR_MAX:g}, got {k}")
    return value


__all__ = [
    "ATTITUDE_SETPOINT_RATE_HZ",
    "POSITION_SETPOINT_RATE_HZ",
    "SPEED_FACTOR_MAX",
    "SPEED_FACTOR_MIN",
    "STANDARD_GRAVITY",
    "VEHICLE_RADIUS_M",
    "TRUTH_TIMEOUT_S",
    "WORLD_RATE_HZ",
    "check_speed_factor",
]

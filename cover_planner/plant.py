"""The plant stepped exactly under a zero-order hold, in pure-Python scalar arithmetic."""
from __future__ import annotations

import math

from cover_planner.motor import MotorParameters


def motor_step(motor: MotorParameters, position: float, velocity: float, voltage: float,
               duration: float) -> tuple[float, float]:
    """(theta, omega) after duration s with voltage held: eq. 23 solved in closed form."""
    final = motor.gain * voltage
    decay = math.exp(-duration / motor.time_constant)
    return (position + final * duration + (velocity - final) * motor.time_constant * (1.0 - decay),
            final + (velocity - final) * decay)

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


class Plant:
    """The motor of eq. 23 with its state."""

    def __init__(self, motor: MotorParameters, mode=None, position: float = 0.0,
                 velocity: float = 0.0) -> None:
        self.motor = motor
        self.mode = mode
        self.position, self.velocity, self.acceleration = position, velocity, 0.0

    def step(self, voltage: float, duration: float, load_torque: float = 0.0) -> None:
        """Advance duration s with voltage held; the load enters eq. 23 as K2 Mc / K1."""
        motor = self.motor
        effective = voltage - motor.load_gain * load_torque / motor.gain
        self.position, self.velocity = motor_step(motor, self.position, self.velocity,
                                                  effective, duration)
        self.acceleration = (motor.gain * effective - self.velocity) / motor.time_constant

    def torque(self) -> float:
        """J alpha + f omega (eq. 21)."""
        return self.motor.torque(self.velocity, self.acceleration)

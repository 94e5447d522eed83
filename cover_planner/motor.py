"""The paper's servo motor, eq. 21-26: theta/u = K1 / (s (Tm s + 1)).

Pure numpy; no ROS. The sim node and the planner's voltage and torque
figures both use this one model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class MotorParameters:
    """Plant constants: section V and Table I of the paper, SI units."""

    gain: float = 1.70  # K1, rad/(V s), eq. 23
    time_constant: float = 0.0184  # Tm, s, eq. 23
    inertia: float = 35.442e-4  # J_m, kg m^2, Table I
    damping: float = 7.403e-5  # f_m, N m s/rad, Table I
    load_gain: float = 0.0  # K2, rad/(N m s), eq. 23; 0 ignores load torque

    def __post_init__(self) -> None:
        for name in ('gain', 'time_constant', 'inertia'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'motor {name} must be finite and > 0, got {value!r}')
        for name in ('damping', 'load_gain'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'motor {name} must be finite and >= 0, got {value!r}')

    def voltage(self, velocity, acceleration):
        """Voltage that produces the motion: eq. 24 solved for u."""
        return (velocity + self.time_constant * acceleration) / self.gain

    def torque(self, velocity, acceleration):
        """Electromagnetic torque of eq. 21 with no load torque (Mc = 0)."""
        return self.inertia * acceleration + self.damping * velocity

    def discretise(self, period: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold model x(k+1) = Ad x(k) + Bd u(k), x = [theta, omega]."""
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f'sample period must be finite and > 0, got {period!r}')
        tm = self.time_constant
        decay = math.exp(-period / tm)
        a_d = np.array([[1.0, tm * (1.0 - decay)], [0.0, decay]])
        b_d = self.gain * np.array([period - tm * (1.0 - decay), 1.0 - decay])
        return a_d, b_d


class MotorModel:
    """The discretised plant of eq. 23 stepped with a held voltage and load torque."""

    def __init__(self, params: MotorParameters, period: float,
                 position: float = 0.0, velocity: float = 0.0) -> None:
        self.params = params
        self.period = period
        self._a, self._b = params.discretise(period)
        self.state = np.array([position, velocity], dtype=float)
        self.acceleration = 0.0

    @property
    def position(self) -> float:
        return float(self.state[0])

    @property
    def velocity(self) -> float:
        return float(self.state[1])

    def step(self, voltage: float, load_torque: float = 0.0,
             duration: Optional[float] = None) -> None:
        """Advance one period (or duration s) with the voltage held; the load enters
        eq. 23 as an equivalent voltage K2 Mc / K1."""
        effective = voltage - self.params.load_gain * load_torque / self.params.gain
        a_d, b_d = (self._a, self._b) if duration is None else self.params.discretise(duration)
        self.state = a_d @ self.state + b_d * effective
        # eq. 24 at the end of the step, with the voltage still held
        self.acceleration = float(
            (self.params.gain * effective - self.state[1]) / self.params.time_constant)

    def torque(self) -> float:
        """Effort reported with the state: J alpha + f omega (eq. 21)."""
        return float(self.params.torque(self.state[1], self.acceleration))

"""The paper's discrete PID, eq. 29, in incremental (velocity) form, with model feedforward.

    u_pid(k) = u_pid(k-1) + Kp [e(k) - e(k-1)] + Ki T e(k) + (Kd / T) [e(k) - 2 e(k-1) + e(k-2)]

Gains are given in continuous form (eq. 28: Kp in V/rad, Ki in V/(rad s),
Kd in V s/rad) so that they do not change meaning with the control rate;
eq. 29's discrete Ki and Kd are Ki T and Kd / T.

Anti-windup: the incremental form keeps its integral inside u_pid(k-1). The
controller stores u_pid(k) after clamping it to the voltage that is left
once the feedforward is added (|u_pid + u_ff| <= u_max), so while the output
saturates the stored state cannot run away and recovery starts at once from
the saturated value (this is the form's built-in "clamping" anti-windup; no
separate back-calculation gain is needed).

Feedforward: the controller adds u_ff = (omega_ref + Tm alpha_ref) / K1
(eq. 24 solved for u), taken at the middle of the period the voltage is held
for, which is what a zero-order hold needs (at the period's start it lags by
half a period: 80 times the tracking error in simulation).

Default gains place the three closed-loop poles of the plant
92.4 / (s (s + 54.4)) with PID at s = -omega (triple), omega = 100 rad/s:
    s^3 + (a + K Kd) s^2 + K Kp s + K Ki = (s + omega)^3
    Kd = (3 omega - a) / K, Kp = 3 omega^2 / K, Ki = omega^3 / K.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

PLANT_GAIN = 92.4  # K = K1 / Tm, rad/(V s^2), eq. 30
PLANT_POLE = 54.4  # a = 1 / Tm, 1/s, eq. 30
DESIGN_BANDWIDTH = 100.0  # omega, rad/s


@dataclass(frozen=True)
class PidGains:
    """Continuous gains of eq. 28 and the output bound."""

    kp: float = 3.0 * DESIGN_BANDWIDTH**2 / PLANT_GAIN
    ki: float = DESIGN_BANDWIDTH**3 / PLANT_GAIN
    kd: float = (3.0 * DESIGN_BANDWIDTH - PLANT_POLE) / PLANT_GAIN
    max_output: float = 24.0

    def __post_init__(self) -> None:
        for name in ('kp', 'ki', 'kd'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'PID gain {name} must be finite and >= 0, got {value!r}')
        if not (math.isfinite(self.max_output) and self.max_output > 0.0):
            raise ValueError(f'max_output must be finite and > 0, got {self.max_output!r}')


class IncrementalPid:
    """Eq. 29 with output clamping and clamped-state anti-windup (see module docstring)."""

    def __init__(self, gains: PidGains, period: float) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f'control period must be finite and > 0, got {period!r}')
        self.gains = gains
        self.period = period
        self.reset()

    def reset(self, output: float = 0.0) -> None:
        """Start afresh: no error history, PID part output."""
        self._output = output
        self._errors = (0.0, 0.0)  # e(k-1), e(k-2)
        self._rate = 0.0  # de/dt(k-1), when the caller supplies rates

    def update(self, error: float, feedforward: float = 0.0,
               period: Optional[float] = None, error_rate: Optional[float] = None) -> float:
        """One period (of the nominal length unless given): the clamped u_pid(k) + u_ff(k).

        With error_rate (de/dt, e.g. reference minus measured velocity) the derivative
        increment is Kd [de/dt(k) - de/dt(k-1)] instead of eq. 29's second difference
        over T: the same in the limit, without dividing position noise by T.
        """
        previous, before = self._errors
        g, period = self.gains, self.period if period is None else period
        if error_rate is None:
            derivative = g.kd / period * (error - 2.0 * previous + before)
        else:
            derivative = g.kd * (error_rate - self._rate)
            self._rate = error_rate
        increment = g.kp * (error - previous) + g.ki * period * error + derivative
        limit = g.max_output
        pid = min(max(self._output + increment, -limit - feedforward), limit - feedforward)
        self._output = pid
        self._errors = (error, previous)
        return pid + feedforward

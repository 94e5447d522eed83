"""On-line identification of the motor for the feedforward: eq. 24 integrated between two
feedback samples, fitted by least squares while the cover moves.

    Tm omega' + omega = K1 (u - d)   integrated over [s0, s1]:
    theta1 - theta0 = K1 U - Tm (omega1 - omega0) + c (s1 - s0),   U = integral of u dt

is linear in (K1, Tm, c) and exact for any spacing of the samples and any timing of the
voltages (each held from when it was sent until the next, as the zero-order hold does):
no discretisation enters, so the fit is exact on an exact plant. c = -K1 d takes up a
constant load (the equivalent voltage d of eq. 23) so that it does not bias K1 and Tm.

The vibration-aware plan cancels the mode only if the motor moves as the model says
(doc/robustness.md): with K1 and Tm 10 % off, the PID's correction, still settling after t3,
rings the cover by tens of um. With the model fitted within the first milliseconds of
the move the feedforward itself is right and the correction stays small.

The estimate is used once its standard errors (from the fit's own residual) are below
`precision` of the value, and is clipped to within `bound` of the configured model, so
a poorly excited or disturbed fit cannot take the feedforward far. A fit that is precise
and inside the bound confirms the motor (MotorFit.confirmed): the controller's prediction
over its commands in flight is then right, and it stamps them a longer lead ahead
(control.ControlSettings.fitted_command_lead). Pure Python, a few scalar operations per
sample: this runs in the 1 kHz control period.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional, Sequence

from cover_planner.motor import MotorParameters

#: relative standard error below which the fit replaces the model
DEFAULT_PRECISION = 0.002
#: the fit stays within this relative distance of the configured model
DEFAULT_BOUND = 0.3
#: the fit takes over within a move only in this first fraction of it
DEFAULT_TAKEOVER = 0.05
#: samples before the fit's residual says anything about its errors (3 unknowns)
MIN_SAMPLES = 4


@dataclass(frozen=True)
class LearningSettings:
    """Whether and how far the controller fits the motor while it moves."""

    enabled: bool = True
    bound: float = DEFAULT_BOUND
    precision: float = DEFAULT_PRECISION
    takeover: float = DEFAULT_TAKEOVER

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bound) and 0.0 < self.bound < 1.0):
            raise ValueError(f'learning bound must be in (0, 1), got {self.bound!r}')
        if not (math.isfinite(self.precision) and 0.0 < self.precision < 1.0):
            raise ValueError(f'learning precision must be in (0, 1), got {self.precision!r}')
        if not (math.isfinite(self.takeover) and 0.0 <= self.takeover <= 1.0):
            raise ValueError(f'learning takeover must be in [0, 1], got {self.takeover!r}')


def voltage_integral(sent: Sequence[tuple[int, float]], start: int, end: int
                     ) -> Optional[float]:
    """The integral of the held voltage over [start, end] (ns stamps, V s), from the
    (time sent, voltage) history, oldest first; None when the history does not reach
    back to start. Walks back from the newest: an interval spans a command or two."""
    total, until = 0.0, end
    for sent_at, command in reversed(sent):
        if sent_at >= end:
            continue
        if sent_at <= start:
            return (total + command * (until - start)) * 1e-9
        total += command * (until - sent_at)
        until = sent_at
    return None


class MotorFit:
    """Least squares of dtheta = K1 U - Tm domega + c dt over the samples added."""

    def __init__(self, model: MotorParameters, settings: LearningSettings) -> None:
        self.prior = model
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the model is the configured one again."""
        # the normal equations' sums for x = (U, -domega, dt), y = dtheta: the symmetric
        # x x' as six scalars (plain floats: this runs every control period)
        self._xx = [0.0] * 6  # 00, 01, 02, 11, 12, 22
        self._xy = [0.0] * 3
        self._yy = 0.0
        self.samples = 0
        self.model = self.prior
        self.confirmed = False  # the last refit was precise and inside the bound

    def add(self, dtheta: float, domega: float, integral: float, dt: float) -> None:
        """One interval between feedback samples; refits the model when it is precise."""
        x0, x1, x2 = integral, -domega, dt
        xx, xy = self._xx, self._xy
        xx[0] += x0 * x0
        xx[1] += x0 * x1
        xx[2] += x0 * x2
        xx[3] += x1 * x1
        xx[4] += x1 * x2
        xx[5] += x2 * x2
        xy[0] += x0 * dtheta
        xy[1] += x1 * dtheta
        xy[2] += x2 * dtheta
        self._yy += dtheta * dtheta
        self.samples += 1
        if self.samples >= MIN_SAMPLES:
            self._refit()

    def _refit(self) -> None:
        a, b, c, d, e, f = self._xx
        # the inverse of [[a b c] [b d e] [c e f]] from its cofactors
        c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
        det = a * c00 + b * c01 + c * c02
        if not (a * d * f > 0.0 and abs(det) > 1e-12 * a * d * f):
            return  # the regressors are (numerically) dependent: not excited yet
        c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
        y0, y1, y2 = self._xy
        gain = (c00 * y0 + c01 * y1 + c02 * y2) / det
        time_constant = (c01 * y0 + c11 * y1 + c12 * y2) / det
        offset = (c02 * y0 + c12 * y1 + c22 * y2) / det
        if not (gain > 0.0 and time_constant > 0.0):
            return
        # residual sum of squares = yy - x . xy at the least-squares solution
        residual = max(self._yy - gain * y0 - time_constant * y1 - offset * y2, 0.0)
        variance = residual / (self.samples - 3)
        limit = self.settings.precision
        if variance * c00 / det > (limit * gain) ** 2 or \
                variance * c11 / det > (limit * time_constant) ** 2:
            self.confirmed = False  # the samples no longer agree on one motor
            return
        prior = self.prior
        if abs(gain / prior.gain - 1.0) <= limit and \
                abs(time_constant / prior.time_constant - 1.0) <= limit:
            self.model, self.confirmed = prior, True  # as configured, within what it can tell
            return
        bound = self.settings.bound
        self.model = replace(prior, gain=_clip(gain, prior.gain, bound),
                             time_constant=_clip(time_constant, prior.time_constant, bound))
        self.confirmed = self.model.gain == gain and self.model.time_constant == time_constant


def _clip(value: float, nominal: float, bound: float) -> float:
    return min(max(value, nominal * (1.0 - bound)), nominal * (1.0 + bound))


class Fade:
    """An offset of the reference, faded to zero by the move's end: the start's offset from
    the measured position (control.start_fade), or the tracking error left when the fit
    takes over.

    Taken into the reference at t0 with its rate, it goes to rest at t1 along a quintic
    (position, velocity and acceleration zero at t1, no step in acceleration at t0), so
    the PID does not have to correct it with its own, broadband, dynamics: a slow quintic
    carries no energy into the mode's band.
    """

    def __init__(self, t0: float, t1: float, offset: float, rate: float) -> None:
        self.t0, self.width = t0, t1 - t0
        # p(s) = offset + v s + a s^3 + b s^4 + c s^5, s = (t - t0) / width
        v = rate * self.width
        h, g = -offset - v, -v
        self._c = (offset, v, 10.0 * h - 4.0 * g, -15.0 * h + 7.0 * g, 6.0 * h - 3.0 * g)

    def state_at(self, t: float) -> tuple[float, float, float]:
        """Offset (rad), its velocity and acceleration at t (s from the move's start)."""
        s = (t - self.t0) / self.width if self.width > 0.0 else 1.0
        if s >= 1.0:
            return 0.0, 0.0, 0.0
        p, v, a, b, c = self._c
        w = self.width
        return (p + s * (v + s * s * (a + s * (b + s * c))),
                (v + s * s * (3.0 * a + s * (4.0 * b + s * 5.0 * c))) / w,
                s * (6.0 * a + s * (12.0 * b + s * 20.0 * c)) / (w * w))

"""The rest-to-rest profile of section II: quintic acceleration (eq. 10), linear
cruise (eq. 11, 17) and quintic deceleration (eq. 12) phases.

Everything here is pure numpy and knows nothing of ROS. A profile is fixed by
theta0, theta3, t3 and the free parameters t1, theta1, t2 and the cruise
velocity a11; theta2 = theta1 + a11 (t2 - t1) follows from eq. 17. Using a11
instead of theta2 keeps the profile defined when t1 == t2 (no cruise phase).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from cover_planner.motor import MotorParameters
from cover_planner.phase import motion_coefficients, one_signed_acceleration, peak_of, \
    phase_peaks

#: derivative orders sampled by Profile.sample
ORDERS = ('position', 'velocity', 'acceleration', 'jerk')
#: builtin_interfaces/Duration counts whole nanoseconds
TIME_RESOLUTION = 1e-9


def on_time_grid(t: float) -> float:
    """t rounded to whole nanoseconds.

    The planned families put their phase boundaries on this grid, so that the
    profile a trajectory message carries is exactly the one planned: the jerk
    jumps at t1, t2 and t3, and a boundary moved by rounding would shift the
    acceleration there by jerk * rounding.
    """
    return round(t / TIME_RESOLUTION) * TIME_RESOLUTION


def mirrored_phase_end(width: float, t3: float) -> float:
    """t1 of two mirror-image phases of this width in t3: t3 / 2 where they meet (the jerk
    is continuous there, so no grid), else on the nanosecond grid and at most t3 / 2, so
    that t1 <= t2. 0 where the width rounds to no nanosecond: no such profile."""
    if width >= 0.5 * t3:
        return 0.5 * t3
    return min(on_time_grid(width), math.floor(0.5 * t3 / TIME_RESOLUTION) * TIME_RESOLUTION)


def quintic_hermite(p0, v0, a0, p1, v1, a1, h):
    """Coefficients (ascending, local time 0..h) of the quintic through two states.

    Solves the 6x6 system of eq. 16 in closed form; broadcasts over arrays, so
    the last axis of the result holds a0..a5 of each segment.
    """
    p0, v0, a0, p1, v1, a1, h = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1, h)))
    delta = p1 - p0
    c3 = (20.0 * delta - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
    c4 = (-30.0 * delta + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (
        2.0 * h**4)
    c5 = (12.0 * delta - 6.0 * (v1 + v0) * h - (a0 - a1) * h**2) / (2.0 * h**5)
    return np.stack([p0, v0, 0.5 * a0, c3, c4, c5], axis=-1)


def polynomial_derivatives(coeffs: np.ndarray, count: int = 4) -> np.ndarray:
    """Stack of coefficient arrays of orders 0..count-1 along a new first axis."""
    out = np.zeros((count,) + coeffs.shape)
    out[0] = coeffs
    degree = coeffs.shape[-1]
    for order in range(1, count):
        out[order, ..., :degree - 1] = out[order - 1, ..., 1:] * np.arange(1, degree)
    return out


def horner(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Evaluate polynomials (ascending coefficients on the last axis) at tau."""
    result = np.zeros(np.shape(tau))
    for k in range(coeffs.shape[-1] - 1, -1, -1):
        result = result * tau + coeffs[..., k]
    return result


def peak_abs(coeffs: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Largest |p(tau)| over 0 <= tau <= width of each piece, from the roots of p'.

    coeffs has shape (..., pieces, degree + 1), degree <= 4 once trailing zeros
    are dropped, and the result the leading shape. The candidates are the piece
    ends and the real roots of p' inside each piece, found in closed form in the
    normalised time s = tau / width, where the coefficients are well scaled.
    """
    degree = coeffs.shape[-1]
    normalised = coeffs * widths[:, None] ** np.arange(degree)
    flat = normalised.reshape(-1, degree).tolist()
    per_piece = np.array([peak_of(row) for row in flat])
    return per_piece.reshape(normalised.shape[:-2] + (-1,)).max(axis=-1)


class NonFiniteProfile(ValueError, ArithmeticError):
    """Profile parameters that are not finite: a bad value to a caller that gave them, an
    overflow to plan() that computed them (PlanStatus.OVERFLOW)."""


class Samples(NamedTuple):
    """Position (rad), velocity (rad/s), acceleration (rad/s^2) and jerk (rad/s^3)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


class Peaks(NamedTuple):
    """Largest magnitudes along a profile, SI units."""

    velocity: float
    acceleration: float
    jerk: float
    voltage: float
    torque: float


@dataclass(frozen=True)
class Profile:
    """One accel/cruise/decel profile; times are relative to its start (t0 = 0)."""

    theta0: float
    theta3: float
    t1: float
    theta1: float
    t2: float
    cruise_velocity: float
    t3: float

    def __post_init__(self) -> None:
        values = (self.theta0, self.theta3, self.t1, self.theta1, self.t2,
                  self.cruise_velocity, self.t3)
        # a sum of finite values can overflow, but one of them inf or nan makes it so
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            raise NonFiniteProfile(f'profile parameters must be finite, got {values!r}')
        if not 0.0 < self.t1 <= self.t2 < self.t3:
            raise ValueError(
                f'need 0 < t1 <= t2 < t3, got t1={self.t1!r}, t2={self.t2!r}, t3={self.t3!r}')

    @cached_property
    def _derivatives(self) -> np.ndarray:
        """(4, 3, 6) coefficients of orders 0..3 of each phase, built on first use."""
        v = self.cruise_velocity
        accel, decel = quintic_hermite((self.theta0, self.theta2), (0.0, v), 0.0,
                                       (self.theta1, self.theta3), (v, 0.0), 0.0,
                                       (self.t1, self.t3 - self.t2))
        cruise = np.array([self.theta1, v, 0.0, 0.0, 0.0, 0.0])
        return polynomial_derivatives(np.stack([accel, cruise, decel]))

    @property
    def theta2(self) -> float:
        """Angle at the start of deceleration, eq. 17."""
        return self.theta1 + self.cruise_velocity * (self.t2 - self.t1)

    @property
    def boundaries(self) -> np.ndarray:
        """Phase boundary times t0, t1, t2, t3."""
        return np.array([0.0, self.t1, self.t2, self.t3])

    @property
    def widths(self) -> np.ndarray:
        """Durations of the acceleration, cruise and deceleration phases."""
        return np.diff(self.boundaries)

    def coefficients(self, order: int = 0) -> np.ndarray:
        """(3, 6) ascending coefficients of each phase's d^order theta / dt^order."""
        return self._derivatives[order]

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """d^order theta/dt^order at times t (any shape); at rest outside [0, t3]."""
        t = np.asarray(t, dtype=float)
        clipped = np.clip(t, 0.0, self.t3)
        phase = np.clip(np.searchsorted(self.boundaries, clipped, side='right') - 1, 0, 2)
        tau = clipped - self.boundaries[phase]
        value = horner(self._derivatives[order][phase], tau)
        if order > 0:
            value = np.where((t < 0.0) | (t > self.t3), 0.0, value)
        return value

    def sample(self, t) -> Samples:
        """Position, velocity, acceleration and jerk at times t."""
        return Samples(*(self.evaluate(t, order) for order in range(len(ORDERS))))

    def peaks(self, motor: MotorParameters = MotorParameters()) -> Peaks:
        """Peak |velocity|, |acceleration|, |jerk|, |voltage| and |torque|, analytically.

        The cruise phase's values are the phases' end values, so the two
        quintic phases decide every peak.
        """
        cached = self.__dict__.get('_peaks')
        if cached is not None and cached[0] == motor:
            return cached[1]
        peaks = self._exact_peaks(motor)
        self.__dict__['_peaks'] = (motor, peaks)
        return peaks

    def _exact_peaks(self, motor: MotorParameters) -> Peaks:
        """peaks, computed: every phase's exact peaks, the larger of each."""
        v = self.cruise_velocity
        decel_width = self.t3 - self.t2
        constants = (motor.gain, motor.time_constant, motor.inertia, motor.damping)
        accel_phase = (self.theta1 - self.theta0, v * self.t1, self.t1)
        decel_phase = (self.theta3 - self.theta2, v * decel_width, decel_width)
        motion = motion_coefficients(*accel_phase)
        accel = phase_peaks(*accel_phase, 1.0, *constants, motion=motion)
        # mirror-image phases (the closed-form optimum) share their motion, and so their
        # velocity, acceleration and jerk peaks
        mirrored = decel_phase == accel_phase
        if mirrored and one_signed_acceleration(motion):
            # and where velocity and acceleration share a sign, the deceleration's
            # |v - Tm a| and |f v - J a| are at most the acceleration's |v + Tm a| and
            # |f v + J a|, so the acceleration phase has every peak
            return Peaks(*accel)
        shared = dict(mirror=accel, motion=motion) if mirrored else {}
        return Peaks(*map(max, accel, phase_peaks(*decel_phase, -1.0, *constants, **shared)))


def paper_duration_floor(b: float) -> float:
    """The shortest t3 (s, on the nanosecond grid) that paper_profile has a profile in at
    this b whose points keep it: t1 = b t3 of a nanosecond at least (t3 / 2 at b = 1/2, so
    2 ns), and t3 - t1 below t3; inf where none does (b below 2^-53, the resolution of
    t3's floats)."""
    count = max(1, math.floor(0.5 / b))  # b t3 below half a nanosecond rounds to none
    for _ in range(FLOOR_TRIES):
        t3 = count * TIME_RESOLUTION
        t1 = mirrored_phase_end(b * t3, t3)
        if t1 >= TIME_RESOLUTION and t3 - t1 < t3:
            return t3
        count += 1
    return math.inf


#: the nanoseconds past 0.5 ns / b that paper_duration_floor tries (1 or 2 are needed)
FLOOR_TRIES = 3


def paper_profile(theta0: float, theta3: float, t3: float, b: float) -> Profile:
    """Section V's symmetric family: t1 = b t3, t2 = t3 - t1, theta1 = v t1 / 2
    (t1 as mirrored_phase_end puts it); ValueError where b t3 rounds to no nanosecond."""
    if not (math.isfinite(b) and 0.0 < b <= 0.5):
        raise ValueError(f'b must be in (0, 0.5], got {b!r}')
    t1 = mirrored_phase_end(b * t3, t3)
    if not (t1 > 0.0 and t3 - t1 < t3):
        raise ValueError(f'no paper profile with b = {b!r} in {t3!r} s: t1 = b t3 rounds to '
                         f'0 on the {TIME_RESOLUTION:g} s grid, or below the resolution of t3')
    velocity = (theta3 - theta0) / (t3 - t1)
    return Profile(theta0, theta3, t1, theta0 + 0.5 * velocity * t1, t3 - t1, velocity, t3)

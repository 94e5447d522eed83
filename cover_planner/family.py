"""The paper's whole four-parameter family as shapes, and the exact shortest time of a shape.

A shape fixes a profile up to the move d and the duration t3: the phase
widths accel_width = t1 / t3 and decel_width = (t3 - t2) / t3, and each quintic
phase's distance over the distance it would cover at the cruise velocity,
accel_ratio = (theta1 - theta0) / (a11 t1) and decel_ratio = (theta3 - theta2) /
(a11 (t3 - t2)). The cruise velocity then follows from the move:
a11 t3 / d = 1 / (1 - accel_width (1 - accel_ratio) - decel_width (1 - decel_ratio)).
Asymmetric shapes are members like any other.

A ratio >= 2/5 keeps the velocity >= 0 in the phase: the velocity is
v s^2 [30 ratio (1 - s)^2 - 12 + 28 s - 15 s^2] (s = t / width), whose bracket
at s = 0 is 30 ratio - 12, and which grows with the ratio. So the cover never
backs up or overshoots its target. Above 3/5 the phase's acceleration changes
sign (the velocity overshoots a11 and comes back); that is allowed: with a
voltage limit the fastest profiles use it. The search is bounded at a ratio
of 1 (a phase as long as a cruise at a11 that covers its distance).

Scaled to a move d in t3, velocity peaks scale as d / t3, acceleration as
d / t3^2, jerk as d / t3^3, and voltage and torque are y p(s) + y^2 q(s) in
y = 1 / t3 with s-polynomials p, q of the phase: so the shortest t3 within a
set of limits is a root in one variable, found here by Newton's method on the
exact peaks, with the slope from the polynomial at its argmax.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.phase import motion_coefficients, peak_of, unit_roots
from cover_planner.profile import TIME_RESOLUTION, Profile, on_time_grid

RATIO_RANGE = (0.4, 1.0)


class Shape(NamedTuple):
    """A member of the four-parameter family, for a unit move in unit time."""

    accel_width: float
    decel_width: float
    accel_ratio: float
    decel_ratio: float

    @property
    def velocity(self) -> float:
        """Cruise velocity a11 t3 / d (inf if the shape covers no distance)."""
        lost = self.accel_width * (1.0 - self.accel_ratio) + \
            self.decel_width * (1.0 - self.decel_ratio)
        return 1.0 / (1.0 - lost) if lost < 1.0 else math.inf

    def valid(self) -> bool:
        """Widths positive and within t3, ratios within RATIO_RANGE."""
        low, high = RATIO_RANGE
        return (0.0 < self.accel_width and 0.0 < self.decel_width
                and self.accel_width + self.decel_width <= 1.0
                and low <= self.accel_ratio <= high and low <= self.decel_ratio <= high)

    def profile(self, theta0: float, theta3: float, t3: float) -> Profile:
        """The member moving theta0 -> theta3 in t3, with t1 and t2 on the nanosecond
        grid (profile.on_time_grid) and theta1 from the accel ratio."""
        move = theta3 - theta0
        velocity = self.velocity * move / t3
        t1 = min(max(on_time_grid(self.accel_width * t3), TIME_RESOLUTION),
                 t3 - TIME_RESOLUTION)
        t2 = min(max(on_time_grid(t3 - self.decel_width * t3), t1), t3 - TIME_RESOLUTION)
        return Profile(theta0, theta3, t1, theta0 + self.accel_ratio * velocity * t1, t2,
                       velocity, t3)

    def scaled(self) -> tuple:
        """Per phase: (velocity, acceleration, jerk) s-coefficients of a unit move in
        unit time and the phase's sign (+1 accelerating, -1 decelerating)."""
        v = self.velocity
        return tuple((motion_coefficients(ratio * v * width, v * width, width), sign)
                     for width, ratio, sign in ((self.accel_width, self.accel_ratio, 1.0),
                                                (self.decel_width, self.decel_ratio, -1.0)))


def _peak(e1: float, e2: float, e3: float, e4: float) -> tuple[float, float]:
    """Largest |p(s)| of p = e1 s + ... + e4 s^4 on [0, 1] and the argmax s."""
    best, where = abs(e1 + e2 + e3 + e4), 1.0
    for s in unit_roots(e1, 2.0 * e2, 3.0 * e3, 4.0 * e4):
        value = abs(s * (e1 + s * (e2 + s * (e3 + s * e4))))
        if value > best:
            best, where = value, s
    return best, where


def _motor_time(phase, kv: float, ka: float, bound: float, guess: Optional[float]) -> float:
    """Least t3 with |kv velocity + sign ka acceleration| <= bound in one phase.

    In y = 1 / t3 the quantity is y p(s) + y^2 q(s). Newton's method in y, with
    the slope taken at the argmax s, from 1 / guess if given (a nearby shape's
    answer: one or two steps then), else from the smaller of the two values of
    y at which p or q alone would reach the bound.
    """
    (velocity, acceleration, _), sign = phase
    p = [kv * c for c in velocity[1:]]
    q = [sign * ka * c for c in acceleration[1:]] + [0.0]
    if guess is not None:
        y = 1.0 / guess
    else:
        y = min(bound / max(_peak(*p)[0], 1e-300),
                math.sqrt(bound / max(_peak(*q)[0], 1e-300)))
    for _ in range(60):
        coeffs = [a * y + b * y * y for a, b in zip(p, q)]
        value, s = _peak(*coeffs)
        powers = (s, s * s, s ** 3, s ** 4)
        signed = math.copysign(1.0, sum(c * w for c, w in zip(coeffs, powers)))
        slope = signed * sum((a + 2.0 * b * y) * w for a, b, w in zip(p, q, powers))
        if slope <= 0.0:
            y *= 0.5 if value > bound else 2.0
            continue
        step = (bound - value) / slope
        y = max(y + step, 0.5 * y)
        if abs(step) <= 1e-14 * y:
            break
    return 1.0 / y


def phase_times(shape: Shape, distance: float, limits: Limits, motor: MotorParameters,
                guesses: Optional[list] = None) -> list:
    """Least t3 at which each phase, moving |distance| in the shape, meets each limit:
    [accel phase's per limit..., decel phase's per limit...], Limits.items() order.

    guesses: the same list for a nearby shape, to start the root finding from.
    """
    times = []
    for phase in shape.scaled():
        for name, bound in limits.items():
            guess = guesses[len(times)] if guesses else None
            if name == 'voltage':
                times.append(_motor_time(phase, distance / motor.gain,
                                         distance * motor.time_constant / motor.gain, bound,
                                         guess))
            elif name == 'torque':
                times.append(_motor_time(phase, distance * motor.damping,
                                         distance * motor.inertia, bound, guess))
            else:
                order = ORDERS[name]
                times.append((distance * peak_of(phase[0][order]) / bound) ** (1.0 / (order + 1)))
    return times


def shortest_time(shape: Shape, distance: float, limits: Limits,
                  motor: MotorParameters) -> float:
    """Least t3 at which the shape, moving |distance|, meets every limit (to rounding)."""
    return max(phase_times(shape, distance, limits, motor))


#: derivative order of each kinematic limit
ORDERS = {'velocity': 0, 'acceleration': 1, 'jerk': 2}


def shape_of(profile: Profile) -> Shape:
    """The shape of a profile of the family (its inverse of Shape.profile)."""
    move, t3, v = profile.theta3 - profile.theta0, profile.t3, profile.cruise_velocity
    decel = t3 - profile.t2
    return Shape(profile.t1 / t3, decel / t3, (profile.theta1 - profile.theta0) / (v * profile.t1),
                 (profile.theta3 - profile.theta2) / (v * decel))

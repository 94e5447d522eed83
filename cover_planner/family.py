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
from cover_planner.phase import motion_coefficients, polyval, quadratic_peak, quartic_peak
from cover_planner.profile import TIME_RESOLUTION, Profile, on_time_grid

RATIO_RANGE = (0.4, 1.0)
#: above this ratio a phase's acceleration changes sign and its velocity overshoots a11
RATIO_KINK = 0.6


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

    def profile(self, theta0: float, theta3: float, t3: float) -> Profile:
        """The member moving theta0 -> theta3 in t3, with t1 and t2 on the nanosecond
        grid (profile.on_time_grid).

        Both phases keep their ratio exactly and the cruise velocity absorbs the
        rounding: a phase's peaks move ~60x faster with its ratio than with its
        width, so leaving the rounding in the decel ratio made the peaks jump by
        ~1e-6 between neighbouring nanoseconds.
        """
        # beyond 2^52 ns (52 days) t3 - 1 ns rounds to t3: the float before it instead
        last = min(t3 - TIME_RESOLUTION, math.nextafter(t3, 0.0))
        t1 = min(max(on_time_grid(self.accel_width * t3), TIME_RESOLUTION), last)
        t2 = min(max(on_time_grid(t3 - self.decel_width * t3), t1), last)
        covered = self.accel_ratio * t1 + (t2 - t1) + self.decel_ratio * (t3 - t2)
        velocity = (theta3 - theta0) / covered if covered > 0.0 else math.inf
        return Profile(theta0, theta3, t1, theta0 + self.accel_ratio * velocity * t1, t2,
                       velocity, t3)

    def phases(self) -> tuple:
        """Per phase (width, ratio, sign +1 accelerating / -1 decelerating)."""
        return ((self.accel_width, self.accel_ratio, 1.0),
                (self.decel_width, self.decel_ratio, -1.0))


def unit_motion(ratio: float):
    """(velocity, acceleration, jerk) s-coefficients of a phase of unit width ending at
    unit velocity with this ratio, and their derivatives in the ratio."""
    return motion_coefficients(ratio, 1.0, 1.0), _RATIO_DERIVATIVES


_RATIO_DERIVATIVES = motion_coefficients(1.0, 0.0, 1.0)
#: a Newton step in y this small (relative) is the last one taken
SETTLED_STEP = 1e-8


def _motor_time(g1, g2, dg1, dg2, a: float, b: float, bound: float,
                guess: Optional[float]) -> tuple[float, float, float, float]:
    """Least t with |y a g1(s) + y^2 b g2(s)| <= bound for all s, y = 1 / t, and the
    derivatives of t in a, b and the phase's ratio.

    Newton's method in y with the slope at the argmax s, from 1 / guess if given
    (a nearby shape's answer: one or two steps then), else from the smaller of the
    values at which either term alone reaches the bound. It ends with a step shorter
    than SETTLED_STEP of y, which leaves y ~1e-16 off and is not evaluated again. The
    derivatives follow by implicit differentiation at the root (the argmax moves to
    second order only).
    """
    p = [a * c for c in g1[1:]]
    q = [b * c for c in g2[1:]] + [0.0]
    if guess is not None and 0.0 < guess < math.inf:
        y = 1.0 / guess
    else:
        y = min(bound / max(quartic_peak(*p)[0], 1e-300),
                math.sqrt(bound / max(quartic_peak(*q)[0], 1e-300)))
    for _ in range(60):
        value, s, sign = quartic_peak(*(u * y + v * y * y for u, v in zip(p, q)))
        gp, gq = polyval(g1, s), polyval(g2, s)
        slope = sign * (a * gp + 2.0 * b * y * gq)
        if slope <= 0.0:
            y *= 0.5 if value > bound else 2.0
            continue
        step = (bound - value) / slope
        if abs(step) <= SETTLED_STEP * y:
            # Newton converges quadratically here: after this step y is off by ~step^2
            y += step
            break
        y = max(y + step, 0.5 * y)
    t = 1.0 / y
    # dt = -t^2 dy and dy = -dG / slope, with G = sign (y a g1 + y^2 b g2) at s
    scale = t * t / slope
    return (t, scale * sign * y * gp, scale * sign * y * y * gq,
            scale * sign * (y * a * polyval(dg1, s) + y * y * b * polyval(dg2, s)))


def phase_times(shape: Shape, distance: float, limits: Limits, motor: MotorParameters,
                guesses: Optional[list] = None, gradients: Optional[list] = None) -> list:
    """Least t3 at which each phase, moving |distance| in the shape, meets each limit:
    [accel phase's per limit..., decel phase's per limit...], Limits.items() order.

    guesses: the same list for a nearby shape, to start the root finding from (an
    entry that is not a positive number is not used).
    gradients: if given, filled with each time's derivatives in the four shape
    parameters. A phase's velocity is rho g1(s), its acceleration rho / width g2(s)
    and its jerk rho / width^2 g3(s) (units of d / t3^k), with rho = shape.velocity.
    A shape that covers no distance (rho infinite) takes infinitely long.
    """
    rho = shape.velocity
    if rho == math.inf:
        count = 2 * len(limits.items())
        if gradients is not None:
            gradients.extend([0.0] * 4 for _ in range(count))
        return [math.inf] * count
    times = []
    for index, (width, ratio, sign) in enumerate(shape.phases()):
        (g1, g2, g3), (dg1, dg2, dg3) = unit_motion(ratio)
        for name, bound in limits.items():
            guess = guesses[len(times)] if guesses else None
            if name in MOTOR_LIMITS:
                kv, ka = MOTOR_LIMITS[name](motor)
                a, b = distance * kv * rho, sign * distance * ka * rho / width
                t, d_a, d_b, d_ratio = _motor_time(g1, g2, dg1, dg2, a, b, bound, guess)
                d_rho, d_width = (d_a * a + d_b * b) / rho, -d_b * b / width
            else:
                order = ORDERS[name]
                if order == 2:
                    peak, s, peak_sign = quadratic_peak(*g3)
                    change = peak_sign * polyval(dg3, s)
                else:
                    peak, s, peak_sign = quartic_peak(*((g1, g2)[order][1:] + (0.0,) * order))
                    change = peak_sign * polyval((dg1, dg2)[order], s)
                power = 1.0 / (order + 1)
                t = (distance * rho * peak / (bound * width ** order)) ** power
                d_rho, d_width = t * power / rho, -t * power * order / width
                d_ratio = t * power * change / peak
            times.append(t)
            if gradients is not None:
                gradients.append(_shape_gradient(shape, index, rho, d_rho, d_width, d_ratio))
    return times


class PhaseTimes:
    """phase_times for one move and set of limits along a search, each root started from a
    first-order prediction: the times at the last shape evaluated plus their gradients times
    the step. Newton's method then starts about step^2 off where the last times alone are
    about step off, which saves it about one step in three (the roots are the same)."""

    def __init__(self, distance: float, limits: Limits, motor: MotorParameters) -> None:
        self._distance, self._limits, self._motor = distance, limits, motor
        self._shape: Optional[Shape] = None
        self._times: list = []
        self._gradients: list = []

    def __call__(self, shape: Shape, gradients: Optional[list] = None) -> list:
        """phase_times(shape, ...), and its gradients into the list if given."""
        guesses = self._times
        if self._shape is not None:
            step = [a - b for a, b in zip(shape, self._shape)]
            guesses = [t + sum(g * d for g, d in zip(gradient, step))
                       for t, gradient in zip(self._times, self._gradients)]
        found: list = []
        times = phase_times(shape, self._distance, self._limits, self._motor, guesses, found)
        self._shape, self._times, self._gradients = shape, times, found
        if gradients is not None:
            gradients.extend(found)
        return times


def _shape_gradient(shape: Shape, index: int, rho: float, d_rho: float, d_width: float,
                    d_ratio: float) -> list:
    """d t / d (accel_width, decel_width, accel_ratio, decel_ratio) by the chain rule
    through rho = 1 / (1 - sum width (1 - ratio))."""
    widths, ratios = (shape.accel_width, shape.decel_width), (shape.accel_ratio,
                                                              shape.decel_ratio)
    gradient = [d_rho * rho * rho * (1.0 - r) for r in ratios] + \
        [-d_rho * rho * rho * w for w in widths]
    gradient[index] += d_width
    gradient[2 + index] += d_ratio
    return gradient


def shortest_time(shape: Shape, distance: float, limits: Limits, motor: MotorParameters,
                  guesses: Optional[list] = None) -> float:
    """Least t3 at which the shape, moving |distance|, meets every limit (to rounding);
    guesses as for phase_times."""
    return max(phase_times(shape, distance, limits, motor, guesses))


#: derivative order of each kinematic limit
ORDERS = {'velocity': 0, 'acceleration': 1, 'jerk': 2}
#: the motor limits as (velocity coefficient, acceleration coefficient): eq. 24 and 21
MOTOR_LIMITS = {'voltage': lambda m: (1.0 / m.gain, m.time_constant / m.gain),
                'torque': lambda m: (m.damping, m.inertia)}


def shape_of(profile: Profile) -> Shape:
    """The shape of a profile of the family (its inverse of Shape.profile)."""
    t3, v = profile.t3, profile.cruise_velocity
    decel = t3 - profile.t2
    return Shape(profile.t1 / t3, decel / t3, (profile.theta1 - profile.theta0) / (v * profile.t1),
                 (profile.theta3 - profile.theta2) / (v * decel))

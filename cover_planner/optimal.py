"""Better than the paper: the profile of least peak acceleration, with and without limits.

Without limits the optimum has a closed form. Take the symmetric profiles
t2 = t3 - t1, theta3 - theta2 = theta1 - theta0 (shape eta = t1/t3, cruise
velocity rho * (theta3 - theta0)/t3). In the acceleration phase, with
r = a11 t1 / (theta1 - theta0), the acceleration is

    (theta1 - theta0)/t1^2 * s (1 - s) [(60 - 24 r) + (60 r - 120) s],  s = t/t1,

linear in r, so its peak g(r) is convex in r and is least where the peak's
own derivative in r vanishes: at s = 0.4, which gives r = 11/6 and
g = 2.88. For r <= 2 the peak falls as t1 grows, so no cruise phase
(eta = 1/2) is best, and the peak is 2 g / t3^2 * |theta3 - theta0| =
5.76 |move| / t3^2: 17,280 deg/s^2 for 120 deg in 0.2 s, below a single
rest-to-rest quintic (10/sqrt(3) = 5.77). Tests check numerically that no
asymmetric profile of the four-parameter family does better.

With limits (velocity, jerk, voltage, torque) the search stays in the
symmetric family (eta, rho), with 5/3 <= r <= 5/2 so that no phase reverses
its acceleration (see rho_bounds): a coarse grid and a Nelder-Mead polish on
sampled peaks locate the shape, then exact analytic peaks settle the
result, so every returned profile meets its limits exactly. Sampling costs
optimality, not safety: min-time durations come out within about 1e-6
(relative) of the symmetric family's true minimum, never below it.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy import optimize

from cover_planner.limits import Limits
from cover_planner.profile import TIME_RESOLUTION, Profile, horner, on_time_grid, polynomial_derivatives, \
    quintic_hermite
from cover_planner.motor import MotorParameters

#: a11 over the acceleration phase's mean velocity at the optimum (derivation above)
OPTIMAL_VELOCITY_RATIO = 11.0 / 6.0
#: peak |acceleration| of the optimum is this times |theta3 - theta0| / t3^2
OPTIMAL_PEAK_FACTOR = 5.76

ETA_RANGE = (0.005, 0.5)
#: r = a11 t1 / (theta1 - theta0) with no acceleration reversal in a phase
SHAPE_RATIO_RANGE = (5.0 / 3.0, 5.0 / 2.0)
GRID = 24
SAMPLES = 49
POLISH_SAMPLES = 1025


def symmetric_profile(theta0: float, theta3: float, t3: float,
                      eta: float, rho: float) -> Profile:
    """t1 = eta t3, t2 = t3 - t1, a11 = rho (theta3 - theta0) / t3, mirror-image phases.

    With a cruise phase, t1 is put on the nanosecond grid (profile.on_time_grid).
    """
    move = theta3 - theta0
    if eta >= 0.5:
        # no cruise: the jerk is continuous at t1 = t2, so t1 needs no grid
        t1 = 0.5 * t3
    else:
        t1 = min(on_time_grid(eta * t3), math.floor(0.5 * t3 / TIME_RESOLUTION) * TIME_RESOLUTION)
    velocity = rho * move / t3
    theta1 = theta0 + 0.5 * (move - velocity * (t3 - 2.0 * t1))
    return Profile(theta0, theta3, t1, theta1, t3 - t1, velocity, t3)


def optimal_profile(theta0: float, theta3: float, t3: float) -> Profile:
    """The least peak |acceleration| profile: t1 = t2 = t3/2, a11 = 11/6 (theta3-theta0)/t3."""
    return symmetric_profile(theta0, theta3, t3, 0.5, OPTIMAL_VELOCITY_RATIO)


def rho_bounds(eta):
    """Cruise speed ratios rho whose phases never reverse their acceleration.

    With r = a11 t1 / (theta1 - theta0), the bracket (60 - 24 r) + (60 r - 120) s
    stays >= 0 on 0 <= s <= 1 exactly when 5/3 <= r <= 5/2: the velocity then
    rises monotonically to a11 and the cover never backs up or overshoots.
    rho = r / (2 eta + r (1 - 2 eta)) maps r to this family's rho.
    """
    eta = np.asarray(eta, dtype=float)
    return tuple(r / (2.0 * eta + r * (1.0 - 2.0 * eta)) for r in SHAPE_RATIO_RANGE)


@functools.lru_cache(maxsize=8)
def _basis(samples: int) -> np.ndarray:
    """Derivatives 1..3 of the unit Hermite bases P (end position) and Q (end velocity)."""
    unit = np.stack([quintic_hermite(0, 0, 0, 1, 0, 0, 1), quintic_hermite(0, 0, 0, 0, 1, 0, 1)])
    s = np.linspace(0.0, 1.0, samples)
    return horner(polynomial_derivatives(unit)[1:, :, None, :], s)


@dataclass(frozen=True)
class _Shapes:
    """Sampled motion of symmetric shapes for a unit move in unit time.

    Holds the acceleration phase; the deceleration phase mirrors it with the
    acceleration's sign flipped, and the cruise equals its end point.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def of(cls, eta, rho, samples: int) -> '_Shapes':
        eta = np.asarray(eta, dtype=float)[..., None]
        rho = np.asarray(rho, dtype=float)[..., None]
        displacement = 0.5 * (1.0 - rho * (1.0 - 2.0 * eta))
        end_velocity = rho * eta
        basis = _basis(samples)
        motion = [(displacement * basis[k, 0] + end_velocity * basis[k, 1]) / eta ** (k + 1)
                  for k in range(3)]
        return cls(*motion)

    def peaks(self, distance: float, t3: float, motor: MotorParameters) -> dict[str, np.ndarray]:
        """Sampled peak magnitudes of a move of |distance| in t3."""
        vel = distance / t3 * self.velocity
        acc = distance / t3**2 * self.acceleration
        mirrored = np.concatenate([acc, -acc], axis=-1)
        both = np.concatenate([vel, vel], axis=-1)
        return {
            'velocity': np.abs(vel).max(axis=-1),
            'acceleration': np.abs(acc).max(axis=-1),
            'jerk': distance / t3**3 * np.abs(self.jerk).max(axis=-1),
            'voltage': np.abs(motor.voltage(both, mirrored)).max(axis=-1),
            'torque': np.abs(motor.torque(both, mirrored)).max(axis=-1),
        }

    def shortest_time(self, distance: float, limits: Limits,
                      motor: MotorParameters) -> np.ndarray:
        """Least t3 at which each sampled shape meets every limit."""
        vel, acc = self.velocity, self.acceleration
        both_v = np.concatenate([vel, vel], axis=-1)
        both_a = np.concatenate([acc, -acc], axis=-1)
        inverse = np.full(vel.shape[:-1], np.inf)
        for name, bound in limits.items():
            # each peak is |p x + q x^2| in x = 1/t3 (velocity: q = 0, jerk: cubic)
            if name == 'jerk':
                reach = np.cbrt(bound / (distance * np.abs(self.jerk).max(axis=-1)))
            else:
                p, q = {
                    'velocity': (both_v, 0.0 * both_a),
                    'acceleration': (0.0 * both_v, both_a),
                    'voltage': (both_v / motor.gain, motor.time_constant * both_a / motor.gain),
                    'torque': (motor.damping * both_v, motor.inertia * both_a),
                }[name]
                reach = _first_crossing(distance * p, distance * q, bound).min(axis=-1)
            inverse = np.minimum(inverse, reach)
        return 1.0 / inverse


def _first_crossing(p: np.ndarray, q: np.ndarray, bound: float) -> np.ndarray:
    """Smallest x > 0 with |p x + q x^2| = bound, elementwise (inf if never)."""
    best = np.full(np.broadcast(p, q).shape, np.inf)
    for level in (bound, -bound):
        with np.errstate(divide='ignore', invalid='ignore'):
            disc = p * p + 4.0 * q * level
            root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
            linear = np.where(p != 0.0, level / p, np.nan)
            for x in ((-p + root) / (2.0 * q), (-p - root) / (2.0 * q)):
                x = np.where(q == 0.0, linear, x)
                best = np.where((x > 0.0) & (x < best), x, best)
    return best


def _grid() -> tuple[np.ndarray, np.ndarray]:
    eta = np.linspace(*ETA_RANGE, GRID)
    lower, upper = rho_bounds(eta)
    fraction = np.linspace(0.0, 1.0, GRID)
    return (np.repeat(eta, GRID),
            (lower[:, None] + fraction[None, :] * (upper - lower)[:, None]).ravel())


def _polish(objective: Callable[[float, float], float], eta: float, rho: float) -> tuple[float, float]:
    """Nelder-Mead over (eta, fraction of the rho range) from a grid point."""
    lower, upper = (float(x) for x in rho_bounds(eta))
    start = (eta, (rho - lower) / (upper - lower) if upper > lower else 0.0)

    def unpack(x):
        e = min(max(x[0], ETA_RANGE[0]), ETA_RANGE[1])
        lo, hi = (float(v) for v in rho_bounds(e))
        return e, lo + min(max(x[1], 0.0), 1.0) * (hi - lo)

    result = optimize.minimize(lambda x: objective(*unpack(x)), start, method='Nelder-Mead',
                               options={'xatol': 1e-7, 'fatol': 1e-12, 'maxiter': 400})
    return unpack(result.x)


def fits(profile: Profile, limits: Limits, motor: MotorParameters) -> bool:
    """Whether the profile's exact peaks are all within the limits."""
    return limits.worst(profile.peaks(motor))[1] <= 1.0


def best_within_limits(theta0: float, theta3: float, t3: float, limits: Limits,
                       motor: MotorParameters) -> Optional[Profile]:
    """Least peak |acceleration| profile of duration t3 that meets every limit (an
    acceleration limit included); None if no symmetric profile does."""
    others = limits.without('acceleration')
    best = optimal_profile(theta0, theta3, t3)
    if not fits(best, others, motor):
        best = _least_acceleration(theta0, theta3, t3, others, motor)
    if best is not None and fits(best, limits, motor):
        return best
    # Near the shortest duration the feasible set is a sliver that sampled search can
    # miss: the shortest profile, slowed down to t3, meets every limit there.
    fastest = minimum_time(theta0, theta3, limits, motor)
    if fastest.t3 > t3:
        return None
    slowed = symmetric_profile(theta0, theta3, t3, fastest.t1 / fastest.t3,
                               fastest.cruise_velocity * fastest.t3 / (theta3 - theta0))
    return slowed if fits(slowed, limits, motor) else None


def _least_acceleration(theta0: float, theta3: float, t3: float, others: Limits,
                        motor: MotorParameters) -> Optional[Profile]:
    """Grid, polish and exact rho: least peak acceleration within the other limits."""
    distance = abs(theta3 - theta0)
    eta, rho = _grid()
    peaks = _Shapes.of(eta, rho, SAMPLES).peaks(distance, t3, motor)
    violation = np.max([peaks[name] / bound for name, bound in others.items()], axis=0)
    feasible = violation <= 1.0
    if not feasible.any():
        return None
    pick = int(np.argmin(np.where(feasible, peaks['acceleration'], np.inf)))

    def penalised(e, r):
        p = _Shapes.of(e, r, POLISH_SAMPLES).peaks(distance, t3, motor)
        excess = max(p[name] / bound for name, bound in others.items()) - 1.0
        return float(p['acceleration'] * (1.0 + 1e3 * max(excess, 0.0)))

    eta_best, _ = _polish(penalised, eta[pick], rho[pick])
    for eta_try in (eta_best, float(eta[pick])):
        found = _exact_rho(theta0, theta3, t3, eta_try, others, motor)
        if found is not None:
            return found
    return None


def _exact_rho(theta0, theta3, t3, eta, others: Limits, motor) -> Optional[Profile]:
    """At a fixed eta, the rho of least exact peak acceleration meeting the limits exactly.

    Every peak is convex in rho (the profile is affine in rho), so the
    constrained optimum is the unconstrained one or lies where the limits
    first bind between it and the least-violating rho.
    """
    lower, upper = (float(x) for x in rho_bounds(eta))
    make = lambda rho: symmetric_profile(theta0, theta3, t3, eta, rho)  # noqa: E731
    excess = lambda rho: others.worst(make(rho).peaks(motor))[1] - 1.0  # noqa: E731
    options = {'xatol': 1e-10 * upper}
    rho_acc = optimize.minimize_scalar(lambda r: make(r).peaks(motor).acceleration,
                                       bounds=(lower, upper), method='bounded',
                                       options=options).x
    if excess(rho_acc) <= 0.0:
        return make(rho_acc)
    rho_fit = optimize.minimize_scalar(excess, bounds=(lower, upper), method='bounded',
                                       options=options).x
    if excess(rho_fit) > 0.0:
        return None
    return make(feasible_edge(excess, rho_fit, rho_acc))


def feasible_edge(excess: Callable[[float], float], inside: float, outside: float) -> float:
    """The point nearest to outside, between the two, where excess is still <= 0.

    excess(inside) <= 0 < excess(outside). brentq finds the crossing; its root
    may sit a rounding error on the violating side, so the result steps back
    toward inside until it is feasible, and is inside itself at worst.
    """
    edge = optimize.brentq(excess, inside, outside, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    offset = abs(edge) * np.finfo(float).eps
    while excess(edge) > 0.0 and offset < abs(outside - inside):
        edge = edge + math.copysign(offset, inside - edge)
        offset *= 4.0
    return edge if excess(edge) <= 0.0 else inside


def shortest_duration(make: Callable[[float], Profile], estimate: float, limits: Limits,
                      motor: MotorParameters) -> float:
    """Least t3 at which make(t3) meets every limit exactly, searched near estimate,
    rounded up to whole nanoseconds.

    Assumes the worst peak/limit ratio falls with t3, which holds for
    rest-to-rest shapes scaled in time.
    """
    excess = lambda t3: limits.worst(make(t3).peaks(motor))[1] - 1.0  # noqa: E731
    low, high = estimate, estimate
    for _ in range(400):
        if excess(low) > 0.0:
            break
        low *= 0.9
    for _ in range(400):
        if excess(high) <= 0.0:
            break
        high *= 1.1
    if not (excess(low) > 0.0 >= excess(high)):
        raise ArithmeticError(f'no duration bracket near {estimate!r} s for {limits!r}')
    t3 = feasible_edge(excess, high, low)
    # a message's Duration counts whole nanoseconds: end on that grid, on the feasible side
    on_grid = math.ceil(t3 / TIME_RESOLUTION) * TIME_RESOLUTION
    while excess(on_grid) > 0.0:
        on_grid = on_time_grid(on_grid + TIME_RESOLUTION)
    return on_grid


def minimum_time(theta0: float, theta3: float, limits: Limits,
                 motor: MotorParameters) -> Profile:
    """Shortest symmetric profile within every limit ("open as fast as possible")."""
    if not limits:
        raise ValueError('minimum time needs at least one limit')
    distance = abs(theta3 - theta0)
    eta, rho = _grid()
    times = _Shapes.of(eta, rho, SAMPLES).shortest_time(distance, limits, motor)
    pick = int(np.argmin(times))

    def duration(e, r):
        return float(_Shapes.of(e, r, POLISH_SAMPLES).shortest_time(distance, limits, motor))

    eta_best, rho_best = _polish(duration, eta[pick], rho[pick])
    make = lambda t3: symmetric_profile(theta0, theta3, t3, eta_best, rho_best)  # noqa: E731
    return make(shortest_duration(make, duration(eta_best, rho_best), limits, motor))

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

With limits the search covers the paper's whole four-parameter family
(t1, theta1, t2, theta2 free, asymmetric allowed; family.py), as shapes that
scale with the move and the duration. Each phase's shortest time under each
limit is exact (closed form for velocity, acceleration and jerk; a Newton root
on exact peaks for voltage and torque) and has an analytic gradient, so SLSQP
finds the shape in a few dozen evaluations: fixed time minimises the acceleration
with every time within t3 (search_minimum_time, min-time's former search, minimises
the largest of those times). Min-time searches the phases' physical variables
instead, where every limit is an explicit peak (physical.py). Exact analytic
peaks settle the result, so every returned profile meets its limits exactly, and
min-time durations are rounded up to whole nanoseconds. With a voltage limit the
fastest profiles are asymmetric (the deceleration needs less voltage); with Table I's
torque too, a little (damping helps the deceleration).
"""
from __future__ import annotations

import itertools
import math
from typing import Callable, Optional

import numpy as np
from scipy import optimize

from cover_planner.family import RATIO_KINK, RATIO_RANGE, PhaseTimes, Shape, phase_times, \
    shape_of
from cover_planner.limits import Limits
from cover_planner.phase import quartic_peak
from cover_planner.phase_limits import PeakTerms, branch_gradients
from cover_planner.profile import TIME_RESOLUTION, Peaks, Profile, mirrored_phase_end, \
    on_time_grid
from cover_planner.motor import MotorParameters
from cover_planner import physical, relaxation, slsqp

#: a11 over the acceleration phase's mean velocity at the optimum (derivation above)
OPTIMAL_VELOCITY_RATIO = 11.0 / 6.0
#: peak |acceleration| of the optimum is this times |theta3 - theta0| / t3^2
OPTIMAL_PEAK_FACTOR = 5.76


#: the shortest duration whose phases, t1 and t3 - t2, are whole nanoseconds of at least
#: one: the optimum's t1 = t3 / 2 in 1 ns is 0.5 ns, which its points round away
SHORTEST_MEMBER = 2.0 * TIME_RESOLUTION


def symmetric_profile(theta0: float, theta3: float, t3: float, eta: float, rho: float,
                      kind: type = Profile) -> Profile:
    """t1 = eta t3, t2 = t3 - t1, a11 = rho (theta3 - theta0) / t3, mirror-image phases, as
    a kind of Profile.

    With a cruise phase, t1 is put on the nanosecond grid (profile.on_time_grid).
    """
    move = theta3 - theta0
    t1 = mirrored_phase_end(eta * t3, t3)
    velocity = rho * move / t3
    theta1 = theta0 + 0.5 * (move - velocity * (t3 - 2.0 * t1))
    return kind(theta0, theta3, t1, theta1, t3 - t1, velocity, t3)


#: the optimum's acceleration phase (ratio 6/11 in family.py's terms) in s = t / t1:
#: velocity over a11 (s^2, s^3, s^4) and acceleration over a11 / t1 (s, s^2, s^3), those of
#: phase.motion_coefficients at that ratio; its peak |velocity| is a11 (the acceleration
#: keeps its sign) and its peak |jerk| 64 |theta3 - theta0| / t3^3, at s = 0
OPTIMAL_VELOCITY = (48.0 / 11.0, -52.0 / 11.0, 15.0 / 11.0)
OPTIMAL_ACCELERATION = (96.0 / 11.0, -156.0 / 11.0, 60.0 / 11.0)
OPTIMAL_JERK_FACTOR = 64.0


class OptimalProfile(Profile):
    """optimal_profile's profile, whose exact peaks are in closed form: velocity a11,
    acceleration OPTIMAL_PEAK_FACTOR and jerk OPTIMAL_JERK_FACTOR times |move| / t3^k, and
    voltage and torque the peaks of the acceleration phase's quartics (mirror-image
    phases whose acceleration keeps its sign: that phase has every peak, Profile.peaks).
    The same values as Profile's own computation, to rounding, in two thirds of its time."""

    def _exact_peaks(self, motor: MotorParameters) -> Peaks:
        move, t3 = abs(self.theta3 - self.theta0), self.t3
        velocity = abs(self.cruise_velocity)
        slope = velocity / self.t1
        (v2, v3, v4), (a1, a2, a3) = OPTIMAL_VELOCITY, OPTIMAL_ACCELERATION
        peaks = []
        for kv, ka in ((velocity / motor.gain, slope * motor.time_constant / motor.gain),
                       (velocity * motor.damping, slope * motor.inertia)):
            peaks.append(quartic_peak(ka * a1, kv * v2 + ka * a2, kv * v3 + ka * a3,
                                      kv * v4)[0])
        return Peaks(velocity, OPTIMAL_PEAK_FACTOR * move / (t3 * t3),
                     OPTIMAL_JERK_FACTOR * move / (t3 * t3 * t3), *peaks)


def optimal_profile(theta0: float, theta3: float, t3: float) -> Profile:
    """The least peak |acceleration| profile: t1 = t2 = t3/2, a11 = 11/6 (theta3-theta0)/t3."""
    return symmetric_profile(theta0, theta3, t3, 0.5, OPTIMAL_VELOCITY_RATIO, OptimalProfile)


def velocity_capped(theta0: float, theta3: float, t3: float, cap: float,
                    motor: MotorParameters) -> Optional[Profile]:
    """The least peak |acceleration| profile of duration t3 whose velocity stays within cap,
    for |move| / t3 < cap < 11/6 |move| / t3, the closed-form optimum's a11 (None outside,
    or where rounding leaves it outside the cap).

    Every member's velocity reaches its a11, so a11 <= cap; a phase of ratio r and width h
    has the peak a11 c(r) / h (c: the unit phase's peak acceleration), and the phases lose
    sum (1 - r) h = t3 - |move| / a11 against cruising. So the peak is at least
    a11 sum c(r) (1 - r) / (t3 - |move| / a11) >= 2 k a11^2 / (a11 t3 - |move|), k the least
    (1 - r) c(r), at r = ACCELERATION_LIMITED_RATIO: both phases there with a11 = cap (the
    bound falls with a11 up to 2 |move| / t3) reach it, if their widths leave a cruise.
    Beyond that (cap above |move| / (r t3)) the phases meet at t3 / 2, with the ratio
    |move| / (cap t3) between 6/11 and that r: among mirror-image members the peak,
    a11 c(|move| / (a11 t3)), is convex in a11 (c is) and least at the optimum's
    11/6 |move| / t3, so a11 = cap again (that no asymmetric member does better there is
    the searches' finding, test_optimal, not a proof). Either ratio keeps the
    acceleration's sign, so the velocity peaks at a11."""
    move = theta3 - theta0
    if not abs(move) < cap * t3 < OPTIMAL_VELOCITY_RATIO * abs(move):
        return None
    width = (t3 - abs(move) / cap) / (2.0 * (1.0 - ACCELERATION_LIMITED_RATIO))
    t1 = mirrored_phase_end(width, t3)
    if t1 <= 0.0:
        return None
    for margin in VELOCITY_MARGINS:
        velocity = math.copysign(cap * (1.0 - margin), move)
        theta1 = theta0 + 0.5 * (move - velocity * (t3 - 2.0 * t1))
        profile = Profile(theta0, theta3, t1, theta1, t3 - t1, velocity, t3)
        if profile.peaks(motor).velocity <= cap:
            return profile
    return None


#: velocity_capped's a11 below the cap by these, in turn, until the exact velocity peak
#: (the end velocity, a sum of terms ~30 a11 that cancel) is within it
VELOCITY_MARGINS = (0.0, 1e-14, 1e-12)


def fits(profile: Profile, limits: Limits, motor: MotorParameters) -> bool:
    """Whether the profile's exact peaks are all within the limits."""
    return limits.worst(profile.peaks(motor))[1] <= 1.0


def best_within_limits(theta0: float, theta3: float, t3: float, limits: Limits,
                       motor: MotorParameters) -> Optional[Profile]:
    """Least peak |acceleration| profile of duration t3 that meets every limit (an
    acceleration limit included); None if no member of the family does."""
    return limited_optimum(theta0, theta3, t3, limits, motor)[0]


def limited_optimum(theta0: float, theta3: float, t3: float, limits: Limits,
                    motor: MotorParameters, extra_starts: tuple = ()
                    ) -> tuple[Optional[Profile], Optional[Profile]]:
    """best_within_limits, and the minimum-time profile if it had to be computed;
    extra_starts are shapes the search starts from too (bench_family's wider search).

    The least peak acceleration within the other limits at t3: SLSQP over the
    four shape parameters and an acceleration level, with every phase's
    acceleration below the level and every phase's shortest time under the
    other limits (family.phase_times) within t3, from the closed-form optimum
    and an anchor, a shape that meets them at t3: the first of ANCHORS that
    does, else the minimum-time shape (computed only then, or to say that t3
    is too short). A result a rounding error outside its limits is searched
    again a little inside t3, and else moves toward the anchor until its exact
    peaks fit (_best_fitted).

    A velocity cap alone (the acceleration's aside) has its answer in closed form
    (velocity_capped); the wider search (extra_starts) does not take it, so that it stays
    an oracle for it.

    The minimum-time shape is needed as a start, not only as the anchor: a search that
    computed it only for the anchor, when no result fitted, fell short near the shortest
    time (t3 1.001 x of it) by up to 1.5 % in 2 of 60 random cases (bench_family, seed 9).
    """
    others = limits.without('acceleration')
    best = optimal_profile(theta0, theta3, t3)
    if fits(best, others, motor):
        return (best if fits(best, limits, motor) else None), None
    if t3 < SHORTEST_MEMBER:
        return None, None  # no other member fits on the nanosecond grid
    capped = None if extra_starts or others.items() != [('velocity', others.velocity)] else \
        velocity_capped(theta0, theta3, t3, others.velocity, motor)
    if capped is not None:
        # the least acceleration within the cap: no member fits if it does not
        return (capped if fits(capped, limits, motor) else None), None
    make = lambda shape: shape.profile(theta0, theta3, t3)  # noqa: E731
    anchor = next((shape for shape in ANCHORS if fits(make(shape), others, motor)), None)
    fastest = None
    if anchor is None:
        fastest = _shortest(theta0, theta3, others, motor, extra_starts)
        if fastest.t3 > t3:
            return None, fastest
        anchor = shape_of(fastest)
    ranked, inside = _least_acceleration(abs(theta3 - theta0), t3, others, motor, anchor,
                                         extra_starts)
    profile = _best_fitted(ranked, inside, anchor, make, others, motor)
    if fits(profile, limits, motor) or limits.acceleration is None:
        return profile, fastest
    return _within_acceleration(theta0, theta3, t3, limits, motor, extra_starts), fastest


def _within_acceleration(theta0: float, theta3: float, t3: float, limits: Limits,
                         motor: MotorParameters, extra_starts: tuple) -> Optional[Profile]:
    """Fixed time's answer where the search's best exceeds the acceleration limit: None if
    the minimum time under every limit (the acceleration's too) exceeds t3, else the better
    of that shortest profile slowed down to t3 (within every limit, slowed_down) and the
    search started from its shape, which meets every limit at t3.

    The search's runs from shapes outside the other limits at t3 can end outside them too
    (SLSQP's iteration limit, a failed line search) and are dropped; which of them do flips
    with the last bits of the arithmetic. Once, on an AMD EPYC, 124.1 deg at 1.001 x its
    shortest time kept only a local minimum at 667 rad/s^2, above the 652 limit (the run in
    the box where the best lies ended 2.5 % outside t3), and no plan was returned where the
    run from the minimum-time shape reaches 643.7 within every limit."""
    fastest = _shortest(theta0, theta3, limits, motor, extra_starts)
    if fastest.t3 > t3:
        return None
    anchor = shape_of(fastest)
    others = limits.without('acceleration')
    ranked, inside = _least_acceleration(abs(theta3 - theta0), t3, others, motor, anchor,
                                         (anchor,))
    make = lambda shape: shape.profile(theta0, theta3, t3)  # noqa: E731
    searched = _best_fitted(ranked, inside, anchor, make, others, motor)
    return min((p for p in (searched, slowed_down(fastest, t3)) if fits(p, limits, motor)),
               key=lambda p: p.peaks(motor).acceleration, default=None)


def _shortest(theta0: float, theta3: float, limits: Limits, motor: MotorParameters,
              extra_starts: tuple) -> Profile:
    """minimum_time, the one shortest time plans are refused by; with extra_starts (a wider
    search, test_family's and bench_family's oracle) the shape search from them too."""
    if extra_starts:
        return search_minimum_time(theta0, theta3, limits, motor, extra_starts)
    return minimum_time(theta0, theta3, limits, motor)


def _best_fitted(ranked: list, inside: Callable[[Shape, float], Shape], anchor: Shape,
                 make: Callable[[Shape], Profile], limits: Limits,
                 motor: MotorParameters) -> Profile:
    """The least peak acceleration of the (level, shape) pairs' profiles, in order of level
    until the next cannot beat the best by more than RESOLVED_LOSS: make(shape) where it
    fits the limits, else make(inside(shape, margin)) for the first of RESOLVED_MARGINS
    that fits, else make(shape) moved toward the anchor until it fits (_fitted).

    A result a rounding error outside its limits can lie where the way to the anchor climbs
    steeply: such fits cost 0.5-11 % more acceleration, or passed the acceleration limit,
    at 1.001 x the shortest time (bench_family seeds 4, 7, 8 and 9)."""
    best, least = None, math.inf
    for level, shape in ranked:
        if level >= least * (1.0 - RESOLVED_LOSS):
            break
        tries = itertools.chain((shape,), (inside(shape, margin) for margin in RESOLVED_MARGINS))
        profile = next((tried for tried in map(make, tries) if fits(tried, limits, motor)),
                       None) or _fitted(shape, anchor, make, limits, motor)
        unit = profile.peaks(motor).acceleration * profile.t3 ** 2 / \
            abs(profile.theta3 - profile.theta0)
        if unit < least:
            best, least = profile, unit
    return best


def _least_acceleration(distance: float, t3: float, limits: Limits, motor: MotorParameters,
                        anchor: Shape, extra_starts: tuple
                        ) -> tuple[list, Callable[[Shape, float], Shape]]:
    """(peak acceleration of a unit move in unit time, shape) of the anchor (which is
    within t3) and of what SLSQP finds from the closed-form optimum, the anchor and
    extra_starts with every phase's shortest time under the limits within t3 (to the
    solver's tolerance), least first; and the SLSQP run that moves a shape to the best
    within t3 (1 - margin)."""
    times = PhaseTimes(distance, limits, motor)
    within = lambda margin: _acceleration_constraints(times, t3 * (1.0 - margin), motor)  # noqa

    levels: dict = {}

    def level(shape: Shape) -> float:
        # asked twice of most candidates (the best, then the ranking): computed once
        if shape not in levels:
            # within the solver's tolerance: limited_optimum's _best_fitted settles the
            # last digits
            inside = max(times(shape)) <= t3 * (1.0 + 1e-9)
            levels[shape] = max(_unit_accelerations(shape)) if inside else math.inf
        return levels[shape]

    start_level = lambda start: max(_unit_accelerations(start)) / OPTIMAL_PEAK_FACTOR  # noqa: E731
    # the search aims a little inside t3, so that its result's exact peaks fit
    constraints = within(SEARCH_MARGIN)
    candidates = [anchor] + _searched(
        constraints, (OPTIMAL_SHAPE, anchor, *extra_starts), start_level)
    # as in search_minimum_time, SLSQP can stop early; run again from the best, with a fresh
    # Hessian (8e-4 short once, bench_family seed 8 at 1.01 x the shortest time)
    best = min(candidates, key=level)
    candidates.append(_slsqp(constraints, best, start_level(best), _box_of(best)))
    ranked = sorted((level(shape), index, shape) for index, shape in enumerate(candidates))
    return ([(value, shape) for value, _, shape in ranked if value < math.inf],
            lambda shape, margin: _slsqp(within(margin), shape, start_level(shape),
                                         _box_of(shape)))


def _acceleration_constraints(times: PhaseTimes, target: float, motor: MotorParameters
                              ) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Fixed time's SLSQP constraints at x = (shape, level): every phase's peak acceleration
    (of a unit move in unit time, over OPTIMAL_PEAK_FACTOR) at most the level, every phase's
    shortest time under the limits (times) within target, and their Jacobian."""
    def constraints(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        shape = _evaluated_shape(x)
        gradients: list = []
        accelerations = [t * t for t in phase_times(shape, 1.0, UNIT_ACCELERATION, motor,
                                                    gradients=gradients)]
        rows = [[-2.0 * math.sqrt(a) * g / OPTIMAL_PEAK_FACTOR for g in gradient] + [1.0]
                for a, gradient in zip(accelerations, gradients)]
        gradients = []
        last = times(shape, gradients)
        rows += [[-g / target for g in gradient] + [0.0] for gradient in gradients]
        values = [x[4] - a / OPTIMAL_PEAK_FACTOR for a in accelerations] + \
            [1.0 - t / target for t in last]
        return _with_width_sum(x, values, rows)
    return constraints


def slowed_down(profile: Profile, t3: float) -> Profile:
    """profile run k = t3 / profile.t3 >= 1 times slower (boundaries on the nanosecond grid):
    velocity falls by k, acceleration by k^2, jerk by k^3, voltage and torque with them, so a
    profile within limits stays within them."""
    k = t3 / profile.t3
    return Profile(profile.theta0, profile.theta3, on_time_grid(profile.t1 * k), profile.theta1,
                   on_time_grid(profile.t2 * k), profile.cruise_velocity / k, t3)


def _unit_accelerations(shape: Shape) -> list:
    """Peak |acceleration| of each phase for a unit move in unit time."""
    return [t * t for t in phase_times(shape, 1.0, UNIT_ACCELERATION, MotorParameters())]


def _evaluated_shape(x: np.ndarray) -> Shape:
    """The shape at SLSQP's point x[:4], its widths scaled down to a sum of 1 if they
    exceed it: SLSQP steps across its linear constraint at times, and a shape wider than
    its duration covers no distance (infinite times); the constraint brings it back."""
    widths = float(x[0]) + float(x[1])
    scale = 1.0 / widths if widths > 1.0 else 1.0
    return Shape(float(x[0]) * scale, float(x[1]) * scale, float(x[2]), float(x[3]))


def _with_width_sum(x: np.ndarray, values: list, rows: list) -> tuple[np.ndarray, np.ndarray]:
    """Append the constraint accel_width + decel_width <= 1 to values and Jacobian rows."""
    return (np.array(values + [1.0 - x[0] - x[1]]),
            np.array(rows + [[-1.0, -1.0, 0.0, 0.0, 0.0]]))


def _fitted(shape: Shape, anchor: Shape, make: Callable[[Shape], Profile], limits: Limits,
            motor: MotorParameters) -> Profile:
    """make(shape), or if its exact peaks exceed the limits, make of the point toward anchor
    (whose profile fits) nearest to shape where they fit.

    SLSQP leaves its result a rounding error outside (the blend that fits is ~5e-9 of the
    way): the crossing's linear estimate, doubled until it fits, is then as good as the
    exact one (feasible_edge, 30 evaluations of the peaks), which is kept for a blend of
    more than REFINED_BLEND.
    """
    blend = lambda w: Shape(*(a + w * (b - a) for a, b in zip(shape, anchor)))  # noqa: E731
    excess = lambda w: limits.worst(make(blend(w)).peaks(motor))[1] - 1.0  # noqa: E731
    at_shape = excess(0.0)
    if at_shape <= 0.0:
        return make(shape)
    outside, weight = 0.0, at_shape / (at_shape - excess(1.0))
    while excess(weight) > 0.0:
        outside, weight = weight, min(2.0 * weight, 1.0)
    if weight > REFINED_BLEND:
        weight = feasible_edge(excess, weight, outside)
    return make(blend(weight))


#: fixed time with limits searches for shapes within t3 (1 - SEARCH_MARGIN): SLSQP's result
#: is then inside t3 by more than its rounding (6e-10), where it sat a rounding error
#: outside, and the way to the anchor can first climb at a kink (9 % more acceleration
#: once). It costs 4e-9 of the peak acceleration, and a binding limit binds to 2e-9.
SEARCH_MARGIN = 2e-9
#: a fixed-time result whose exact peaks do not fit is searched again within t3 (1 - margin),
#: each margin in turn until the result's exact peaks fit. The nanosecond grid
#: moves a phase 24 ms wide by 4e-8 of its width, and its jerk peak by 1.2e-7: a fit can
#: need 1e-7, and cost 1e-5 of the peak acceleration (bench_family seed 7 at 1.001 x)
RESOLVED_MARGINS = (1e-8, 1e-7, 1e-6)
#: results that cannot beat the best so far by this are not searched again
RESOLVED_LOSS = 1e-6
#: a blend toward the anchor above this is refined to the exact crossing (below it, the
#: shape moves by less than 1e-6 of the way and its peak acceleration by less than that)
REFINED_BLEND = 1e-6


def _slsqp(constraints: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
           start: Shape, level: float, box: tuple = (RATIO_RANGE, RATIO_RANGE)) -> Shape:
    """Least level x[4] over shapes x[:4] with constraints(x)[0] >= 0 (SLSQP), from start;
    constraints(x)[1] is their Jacobian, box the (accel, decel) ratio ranges."""
    bounds = [(1e-3, 1.0), (1e-3, 1.0), *box, (0.0, None)]
    memo: dict = {}

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = constraints(x)
        return memo[key]

    levels: list = []

    def stalled(x: np.ndarray, level: float) -> bool:
        # at a kink of the phase times SLSQP can creep on for 40 iterations and more by
        # less than rounding: stop it once feasible and STALLED iterations gained nothing
        levels.append(float(level))
        return len(levels) > STALLED and \
            levels[-STALLED - 1] - levels[-1] <= 1e-13 * abs(levels[-1]) and \
            float(evaluate(x)[0].min()) >= -1e-13

    found = slsqp.minimize(lambda x: x[4], lambda x: _LEVEL_GRADIENT, evaluate,
                           np.array([*start, level]), bounds, 1e-10, 60, stop=stalled)
    if not np.all(np.isfinite(found)):
        return start
    x = np.clip(found[:4], [b[0] for b in bounds[:4]], [b[1] for b in bounds[:4]])
    return Shape(*(float(v) for v in x))


_LEVEL_GRADIENT = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
#: SLSQP iterations without progress after which a feasible search ends
STALLED = 6

#: A unit phase's acceleration has the slope 60 (ratio - 3/5) where it reaches 0 at the
#: cruise end, so above 3/5 the velocity overshoots a11. Any peak that involves the
#: velocity (velocity, voltage, torque) then moves from inside the phase to its end, and
#: the phase's shortest time has a kink in the ratio at 3/5, on which SLSQP stalls (0.1-2 %
#: short of the best in 1 random case in 10). The searches run in each box it splits the
#: two ratios into, where the kink (family.RATIO_KINK) is a bound.
_RATIO_HALVES = ((RATIO_RANGE[0], RATIO_KINK), (RATIO_KINK, RATIO_RANGE[1]))
RATIO_BOXES = tuple((accel, decel) for accel in _RATIO_HALVES for decel in _RATIO_HALVES)


def _box_of(shape: Shape) -> tuple:
    """The ratio box (RATIO_BOXES) the shape is in, the lower one at the kink."""
    return tuple(_RATIO_HALVES[int(ratio > RATIO_KINK)]
                 for ratio in (shape.accel_ratio, shape.decel_ratio))


def _searched(constraints: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
              starts: tuple, level: Callable[[Shape], float]) -> list:
    """The SLSQP result from each start, moved into each ratio box (RATIO_BOXES), and from
    each of OWN_BOX_STARTS in the box it lies in."""
    found = []
    for box in RATIO_BOXES:
        (accel_low, accel_high), (decel_low, decel_high) = box
        moved = [start._replace(accel_ratio=min(max(start.accel_ratio, accel_low), accel_high),
                                decel_ratio=min(max(start.decel_ratio, decel_low), decel_high))
                 for start in starts]
        moved += [start for start in OWN_BOX_STARTS if _box_of(start) == box]
        found += [_slsqp(constraints, start, level(start), box)
                  for start in dict.fromkeys(moved)]
    return found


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
                      motor: MotorParameters, least: float = SHORTEST_MEMBER) -> float:
    """Least t3 at which make(t3) meets every limit exactly, searched near estimate,
    rounded up to whole nanoseconds, and no shorter than least (s), the shortest t3 that
    make's phases fit on the nanosecond grid in.

    Assumes the worst peak/limit ratio falls with t3, which holds for
    rest-to-rest shapes scaled in time.
    """
    excess = lambda t3: limits.worst(make(t3).peaks(motor))[1] - 1.0  # noqa: E731
    least = math.ceil(least / TIME_RESOLUTION) * TIME_RESOLUTION
    on_grid = max(math.ceil(estimate / TIME_RESOLUTION) * TIME_RESOLUTION, least)
    if excess(on_grid) <= 0.0 and (on_grid == least or excess(on_grid - TIME_RESOLUTION) > 0.0):
        return on_grid
    low, high = max(estimate, least), max(estimate, least)
    for _ in range(400):
        if excess(low) > 0.0:
            break
        if low == least:
            return least  # within every limit at the shortest duration the grid holds
        low = max(0.9 * low, least)
    for _ in range(400):
        if excess(high) <= 0.0:
            break
        high *= 1.1
    if not (excess(low) > 0.0 >= excess(high)):
        raise ArithmeticError(f'no duration bracket near {estimate!r} s for {limits!r}')
    t3 = feasible_edge(excess, high, low)
    # a message's Duration counts whole nanoseconds: end on that grid, on the feasible side
    on_grid = math.ceil(t3 / TIME_RESOLUTION) * TIME_RESOLUTION
    for _ in range(GRID_STEPS):
        if excess(on_grid) <= 0.0:
            return on_grid
        # near 2^53 ns, t3 + 1 ns on the grid rounds back to t3's float: the next float then
        on_grid = max(on_time_grid(on_grid + TIME_RESOLUTION), math.nextafter(on_grid, math.inf))
    raise ArithmeticError(f'no duration within {GRID_STEPS} ns above {t3!r} s meets {limits!r}')


#: nanoseconds shortest_duration steps up from the edge it found before it gives up (it ends
#: in one or two; at 7.1e6 s, where a nanosecond's step rounded back, it looped for ever)
GRID_STEPS = 1000


def minimum_time(theta0: float, theta3: float, limits: Limits,
                 motor: MotorParameters) -> Profile:
    """Shortest profile of the four-parameter family within every limit ("open as fast as
    possible"): the shortest under the acceleration or the torque limit alone where it
    meets the others (decided_by_one, no search), else physical_minimum_time's search."""
    if not limits:
        raise ValueError('minimum time needs at least one limit')
    return decided_by_one(theta0, theta3, limits, motor) or \
        physical_minimum_time(theta0, theta3, limits, motor)


def physical_minimum_time(theta0: float, theta3: float, limits: Limits,
                          motor: MotorParameters) -> Profile:
    """minimum_time's search: physical.fastest from MIN_TIME_STARTS, JERK_LIMITED_SHAPE
    where a jerk limit is set and LONG_DECELERATION_SHAPE where a voltage limit is (every
    limit an explicit peak of one phase, SLSQP in the phases' physical variables), then
    the exact shortest time of its shape on the nanosecond grid (shortest_duration)."""
    starts = MIN_TIME_STARTS + (JERK_LIMITED_SHAPE,) * (limits.jerk is not None) + \
        (LONG_DECELERATION_SHAPE,) * (limits.voltage is not None)
    shape, estimate = physical.fastest(physical.problem(theta3 - theta0, limits, motor), starts)
    make = lambda t3: shape.profile(theta0, theta3, t3)  # noqa: E731
    return make(shortest_duration(make, estimate, limits, motor))


def decided_by_one(theta0: float, theta3: float, limits: Limits,
                   motor: MotorParameters) -> Optional[Profile]:
    """The shortest profile under the acceleration limit alone, or under the torque limit
    alone, or under the torque and the velocity limit, where it meets every other limit:
    then it is the answer (relaxation.py). None where none of them is set, or none
    decides: another limit binds, or the torque's Newton does not settle on its checks."""
    for relaxed, make, estimate in _relaxations(theta0, theta3, limits, motor):
        alone = shortest_duration(make, estimate, relaxed, motor)
        # the shape reaches the duration found (no other branch of its peaks binds first)
        if alone <= estimate * (1.0 + 1e-9) + 3.0 * TIME_RESOLUTION and \
                fits(make(alone), limits, motor):
            return make(alone)
    return None


def _relaxations(theta0: float, theta3: float, limits: Limits, motor: MotorParameters):
    """decided_by_one's candidates, cheapest first: (the limits relaxed to, make(t3) of
    the shape, the duration it has under them)."""
    distance = abs(theta3 - theta0)
    if limits.acceleration is not None:
        yield (Limits(acceleration=limits.acceleration),
               _remembered(lambda t3: optimal_profile(theta0, theta3, t3)),
               math.sqrt(OPTIMAL_PEAK_FACTOR * distance / limits.acceleration))
    torque = limits.torque
    if torque is None:
        return
    t3 = math.sqrt(OPTIMAL_PEAK_FACTOR * distance * motor.inertia / torque)
    starts = [(Limits(torque=torque), OPTIMAL_SHAPE, t3, None)]
    if limits.velocity is not None:
        # both phases at the acceleration-bound ratio, a11 at the cap (velocity_capped's
        # argument, under J a <= torque): the start where the cap binds as well
        cap, ratio = limits.velocity, ACCELERATION_LIMITED_RATIO
        width = motor.inertia * cap * ACCELERATION_LIMITED_PEAK / torque
        duration = distance / cap + 2.0 * (1.0 - ratio) * width
        if distance / cap > 2.0 * ratio * width:
            starts.append((Limits(velocity=cap, torque=torque),
                           Shape(width / duration, width / duration, ratio, ratio), duration,
                           cap))
    for relaxed, shape, t3, cap in starts:
        if t3 < SHORTEST_MEMBER:
            continue  # faster than the grid holds a cruise: the search rounds it up
        others = Limits(**{name: value for name, value in limits.items()
                           if getattr(relaxed, name) is None})
        # the optimum's peaks come in closed form: a fifth of the general ones' time
        start = optimal_profile(theta0, theta3, t3) if shape is OPTIMAL_SHAPE else \
            shape.profile(theta0, theta3, t3)
        if others and others.worst(start.peaks(motor))[1] > 1.0 + RELAXED_REACH:
            continue  # Newton's answer, a few % from its start, would not fit either
        found = relaxation.torque_limited_shape(distance, torque, motor, shape, t3, cap)
        if found is not None:
            yield (relaxed, _remembered(lambda t3, shape=found[0]:
                                        shape.profile(theta0, theta3, t3)), found[1])


def _unit_peak(ratio: float) -> float:
    """Peak |acceleration| of a phase of unit width ending at unit velocity, at a ratio."""
    return max(branch_gradients(UNIT_ACCELERATION_TERMS, 1.0, ratio).values())[0]


#: decided_by_one does not try the torque's Newton where its start, the acceleration-bound
#: optimum, exceeds another limit by more than this (Table I at 9 V: by 47 %)
RELAXED_REACH = 0.1


def _remembered(make: Callable[[float], Profile]) -> Callable[[float], Profile]:
    """make, returning the same profile (and so its computed peaks) for a duration asked
    for before: shortest_duration's answer is one it tried."""
    made: dict = {}

    def remembered(t3: float) -> Profile:
        if t3 not in made:
            made[t3] = make(t3)
        return made[t3]
    return remembered


def search_minimum_time(theta0: float, theta3: float, limits: Limits,
                        motor: MotorParameters, extra_starts: tuple = ()) -> Profile:
    """The shape search minimum_time replaced, kept as its oracle (test_family,
    bench_family, bench_physical) and for fixed time's wider search (extra_starts): the
    shortest profile of the four-parameter family within every limit; extra_starts are
    shapes the search starts from too.

    SLSQP over the four shape parameters and a duration that every phase's
    shortest time under every limit (family.phase_times) stays below, from the
    closed-form optimum and an asymmetric start in each ratio box (RATIO_BOXES),
    and once more from the best result; the exact shortest time of the best
    shape on the nanosecond grid is the answer.
    """
    if not limits:
        raise ValueError('minimum time needs at least one limit')
    times = PhaseTimes(abs(theta3 - theta0), limits, motor)
    durations: dict = {}

    def duration(shape: Shape) -> float:
        # a shape is asked for more than once (the scale, a start's level, the choice of
        # the best)
        if shape not in durations:
            durations[shape] = max(times(shape))
        return durations[shape]

    scale = duration(OPTIMAL_SHAPE)

    def constraints(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gradients: list = []
        last = times(_evaluated_shape(x), gradients)
        rows = [[-g / scale for g in gradient] + [1.0] for gradient in gradients]
        return _with_width_sum(x, [x[4] - t / scale for t in last], rows)

    starts = (OPTIMAL_SHAPE, ASYMMETRIC_SHAPE, *extra_starts)
    best = min([*starts, *_searched(constraints, starts, lambda s: duration(s) / scale)],
               key=duration)
    # SLSQP can stop early where a phase's peak changes its argmax (1e-5 short in 2 random
    # cases in 300); run again from there, with a fresh Hessian, it reaches the minimum
    again = _slsqp(constraints, best, duration(best) / scale, _box_of(best))
    best = min(best, again, key=duration)
    make = lambda t3: best.profile(theta0, theta3, t3)  # noqa: E731
    return make(shortest_duration(make, duration(best), limits, motor))


#: the closed-form optimum as a shape, and one with a cruise phase: the search's starts
OPTIMAL_SHAPE = Shape(0.5, 0.5, 1.0 / OPTIMAL_VELOCITY_RATIO, 1.0 / OPTIMAL_VELOCITY_RATIO)
#: peak |acceleration| of a unit move in unit time is the square of its time at this limit
UNIT_ACCELERATION = Limits(acceleration=1.0)
#: the acceleration's (alpha, beta, gamma) on a phase (phase_limits.limit_terms)
UNIT_ACCELERATION_TERMS = PeakTerms(0.0, 1.0, 0.0)
#: a shorter deceleration phase that overshoots a11 a little: where voltage binds
ASYMMETRIC_SHAPE = Shape(0.35, 0.45, 0.6, 0.7)
#: short phases and a long cruise: where a velocity or voltage limit binds long before the
#: others, the best shapes lie there, a local minimum apart (without it the search fell 0.5 %
#: short in min-time and 3.1 % in fixed time, bench_family seed 8 at 1.01 x)
NARROW_SHAPE = Shape(0.15, 0.15, 0.6, 0.6)
#: fixed time's anchors before the minimum-time shape: where one meets the limits at t3,
#: the minimum time is not computed
ANCHORS = (ASYMMETRIC_SHAPE, NARROW_SHAPE)
#: (1 - ratio) times a unit phase's peak acceleration, the time a phase under an acceleration
#: limit loses against cruising, is least at this ratio; with a torque limit the least time
#: has both phases near it, a local minimum apart from the one at the kink (RATIO_KINK)
ACCELERATION_LIMITED_RATIO = (14.0 - math.sqrt(6.0)) / 20.0
ACCELERATION_LIMITED_SHAPE = Shape(0.25, 0.25, ACCELERATION_LIMITED_RATIO,
                                   ACCELERATION_LIMITED_RATIO)
#: a unit phase's peak |acceleration| at that ratio (_unit_peak): computed once
ACCELERATION_LIMITED_PEAK = _unit_peak(ACCELERATION_LIMITED_RATIO)
#: starts the searches run from in their own ratio box only, not moved into every box
OWN_BOX_STARTS = (ACCELERATION_LIMITED_SHAPE, NARROW_SHAPE)
#: min-time's starts (physical.fastest): the closed-form optimum, a shorter deceleration,
#: short phases with a long cruise, both phases near the acceleration-limited ratio
MIN_TIME_STARTS = (OPTIMAL_SHAPE, ASYMMETRIC_SHAPE, NARROW_SHAPE, ACCELERATION_LIMITED_SHAPE)
#: where a jerk limit is set, a phase it binds is best at the ratio 1/2 where the jerk's two
#: ends tie, a local minimum apart from the voltage-bound ratios above 3/5: min-time starts
#: there too (without it, 253 deg under velocity, jerk and voltage limits came out 0.47 %
#: slower than the wider search, bench_family seed 5)
JERK_LIMITED_SHAPE = Shape(0.15, 0.15, 0.5, 0.5)
#: where a voltage limit is set, the deceleration can be long and high-ratio, voltage-bound
#: in braking (ratios 0.70-0.96), a local minimum apart from the torque-bound ratios near
#: 0.54-0.58 where every other start can end: min-time starts there too (without it, 4 of
#: 400 random motors and limits came out 0.48-1.05 % slower than the wider search,
#: cover_sim.random_limits.torque_cases seeds 1-4)
LONG_DECELERATION_SHAPE = Shape(0.4, 0.5, 0.6, 0.8)
#: a wider search's extra starts, to check the package's against (bench_family, test_family):
#: 81 shapes, every combination of widths 0.15, 0.3, 0.5 and ratios 0.45, 0.6, 0.85
WIDER_STARTS = tuple(Shape(*widths, *ratios)
                     for widths in itertools.product((0.15, 0.3, 0.5), repeat=2)
                     for ratios in itertools.product((0.45, 0.6, 0.85), repeat=2))

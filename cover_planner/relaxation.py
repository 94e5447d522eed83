"""Min-time where one limit, or the torque and a velocity cap, decide it: no search.

The shortest time under some of the limits bounds the shortest time under all of them
from below. So where the profile it gives meets every other limit too, that profile is the
answer. Three such relaxations have their shortest time without a search:

- acceleration: the closed-form optimum (optimal.py) at t3 = sqrt(5.76 |d| / A), since no
  member has a lower peak acceleration at any duration;
- torque, J a + f v (eq. 21): without damping it is the acceleration's answer under J a <= M.
  Damping adds f v to the acceleration phase's torque and takes it from the deceleration's,
  so the fastest profile moves a little from the optimum. torque_limited_shape follows it
  by Newton's method on its KKT conditions. Both phases' torque peaks inside the phase,
  and no cruise is left: the phases cover the move. This holds while the damping is small
  against the inertia (f t3 / J <= DAMPING_REACH; Table I: 4.2e-3). It checks its answer:
  the multipliers are positive, the Lagrangian curves up on the constraints' tangent plane,
  and the ratios are within the family's range; and optimal.decided_by_one that the
  shape's exact shortest time under the torque (every branch of its peaks) is the
  duration Newton's method found;
- torque and a velocity cap: the same Newton with a11 at the cap and a cruise left.

optimal.minimum_time tries these before its search, which decides wherever another limit
binds (voltage, jerk, a velocity cap without a torque limit) or these checks fail.
"""
from __future__ import annotations

import math
from typing import Optional

from cover_planner.family import RATIO_KINK, RATIO_RANGE, Shape
from cover_planner.motor import MotorParameters
from cover_planner.phase_limits import largest_inner, limit_terms

#: torque_limited_shape is tried while f t3 / J is at most this
DAMPING_REACH = 0.05
#: Newton steps at most, and a step this small: it leaves an error near its square (the
#: convergence is quadratic), which the exact shortest time of the shape then settles
MAX_STEPS = 12
SETTLED = 1e-6


def torque_limited_shape(distance: float, torque: float, motor: MotorParameters,
                         start: Shape, t3: float, cap: Optional[float] = None
                         ) -> Optional[tuple[Shape, float]]:
    """The fastest shape under a torque limit alone, or under it and a velocity cap, and
    its duration (module docstring), by Newton's method from the start shape at t3 (the
    acceleration-bound optimum under J a <= torque); None where it does not settle or its
    checks fail.

    Variables z = (log a11, log h_a, r_a, log h_d, r_d) (a phase's width h and ratio r);
    the duration is |d| / a11 + sum (1 - r) h; the constraints are each phase's
    log(a11 |e(s*)| / M) = 0 at its inner torque peak s*, and the cruise's
    log(a11 sum r h / |d|) = 0 (no cruise left) or, with a cap, log(a11 / cap) = 0 (the
    velocity peaks at a11 where no ratio passes 3/5: checked, as is a cruise >= 0)."""
    if motor.damping * t3 / motor.inertia > DAMPING_REACH:
        return None
    terms = (limit_terms('torque', 1.0, motor), limit_terms('torque', -1.0, motor))
    log_bound = math.log(torque)
    z = [math.log(start.velocity * distance / t3), math.log(start.accel_width * t3),
         start.accel_ratio, math.log(start.decel_width * t3), start.decel_ratio]
    third = (lambda z: _cruise_row(z, distance)) if cap is None else \
        (lambda z: (z[0] - math.log(cap), [1.0, 0.0, 0.0, 0.0, 0.0], {}))
    for _ in range(MAX_STEPS):
        rows = _active_rows(z, terms, log_bound, third)
        if rows is None:
            return None
        found = _newton_step(z, rows, distance)
        if found is None:
            return None
        step, multipliers = found
        z = [a + b for a, b in zip(z, step)]
        if max(map(abs, step)) <= SETTLED:
            break
    else:
        return None
    highest = RATIO_RANGE[1] if cap is None else RATIO_KINK
    if min(multipliers) <= 0.0 or not all(RATIO_RANGE[0] <= z[i] <= highest for i in (2, 4)):
        return None
    h_a, h_d = math.exp(z[1]), math.exp(z[3])
    cruise = distance * math.exp(-z[0]) - z[2] * h_a - z[4] * h_d
    if cruise < -SETTLED * (h_a + h_d):
        return None
    duration = h_a + h_d + max(cruise, 0.0)
    return Shape(h_a / duration, h_d / duration, z[2], z[4]), duration


#: the variables the constraints are solved for (log a11, log h_a, log h_d), and the two
#: left free (the ratios): a step is the constraints' Newton step in the first, and the
#: Lagrangian's in the second on the constraints' tangent plane (the null-space method)
BASIC, FREE = (0, 1, 3), (2, 4)


def _newton_step(z: list, rows: list, distance: float) -> Optional[tuple[list, list]]:
    """The SQP step at z on the three active constraints, and their multipliers, by the
    null-space method: 3 x 3 and 2 x 2 systems in closed form. The Lagrangian's Hessian
    takes the multipliers of the point itself (first order: -A_B^-T g_B)."""
    gradient, hessian = _objective(z, distance)
    basic = [[row[1][j] for j in BASIC] for row in rows]  # A_B, 3 x 3
    free = [[row[1][j] for j in FREE] for row in rows]  # A_N, 3 x 2
    transposed = [list(column) for column in zip(*basic)]
    multipliers = _solved3(transposed, [-gradient[j] for j in BASIC])
    if multipliers is None:
        return None
    for weight, (_, _, curvature) in zip(multipliers, rows):
        for (i, j), value in curvature.items():
            hessian[i][j] += weight * value
    # p = p0 + Z p_N: p0 meets the linearised constraints with p_N = 0, Z spans their
    # tangent plane
    particular = _solved3(basic, [-row[0] for row in rows])
    columns = [_solved3(basic, [-line[k] for line in free]) for k in (0, 1)]
    if particular is None or None in columns:
        return None
    p0 = _placed(particular, (0.0, 0.0))
    tangent = [_placed(column, (1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0))
               for k, column in enumerate(columns)]
    moved = [g + _dot(line, p0) for g, line in zip(gradient, hessian)]
    curved = [[_dot(a, [_dot(line, b) for line in hessian]) for b in tangent] for a in tangent]
    slope = [_dot(a, moved) for a in tangent]
    det = curved[0][0] * curved[1][1] - curved[0][1] * curved[1][0]
    if not det > 0.0 or not curved[0][0] > 0.0:
        return None  # not a minimum on the tangent plane
    p_n = [(-slope[0] * curved[1][1] + slope[1] * curved[0][1]) / det,
           (-slope[1] * curved[0][0] + slope[0] * curved[1][0]) / det]
    step = [a + p_n[0] * b + p_n[1] * c for a, b, c in zip(p0, *tangent)]
    # the multipliers at the step's end: stationarity in the basic variables
    reached = [g + _dot(line, step) for g, line in zip(gradient, hessian)]
    multipliers = _solved3(transposed, [-reached[j] for j in BASIC])
    return (step, multipliers) if multipliers is not None else None


def _placed(basic: list, free: tuple) -> list:
    """A 5-vector from its basic and free parts."""
    vector = [0.0] * 5
    for j, value in zip(BASIC, basic):
        vector[j] = value
    for j, value in zip(FREE, free):
        vector[j] = value
    return vector


def _solved3(matrix: list, rhs: list) -> Optional[list]:
    """x with matrix x = rhs for a 3 x 3 matrix, by Cramer's rule; None if singular."""
    (a, b, c), (d, e, f), (g, h, i) = matrix
    co = (e * i - f * h, f * g - d * i, d * h - e * g)
    det = a * co[0] + b * co[1] + c * co[2]
    if det == 0.0:
        return None
    r0, r1, r2 = rhs
    return [(r0 * co[0] + b * (f * r2 - r1 * i) + c * (r1 * h - e * r2)) / det,
            (a * (r1 * i - f * r2) + r0 * (f * g - d * i) + c * (d * r2 - r1 * g)) / det,
            (a * (e * r2 - r1 * h) + b * (r1 * g - d * r2) + r0 * (d * h - e * g)) / det]


def _active_rows(z: list, terms: tuple, log_bound: float, third) -> Optional[list]:
    """(value, gradient, Hessian as {(i, j): value}) of the three constraints at z (the
    third: third(z)), or None where a phase's torque has no inner peak."""
    u = z[0]
    rows = []
    for phase in (0, 1):
        i = 1 + 2 * phase
        x, r = z[i], z[i + 1]
        q = math.exp(-x)
        peak = largest_inner(terms[phase], q, r)
        if peak is None:
            return None
        m = peak.value
        l_x, l_r = -q * peak.q / m, peak.r / m
        gradient = [1.0, 0.0, 0.0, 0.0, 0.0]
        gradient[i], gradient[i + 1] = l_x, l_r
        cross = -q * peak.qr / m - l_x * l_r
        rows.append((u + math.log(m) - log_bound, gradient, {
            (i, i): (q * q * peak.qq + q * peak.q) / m - l_x * l_x, (i, i + 1): cross,
            (i + 1, i): cross, (i + 1, i + 1): peak.rr / m - l_r * l_r}))
    rows.append(third(z))
    return rows


def _cruise_row(z: list, distance: float) -> tuple:
    """log(a11 S / |d|), S = r_a h_a + r_d h_d, with its gradient and Hessian."""
    h_a, h_d = math.exp(z[1]), math.exp(z[3])
    covered = (z[2] * h_a, h_a, z[4] * h_d, h_d)  # dS / d(x_a, r_a, x_d, r_d)
    total = covered[0] + covered[2]
    share = [c / total for c in covered]
    hessian = {(1 + i, 1 + j): -share[i] * share[j] for i in range(4) for j in range(4)}
    for (i, j), c in (((1, 1), covered[0]), ((1, 2), covered[1]), ((2, 1), covered[1]),
                      ((3, 3), covered[2]), ((3, 4), covered[3]), ((4, 3), covered[3])):
        hessian[(i, j)] += c / total
    return z[0] + math.log(total / distance), [1.0] + share, hessian


def _objective(z: list, distance: float) -> tuple[list, list]:
    """The gradient and Hessian of |d| / a11 + sum (1 - r) h."""
    cruise, h_a, h_d = distance * math.exp(-z[0]), math.exp(z[1]), math.exp(z[3])
    gradient = [-cruise, (1.0 - z[2]) * h_a, -h_a, (1.0 - z[4]) * h_d, -h_d]
    hessian = [[0.0] * 5 for _ in range(5)]
    hessian[0][0] = cruise
    hessian[1][1], hessian[1][2], hessian[2][1] = (1.0 - z[2]) * h_a, -h_a, -h_a
    hessian[3][3], hessian[3][4], hessian[4][3] = (1.0 - z[4]) * h_d, -h_d, -h_d
    return gradient, hessian


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]

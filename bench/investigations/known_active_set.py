"""Min-time at 9 V and 1.27 N m with its active set given: how fast pure Python solves it
once nothing but the active set's own equations is left (an investigation, not the
product's search; doc/performance.md, "With the active set given").

The 9 V optimum (physical.py's problem) has a cruise, the accelerating phase at the ratio
3/5 with its voltage at the bound at one inner extremum, and the decelerating phase with
its voltage and its torque at the bound at one inner extremum each. With a cruise, the
phases decouple at a cruise velocity V = e^u, so T(u) = d e^-u + 0.4 h_a + (1 - r_d) h_d is
one variable's function: at each u, Newton's method on each phase's equations with the
argmax s of each extremum as an unknown (e'(s) = 0, u + log |e(s)| = log bound: no cubic
roots), warm from the u before; dT/du by implicit differentiation; the secant method on
dT/du = 0. The active set, the start and its basin are what it is given: finding them is
what the product's search pays for (doc/performance.md).

Run: .venv/bin/python bench/investigations/known_active_set.py
"""
from __future__ import annotations

import math
import timeit

from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.optimal import minimum_time

MOTOR = MotorParameters()
VOLTAGE, TORQUE = 9.0, 1.27
MOVE = math.radians(120.0)
#: the accelerating phase's ratio at the optimum (mathematics.md: the kink)
KINK = 0.6
#: a rough start: widths 0.07 s and 0.09 s, r_d 0.7, the extrema's s, V at 85 % of U K1
START = (1 / 0.07, 0.62, 1 / 0.09, 0.7, 0.83, 0.28)
START_U = math.log(0.85 * VOLTAGE * MOTOR.gain)


def unit(s: float, r: float) -> tuple:
    """g1 (unit velocity) and its s-derivatives to the third, and d/dr of g1 and g1'."""
    a2, a3, a4 = 30 * r - 12, 28 - 60 * r, 30 * r - 15
    g1 = s * s * (a2 + s * (a3 + s * a4))
    d1 = s * (2 * a2 + s * (3 * a3 + s * 4 * a4))
    d2 = 2 * a2 + s * (6 * a3 + s * 12 * a4)
    d3 = 6 * a3 + s * 24 * a4
    t = s * (1 - s)
    return g1, d1, d2, d3, 30 * t * t, 60 * t * (1 - 2 * s)


def extremum(alpha: float, beta: float, q: float, r: float, s: float) -> tuple:
    """One Newton step on e'(s) = 0 for e = alpha g1 + beta q g1', then e there and
    d log |e| / dq and / dr (the envelope theorem: s moves to second order only)."""
    _, d1, d2, d3, _, _ = unit(s, r)
    s -= (alpha * d1 + beta * q * d2) / (alpha * d2 + beta * q * d3)
    g1, d1, _, _, r1, r2 = unit(s, r)
    e = alpha * g1 + beta * q * d1
    return s, e, beta * d1 / e, (alpha * r1 + beta * q * r2) / e


def accelerating(u: float, q: float, s: float) -> tuple:
    """Its voltage extremum at the bound at r = KINK: q, s and d log |e| / dq."""
    alpha, beta = 1 / MOTOR.gain, MOTOR.time_constant / MOTOR.gain
    for _ in range(8):
        s, e, e_q, _ = extremum(alpha, beta, q, KINK, s)
        excess = u + math.log(e) - math.log(VOLTAGE)
        q -= excess / e_q
        if abs(excess) < 1e-13:
            break
    return q, s, e_q


def decelerating(u: float, q: float, r: float, s_v: float, s_t: float) -> tuple:
    """Its voltage and torque extrema at their bounds: q, r, both s and the 2 x 2 Jacobian
    of (u + log |e|) in (q, r)."""
    for _ in range(8):
        s_v, e_v, v_q, v_r = extremum(1 / MOTOR.gain, -MOTOR.time_constant / MOTOR.gain, q,
                                      r, s_v)
        s_t, e_t, t_q, t_r = extremum(MOTOR.damping, -MOTOR.inertia, q, r, s_t)
        f_v = u + math.log(abs(e_v)) - math.log(VOLTAGE)
        f_t = u + math.log(abs(e_t)) - math.log(TORQUE)
        det = v_q * t_r - v_r * t_q
        q -= (f_v * t_r - f_t * v_r) / det
        r -= (v_q * f_t - t_q * f_v) / det
        if abs(f_v) + abs(f_t) < 1e-13:
            break
    return q, r, s_v, s_t, (v_q, v_r, t_q, t_r, det)


def duration(u: float, state: tuple) -> tuple:
    """T(u) and dT/du, and the phases' state at u."""
    q_a, s_a, q_d, r_d, s_v, s_t = state
    q_a, s_a, a_q = accelerating(u, q_a, s_a)
    q_d, r_d, s_v, s_t, (v_q, v_r, t_q, t_r, det) = decelerating(u, q_d, r_d, s_v, s_t)
    cruise = MOVE * math.exp(-u)
    # d(q, r)/du from u + log |e| = log bound on each active extremum
    dq_a, dq_d, dr_d = -1 / a_q, (v_r - t_r) / det, (t_q - v_q) / det
    slope = -cruise - (1 - KINK) * dq_a / q_a ** 2 - (1 - r_d) * dq_d / q_d ** 2 - dr_d / q_d
    return cruise + (1 - KINK) / q_a + (1 - r_d) / q_d, slope, (q_a, s_a, q_d, r_d, s_v, s_t)


def minimised(u: float = START_U, state: tuple = START) -> tuple:
    """The secant method on dT/du = 0 from u - 0.01 and u: (T, u, state, solves)."""
    u_last = u - 0.01
    _, slope_last, state = duration(u_last, state)
    solves = 1
    for _ in range(30):
        t3, slope, state = duration(u, state)
        solves += 1
        if slope == slope_last:
            break
        step = -slope * (u - u_last) / (slope - slope_last)
        u_last, slope_last, u = u, slope, u + step
        if abs(step) < 1e-11:
            break
    return t3, u, state, solves


def main() -> None:
    t3, u, state, solves = minimised()
    searched = minimum_time(0.0, MOVE, Limits(voltage=VOLTAGE, torque=TORQUE), MOTOR)
    print(f'T {t3:.12f} s (the search, on the ns grid: {searched.t3:.9f} s), V {math.exp(u):.9f}'
          f' rad/s, r_d {state[3]:.9f}, {solves} solves of the phases')
    for name, call in (('given the active set', minimised),
                       ('the search (optimal.minimum_time)',
                        lambda: minimum_time(0.0, MOVE, Limits(voltage=VOLTAGE, torque=TORQUE),
                                             MOTOR))):
        runs = timeit.repeat(call, number=20, repeat=5)
        print(f'{name:<36} {min(runs) / 20 * 1e6:9.1f} us (best of 5 x 20)')


if __name__ == '__main__':
    main()

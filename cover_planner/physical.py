"""Min-time and fixed time over the four-parameter family in physical variables, where every
limit is one explicit peak of one phase: no root finding inside the search.

Variables: the cruise velocity V = exp(u) and, per phase, its width h and the time it loses
against cruising, w = (1 - r) h (r: its ratio, family.py). The duration is

    T = d / V + w_accel + w_decel                                                (1)

with the cruise d / V - sum (h - w) >= 0 (2) and 2/5 <= r <= 1 (w <= 3/5 h) (3). Each limit
on each phase bounds V |e(s)| over the phase (phase_limits.py): one constraint per branch of
that peak (its ends and the extrema of e inside), log(V |e(s_branch)| / bound) <= 0 (4), each
smooth where the peak has kinks (the argmax jumping between branches), with its gradient by
the envelope theorem. The ratio kink at 3/5 that split the shape search into four boxes
(optimal.RATIO_BOXES) is such a jump, so one search per start covers both of its sides.

Min-time minimises (1) subject to (2)-(4) by SciPy's SLSQP from each of a few start shapes
(6-40 iterations a run; Table I: 4 runs, 104 evaluations), and optimal.minimum_time puts
the best shape on the exact peaks and the nanosecond grid.

Against the shape search it replaces (optimal.search_minimum_time, kept as the oracle: 11
SLSQP runs in four ratio boxes, each evaluation four Newton roots): the same durations to
4.7e-9 on 55 random limit sets (bench_family's generator, seeds 1 and 2), in 0.12-1.28 x
its time, median 0.49-0.59 (bench_physical.py). Each limit's branches enter as the same
four constraints at every evaluation (_slots: the ends, the largest inner extremum of
either sign): numbered in order instead, the inner extrema appearing and leaving renumbered
them, and with the limits perturbed by 1e-12 three of the four starts stopped at 0.832729 s
for test_family's EDGE[2] under jerk and voltage, whose best is 0.831451 s.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from cover_planner.family import Shape
from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.phase_limits import branch_gradients, limit_terms
from cover_planner import slsqp

#: a ratio's least value (family.RATIO_RANGE): w <= (1 - LEAST_RATIO) h
LEAST_RATIO = 0.4
#: SLSQP's tolerance on the objective (T / t or log A) and its iteration limit
TOLERANCE = 1e-12
MAX_ITERATIONS = 100


class Problem(NamedTuple):
    """A move's distance and its limits as (name, log bound, terms per phase)."""

    distance: float
    limits: tuple


def problem(distance: float, limits: Limits, motor: MotorParameters) -> Problem:
    """The problem of moving |distance| within limits."""
    return Problem(abs(distance), tuple(
        (name, math.log(bound), (limit_terms(name, 1.0, motor), limit_terms(name, -1.0, motor)))
        for name, bound in limits.items()))


def _limit_rows(problem: Problem, y, scale: float, names) -> tuple[list, list]:
    """(4) for the limits called names, as values c >= 0 and gradients in y = (u, h / scale,
    w / scale per phase): per limit and phase the branches of _slots."""
    values, gradients = [], []
    # Python floats: the same IEEE arithmetic as numpy's scalars, at a fraction of the cost
    y = [float(v) for v in y]
    u = y[0]
    for index in (0, 1):
        h, w = y[1 + 2 * index] * scale, y[2 + 2 * index] * scale
        q, r = 1.0 / h, 1.0 - w / h
        q_h, r_h, r_w = -q * q, w * q * q, -q
        for name, log_bound, terms in problem.limits:
            if name not in names:
                continue
            room = log_bound - u
            for m, m_q, m_r, _ in _slots(branch_gradients(terms[index], q, r)):
                c_h = (m_q * q_h + m_r * r_h) / m * scale
                c_w = m_r * r_w / m * scale
                values.append(room - math.log(m))
                gradients.append([-1.0, -c_h, -c_w, 0.0, 0.0] if index == 0 else
                                 [-1.0, 0.0, 0.0, -c_h, -c_w])
    return values, gradients


def _slots(found: dict) -> list:
    """BRANCHES constraints from a limit's branches, each the same branch from one
    evaluation to the next (SLSQP sees a constant number of constraints): the two ends, and
    the largest inner extremum where e > 0 and where e < 0. A missing one stands in as the
    end of its sign (where an inner extremum leaves the phase it merges with that end), else
    as the largest branch."""
    if not found:  # every branch 0 or not finite: a scale beyond what floats compute
        raise ArithmeticError('no finite peak of a limit on a phase')
    largest = max(found.values())
    ends = (found.get(0), found.get(1))
    inner = {1.0: None, -1.0: None}  # the largest inner extremum of each sign
    for key, branch in found.items():
        if key >= 2 and (inner[branch[3]] is None or branch > inner[branch[3]]):
            inner[branch[3]] = branch
    slots = [end or largest for end in ends]
    for sign, branch in inner.items():
        same = [end for end in ends if end is not None and end[3] == sign]
        slots.append(branch or (max(same) if same else largest))
    return slots


def _shape_rows(problem: Problem, y, scale: float) -> tuple[list, list]:
    """(2) and (3) as values >= 0 and gradients in y."""
    cruise = problem.distance * math.exp(-y[0]) / scale
    values = [cruise - (y[1] - y[2] + y[3] - y[4]),
              (1.0 - LEAST_RATIO) * y[1] - y[2], (1.0 - LEAST_RATIO) * y[3] - y[4]]
    gradients = [[-cruise, -1.0, 1.0, -1.0, 1.0],
                 [0.0, 1.0 - LEAST_RATIO, -1.0, 0.0, 0.0],
                 [0.0, 0.0, 0.0, 1.0 - LEAST_RATIO, -1.0]]
    return values, gradients


def duration(problem: Problem, y, scale: float) -> float:
    """(1), in s, at y."""
    return problem.distance * math.exp(-y[0]) + (y[2] + y[4]) * scale


#: h and w of each phase stay positive (SLSQP's bounds), as a fraction of the scale, and
#: log V within REACH of its start (a step far beyond overflowed exp(-u))
REACH = 5.0


def _bounds(u: float) -> list:
    return [(u - REACH, u + REACH), (1e-6, None), (0.0, None), (1e-6, None), (0.0, None)]


def _slsqp(objective, gradient, constraints, start: np.ndarray, bounds: list) -> np.ndarray:
    """SLSQP from start; constraints(y) -> (values >= 0, Jacobian), evaluated once per y."""
    memo: dict = {}

    def evaluate(y: np.ndarray) -> tuple:
        key = y.tobytes()
        if key not in memo:
            memo.clear()
            values, rows = constraints(y)
            memo[key] = (np.array(values), np.array(rows))
        return memo[key]

    return slsqp.minimize(objective, gradient, evaluate, start, bounds, TOLERANCE,
                          MAX_ITERATIONS)


def scaled_point(shape: Shape, distance: float, t3: float) -> np.ndarray:
    """y of a shape moving |distance| in t3, with scale t3."""
    velocity = shape.velocity * abs(distance) / t3
    return np.array([math.log(velocity), shape.accel_width, (1.0 - shape.accel_ratio) *
                     shape.accel_width, shape.decel_width,
                     (1.0 - shape.decel_ratio) * shape.decel_width])


def shape_at(y, scale: float, problem: Problem) -> tuple[Shape, float]:
    """The shape of y and its duration (1)."""
    t3 = float(duration(problem, y, scale))
    h_a, w_a, h_d, w_d = (float(v) * scale for v in y[1:5])
    return Shape(h_a / t3, h_d / t3, 1.0 - w_a / h_a, 1.0 - w_d / h_d), t3


def fastest(problem: Problem, starts: tuple) -> tuple[Shape, float]:
    """The least duration (1) within every limit, by SLSQP from each start shape (at the
    duration a limit first allows, restored), and the best shape and its duration (to the
    solver's tolerance; optimal.minimum_time puts it on the exact peaks)."""
    names = {name for name, _, _ in problem.limits}
    best: Optional[tuple] = None
    for start in starts:
        scale = restored_duration(problem, start)
        distance = problem.distance / scale

        def constraints(y, scale=scale):
            values, rows = _limit_rows(problem, y, scale, names)
            more, more_rows = _shape_rows(problem, y, scale)
            return values + more, rows + more_rows

        y0 = scaled_point(start, problem.distance, scale)
        y = _slsqp(lambda y, d=distance: d * math.exp(-y[0]) + y[2] + y[4],
                   lambda y, d=distance: np.array([-d * math.exp(-y[0]), 0.0, 1.0, 0.0, 1.0]),
                   constraints, y0, _bounds(y0[0]))
        if not np.all(np.isfinite(y)) or y[1] <= 0.0 or y[3] <= 0.0:
            continue
        shape, _ = shape_at(y, scale, problem)
        t3 = restored_duration(problem, shape)
        if best is None or t3 < best[1]:
            best = (shape, t3)
    return best


def restored_duration(problem: Problem, shape: Shape) -> float:
    """The least duration at which the shape meets every limit (to rounding): each limit's
    log(peak / bound) at a duration t is c(log t), falling as t grows, with slope -(order + 1)
    for a kinematic limit (closed form) and between -1 and -2 for a motor one (Newton)."""
    worst = -math.inf
    for index, (width, ratio, _) in enumerate(shape.phases()):
        for _, log_bound, terms in problem.limits:
            worst = max(worst, _log_duration(problem, terms[index], shape, width, ratio,
                                             log_bound))
    return math.exp(worst)


def _log_duration(problem: Problem, terms, shape: Shape, width: float, ratio: float,
                  log_bound: float) -> float:
    """log t at which this limit on this phase of the shape holds exactly."""
    velocity = shape.velocity * problem.distance

    def excess(t: float) -> tuple[float, float]:
        # at duration e^t: V = velocity e^-t, q = e^-t / width
        q = math.exp(-t) / width
        value, m_q, _, _ = max(branch_gradients(terms, q, ratio).values())
        return math.log(velocity) - t + math.log(value) - log_bound, -1.0 - q * m_q / value

    alpha, beta, gamma = terms
    if beta == 0.0 and gamma == 0.0:
        return excess(0.0)[0]
    if alpha == 0.0:
        return excess(0.0)[0] / (3.0 if gamma != 0.0 else 2.0)
    t = excess(0.0)[0] / 1.5
    for _ in range(40):
        value, slope = excess(t)
        step = -value / slope
        t += step
        if abs(step) <= 1e-15 * max(1.0, abs(t)):
            break
    return t

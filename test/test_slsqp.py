"""The direct SLSQP driver takes the same steps as scipy.optimize.minimize, to the last bit."""
import math

import numpy as np
from scipy import optimize

from cover_planner import physical, slsqp
from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.optimal import ASYMMETRIC_SHAPE, NARROW_SHAPE


def through_minimize(objective, gradient, constraints, start, bounds, tolerance, iterations,
                     stop=None):
    def callback(intermediate_result):
        if stop is not None and stop(intermediate_result.x, intermediate_result.fun):
            raise StopIteration

    return optimize.minimize(objective, start, jac=gradient, method='SLSQP', bounds=bounds,
                             constraints=[{'type': 'ineq', 'fun': lambda x: constraints(x)[0],
                                           'jac': lambda x: constraints(x)[1]}],
                             options={'ftol': tolerance, 'maxiter': iterations},
                             callback=callback).x


def min_time_case(limits, shape):
    """physical.fastest's run from one start: objective, gradient, constraints, start, bounds."""
    problem = physical.problem(math.radians(120.0), limits, MotorParameters())
    names = {name for name, _, _ in problem.limits}
    scale = physical.restored_duration(problem, shape)
    distance = problem.distance / scale

    def constraints(y):
        values, rows = physical._limit_rows(problem, y, scale, names)
        more, more_rows = physical._shape_rows(problem, y, scale)
        return np.array(values + more), np.array(rows + more_rows)

    start = physical.scaled_point(shape, problem.distance, scale)
    return (lambda y: distance * math.exp(-y[0]) + y[2] + y[4],
            lambda y: np.array([-distance * math.exp(-y[0]), 0.0, 1.0, 0.0, 1.0]),
            constraints, start, physical._bounds(start[0]))


def test_min_time_runs_end_on_the_same_bits_as_minimize():
    for limits in (Limits.table_one(), Limits(voltage=9.0, torque=1.27),
                   Limits(velocity=15.0, jerk=3e4)):
        for shape in (ASYMMETRIC_SHAPE, NARROW_SHAPE):
            case = min_time_case(limits, shape)
            mine = slsqp.minimize(*case, physical.TOLERANCE, physical.MAX_ITERATIONS)
            theirs = through_minimize(*case, physical.TOLERANCE, physical.MAX_ITERATIONS)
            assert mine.tobytes() == theirs.tobytes()


def test_a_run_stopped_early_stops_where_minimize_stops():
    case = min_time_case(Limits.table_one(), ASYMMETRIC_SHAPE)
    for count in (1, 3, 6):
        seen = []
        stop = lambda x, value: seen.append(value) or len(seen) >= count  # noqa: E731
        mine = slsqp.minimize(*case, physical.TOLERANCE, physical.MAX_ITERATIONS, stop=stop)
        seen.clear()
        theirs = through_minimize(*case, physical.TOLERANCE, physical.MAX_ITERATIONS, stop=stop)
        assert mine.tobytes() == theirs.tobytes()
        full = slsqp.minimize(*case, physical.TOLERANCE, physical.MAX_ITERATIONS)
        assert mine.tobytes() != full.tobytes()


def test_bounds_clip_the_start_and_hold_as_minimize_holds_them():
    # a plain problem whose optimum lies on a bound, started outside it
    objective = lambda x: (x[0] - 3.0) ** 2 + (x[1] + 1.0) ** 2  # noqa: E731
    gradient = lambda x: np.array([2.0 * (x[0] - 3.0), 2.0 * (x[1] + 1.0)])  # noqa: E731
    constraints = lambda x: (np.array([4.0 - x[0] - x[1]]),  # noqa: E731
                             np.array([[-1.0, -1.0]]))
    case = (objective, gradient, constraints, np.array([5.0, -5.0]), [(0.0, 2.0), (-0.5, None)])
    mine = slsqp.minimize(*case, 1e-12, 100)
    assert mine.tobytes() == through_minimize(*case, 1e-12, 100).tobytes()
    assert mine[0] == 2.0 and abs(mine[1] + 0.5) < 1e-12


def test_a_problem_without_constraints_ends_where_minimize_ends():
    objective = lambda x: (x[0] - 1.0) ** 2 + 10.0 * (x[1] - x[0] ** 2) ** 2  # noqa: E731
    gradient = lambda x: np.array([2.0 * (x[0] - 1.0) - 40.0 * x[0] * (x[1] - x[0] ** 2),  # noqa
                                   20.0 * (x[1] - x[0] ** 2)])
    constraints = lambda x: (np.zeros(0), np.zeros((0, 2)))  # noqa: E731
    case = (objective, gradient, constraints, np.array([-1.0, 2.0]), [(None, None)] * 2)
    mine = slsqp.minimize(*case, 1e-12, 200)
    theirs = optimize.minimize(objective, case[3], jac=gradient, method='SLSQP',
                               options={'ftol': 1e-12, 'maxiter': 200}).x
    assert mine.tobytes() == theirs.tobytes()
    assert np.allclose(mine, [1.0, 1.0], atol=1e-6)

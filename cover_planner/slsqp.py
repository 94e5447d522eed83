"""SciPy's SLSQP solver driven directly, for the small searches of optimal.py and physical.py.

scipy.optimize.minimize wraps the compiled SLSQP routine in general machinery (a
ScalarFunction with finite-difference support, constraint dictionaries, bound conversion,
a result object) that cost about 1 ms a run here, as much as the evaluations of a whole
min-time search. This drives the same compiled routine (scipy.optimize._slsqplib, SciPy
>= 1.16) through its reverse-communication loop, as minimize does, with inequality
constraints only: the same iterates to the last bit (test_slsqp checks it against
minimize), in 0.7-0.8 x the time of a min-time search.
"""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np
from scipy.optimize._slsqplib import slsqp as _slsqp_step

#: what the routine asks for next (its "mode"): the objective and constraint values, or
#: their gradients; any other mode ends the run
VALUES, GRADIENTS = 1, -1


def minimize(objective: Callable[[np.ndarray], float],
             gradient: Callable[[np.ndarray], np.ndarray],
             constraints: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
             start: np.ndarray, bounds: list, tolerance: float, max_iterations: int,
             stop: Optional[Callable[[np.ndarray, float], bool]] = None) -> np.ndarray:
    """The point SLSQP ends at, minimising objective from start with constraints(x) =
    (values, Jacobian), values >= 0, within bounds ((low, high) per variable, None for
    none); stop(x, objective), asked after each iteration, ends the run where it is true.
    As scipy.optimize.minimize(method='SLSQP', options={'ftol': tolerance, 'maxiter':
    max_iterations}).x."""
    n = len(start)
    low = np.array([np.nan if b[0] is None else b[0] for b in bounds], dtype=float)
    high = np.array([np.nan if b[1] is None else b[1] for b in bounds], dtype=float)
    x = np.clip(np.asarray(start, dtype=float), np.nan_to_num(low, nan=-np.inf),
                np.nan_to_num(high, nan=np.inf))
    values, jacobian = constraints(x)
    m = len(values)
    state = {'acc': tolerance, 'alpha': 0.0, 'f0': 0.0, 'gs': 0.0, 'h1': 0.0, 'h2': 0.0,
             'h3': 0.0, 'h4': 0.0, 't': 0.0, 't0': 0.0, 'tol': 10.0 * tolerance, 'exact': 0,
             'inconsistent': 0, 'reset': 0, 'iter': 0, 'itermax': int(max_iterations),
             'line': 0, 'm': m, 'meq': 0, 'mode': 0, 'n': n}
    # the routine's work space, sized as minimize sizes it for inequality constraints only
    size = n * (n + 1) // 2 + 3 * m * n + 9 * m + 8 * n * n + 35 * n + 28
    work = np.zeros(max(size + (2 * n * (n + 1) if m == 0 else 0), 1))
    indices = np.zeros(max(m + 2 * n + 2, 1), dtype=np.int32)
    multipliers = np.zeros(max(1, m + 2 * n + 2))
    normals = np.zeros((max(1, m), n), order='F')
    residuals = np.zeros(max(1, m))
    normals[:m], residuals[:m] = jacobian, values
    value, slope = objective(x), gradient(x)
    iteration = 0
    while True:
        _slsqp_step(state, value, slope, normals, residuals, x, multipliers, low, high, work,
                    indices)
        mode = state['mode']
        if mode == VALUES:
            value = objective(x)
            residuals[:m] = constraints(x)[0]
        elif mode == GRADIENTS:
            slope = gradient(x)
            normals[:m] = constraints(x)[1]
        if stop is not None and state['iter'] > iteration and stop(x.copy(), value):
            return x
        if abs(mode) != 1:
            return x
        iteration = state['iter']

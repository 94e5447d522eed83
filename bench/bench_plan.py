"""Compute time per plan: optimal, search and paper-b modes, min-time, and ruckig if installed.

Prints median and p99 over repeated plans of the paper's move (120 deg in 0.2 s) and the
ratios within this one run. Machines here are noisy: compare the ratios, not the times.
Run: .venv/bin/python bench/bench_plan.py [--repeat N]   (ruckig: pip install -r
requirements-bench.txt)
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cover_planner.limits import Limits
from cover_planner.plan import Method, PlanRequest, plan

MOVE = math.radians(120.0)


def timed(function, repeat: int) -> np.ndarray:
    function()  # warm up
    samples = np.empty(repeat)
    for i in range(repeat):
        start = time.perf_counter()
        function()
        samples[i] = time.perf_counter() - start
    return samples


def ruckig_case():
    try:
        import ruckig
    except ImportError:
        return None
    otg = ruckig.Ruckig(1)
    state = ruckig.InputParameter(1)
    out = ruckig.Trajectory(1)
    state.current_position, state.target_position = [0.0], [MOVE]
    state.max_velocity = [40.8]  # 24 V / K1 at rest
    state.max_acceleration = [1.27 / 35.442e-4]  # rated torque / inertia
    state.max_jerk = [1e5]
    return lambda: otg.calculate(state, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--repeat', type=int, default=2000)
    args = parser.parse_args()
    cases = {
        'optimal': lambda: plan(PlanRequest(0.0, MOVE, 0.2)),
        'paper-b (b = 0.302)': lambda: plan(PlanRequest(0.0, MOVE, 0.2, Method.PAPER_B)),
        'search (paper)': lambda: plan(PlanRequest(0.0, MOVE, 0.2, Method.SEARCH)),
        'optimal, velocity cap 15 rad/s': lambda: plan(PlanRequest(
            0.0, MOVE, 0.2, limits=Limits(velocity=15.0))),
        'min-time, Table I': lambda: plan(PlanRequest(0.0, MOVE, min_time=True)),
    }
    slow = {'search (paper)', 'optimal, velocity cap 15 rad/s', 'min-time, Table I'}
    fast_ruckig = ruckig_case()
    if fast_ruckig is not None:
        cases['ruckig (time-optimal, jerk-limited)'] = fast_ruckig
    results = {name: timed(function, args.repeat // 20 if name in slow else args.repeat)
               for name, function in cases.items()}
    reference = np.median(results['optimal'])
    print(f'{"mode":<38} {"median":>12} {"p99":>12} {"vs optimal":>11}')
    for name, samples in results.items():
        median, p99 = np.median(samples), np.percentile(samples, 99)
        print(f'{name:<38} {median * 1e6:>9.1f} us {p99 * 1e6:>9.1f} us '
              f'{median / reference:>10.2f}x')
    if fast_ruckig is None:
        print('ruckig not installed: pip install -r requirements-bench.txt')


if __name__ == '__main__':
    main()

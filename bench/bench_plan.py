"""Compute time per plan, beside ruckig, and the plans' figures.

Prints median and p99 over repeated plans of the paper's move (120 deg; 0.2 s unless
min-time) and ratios within this one run: to ruckig's time-optimal jerk-limited 1-DoF
trajectory (its own, different problem) and to the closed-form optimum. Every plan is
computed from scratch (no plan made ahead). The modes take turns (40 plans of each fast
mode and one of each search per round, --repeat / 40 rounds), so that a slow spell of the
machine slows them all. Machines here are shared and noisy: compare the ratios of one run,
and several runs.
Run: .venv/bin/python bench/bench_plan.py [--repeat N]   (ruckig: pip install -r
requirements-bench.txt)
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from cover_planner.limits import Limits
from cover_planner.plan import Method, PlanRequest, plan
from timing import timed_together

MOVE = math.radians(120.0)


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


def planned(request: PlanRequest):
    return lambda: plan(request)


CASES = {
    'optimal (closed form, exact peaks)': PlanRequest(0.0, MOVE, 0.2),
    'paper-b (b = 0.302)': PlanRequest(0.0, MOVE, 0.2, Method.PAPER_B),
    'search (paper, 26 profiles)': PlanRequest(0.0, MOVE, 0.2, Method.SEARCH),
    'fixed time, velocity cap 15 rad/s': PlanRequest(0.0, MOVE, 0.2,
                                                     limits=Limits(velocity=15.0)),
    'fixed time, 10 V': PlanRequest(0.0, MOVE, 0.2, limits=Limits(voltage=10.0)),
    'min-time, Table I (24 V, 1.27 N m)': PlanRequest(0.0, MOVE, min_time=True),
    'min-time, 9 V and 1.27 N m': PlanRequest(0.0, MOVE, min_time=True,
                                              limits=Limits(voltage=9.0)),
}
FAST = {'optimal (closed form, exact peaks)', 'paper-b (b = 0.302)'}


def figures(request: PlanRequest) -> str:
    """What the plan is: duration, peak acceleration, and the worst peak / limit."""
    result = plan(request)
    worst = result.request.effective_limits().worst(result.peaks)[1]
    return (f't3 {result.profile.t3:.6f} s, {math.degrees(result.peaks.acceleration):8.0f} '
            f'deg/s^2, worst peak/limit {worst:.9f}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--repeat', type=int, default=2000)
    args = parser.parse_args()
    cases = {name: planned(request) for name, request in CASES.items()}
    fast_ruckig = ruckig_case()
    if fast_ruckig is not None:
        cases['ruckig (time-optimal, jerk-limited)'] = fast_ruckig
    rounds = max(args.repeat // 40, 10)
    results = timed_together({name: (function, args.repeat // rounds if name in FAST or
                                     name.startswith('ruckig') else 1)
                              for name, function in cases.items()}, rounds)
    reference = np.median(results['optimal (closed form, exact peaks)'])
    ruckig_median = np.median(results[next(iter(r for r in results if r.startswith('ruckig')),
                                           'optimal (closed form, exact peaks)')])
    print(f'{"mode":<38} {"median":>10} {"p99":>10} {"vs ruckig":>10} {"vs optimal":>10}')
    for name, samples in results.items():
        median, p99 = np.median(samples), np.percentile(samples, 99)
        print(f'{name:<38} {median * 1e6:>7.1f} us {p99 * 1e6:>7.1f} us '
              f'{median / ruckig_median:>9.1f}x {median / reference:>9.2f}x')
    if fast_ruckig is None:
        print('ruckig not installed: pip install -r requirements-bench.txt')
    print()
    for name, request in CASES.items():
        print(f'{name:<38} {figures(request)}')


if __name__ == '__main__':
    main()

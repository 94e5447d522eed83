"""Min-time decided by one limit alone (optimal.decided_by_one: no search) against the
search it skips (optimal.physical_minimum_time), on random requests: how many are decided,
how their durations compare, and the compute time of both.
Cases: cover_sim.random_limits.torque_cases (random motors; torque and voltage, sometimes
velocity or acceleration limits), and bench_family's random limit sets on Table I's motor.
Run: .venv/bin/python bench/bench_decided.py [--cases N] [--seed S]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bench_family import random_case
from cover_planner.motor import MotorParameters
from cover_planner.optimal import decided_by_one, fits, physical_minimum_time
from cover_sim.random_limits import torque_cases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--cases', type=int, default=70)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    cases = list(torque_cases(args.cases, args.seed)) + \
        [(0.0, *random_case(rng), MotorParameters()) for _ in range(args.cases)]
    ratios, decided_time, searched_time = [], [], []
    for theta0, move, limits, motor in cases:
        started = time.perf_counter()
        decided = decided_by_one(theta0, theta0 + move, limits, motor)
        middle = time.perf_counter()
        searched = physical_minimum_time(theta0, theta0 + move, limits, motor)
        ended = time.perf_counter()
        if decided is None:
            continue
        assert fits(decided, limits, motor)
        ratios.append(decided.t3 / searched.t3 - 1.0)
        decided_time.append(middle - started)
        searched_time.append(ended - middle)
    print(f'{len(cases)} cases, seed {args.seed}: decided by one limit in {len(ratios)}')
    if ratios:
        print(f'  duration decided / searched - 1: {min(ratios):+.2e} .. {max(ratios):+.2e}')
        print(f'  compute time where decided: median {np.median(decided_time) * 1e6:.0f} us '
              f'(the search: {np.median(searched_time) * 1e3:.2f} ms)')


if __name__ == '__main__':
    main()

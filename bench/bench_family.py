"""Min-time and fixed time with limits against a wider search, on random limit sets.

Each case is a random move (5-360 deg) under one of five kinds of limits: voltage and
torque; velocity and torque; velocity, voltage and Table I torque; acceleration, jerk and
voltage; or a random subset of all five. The package's answer (optimal.minimum_time, and
optimal.best_within_limits at --slack times that shortest time) is compared with the
shape search (optimal.search_minimum_time for min-time) started from 81 more shapes
(widths 0.15/0.3/0.5, ratios 0.45/0.6/0.85, each in every ratio box), and its compute
time is measured. With --motors random the cases are cover_sim.random_limits.torque_cases
instead: random motors, a torque and a voltage limit, sometimes a velocity or an
acceleration limit, from a start within 3 rad of zero.
Prints the cases where the package falls short of the wider search by more than 1e-6
(relative: duration, or peak acceleration; no plan at all counts as infinitely short), the
largest shortfall, and the compute times.
Run: .venv/bin/python bench/bench_family.py [--cases N] [--seed S] [--slack K]
     [--motors table-one|random]
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.optimal import WIDER_STARTS, best_within_limits, limited_optimum, \
    minimum_time, search_minimum_time
from cover_sim.random_limits import torque_cases

MOTOR = MotorParameters()
RANGES = {'velocity': (3.0, 40.0), 'acceleration': (50.0, 1000.0), 'jerk': (1e3, 1e5),
          'voltage': (3.0, 24.0), 'torque': (0.3, 2.0)}
KINDS = (('voltage', 'torque'), ('velocity', 'torque'), ('velocity', 'voltage'),
         ('acceleration', 'jerk', 'voltage'), None)


def random_case(rng: np.random.Generator) -> tuple[float, Limits]:
    """A move (rad) and a limit set of a random kind (None: any subset of all five)."""
    move = math.radians(rng.uniform(5.0, 360.0))
    kind = KINDS[rng.integers(len(KINDS))]
    names = kind or [name for name in RANGES if rng.random() < 0.6] or ['voltage']
    values = {name: rng.uniform(*RANGES[name]) for name in names}
    if kind == ('velocity', 'voltage'):
        values['torque'] = 1.27
    return move, Limits(**values)


def table_one_cases(count: int, seed: int):
    """(theta0, move, limits, motor) of random_case, count times, on Table I's motor."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (0.0, *random_case(rng), MOTOR)


def shortfall(mine: float, wider: float) -> float:
    return mine / wider - 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--cases', type=int, default=60)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--slack', type=float, default=1.05,
                        help='fixed time = slack x the shortest time (default 1.05)')
    parser.add_argument('--motors', choices=('table-one', 'random'), default='table-one',
                        help="Table I's motor and this bench's limit kinds (default), or "
                             "random motors and limits (cover_sim.random_limits)")
    args = parser.parse_args()
    make_cases = table_one_cases if args.motors == 'table-one' else torque_cases
    cases = make_cases(args.cases, args.seed)
    short = {'min-time': [], 'fixed time': []}
    seconds = {'min-time': [], 'fixed time': []}
    for theta0, move, limits, motor in cases:
        theta3 = theta0 + move
        started = time.perf_counter()
        fastest = minimum_time(theta0, theta3, limits, motor)
        seconds['min-time'].append(time.perf_counter() - started)
        wider = search_minimum_time(theta0, theta3, limits, motor, WIDER_STARTS)
        short['min-time'].append((shortfall(fastest.t3, wider.t3), move, limits))
        t3 = round(fastest.t3 * args.slack, 6)
        started = time.perf_counter()
        mine = best_within_limits(theta0, theta3, t3, limits, motor)
        seconds['fixed time'].append(time.perf_counter() - started)
        wider = limited_optimum(theta0, theta3, t3, limits, motor, WIDER_STARTS)[0]
        # no plan where the shortest time says there is one: an infinite shortfall
        mine, wider = (math.inf if p is None else p.peaks(motor).acceleration
                       for p in (mine, wider))
        short['fixed time'].append((shortfall(mine, wider) if mine < math.inf else math.inf,
                                    move, limits))
    print(f'{args.cases} random cases ({args.motors} motors), seed {args.seed}, fixed time at '
          f'{args.slack} x the shortest time; shortfall against 81 more starts')
    for mode, rows in short.items():
        worse = [row for row in rows if row[0] > 1e-6]
        times = np.array(seconds[mode]) * 1e3
        print(f'{mode:<10} short by > 1e-6: {len(worse):3d}, by > 1e-4: '
              f'{sum(row[0] > 1e-4 for row in worse):3d}, largest {max(r[0] for r in rows):.1e}'
              f'; compute median {np.median(times):.1f} ms, p90 {np.percentile(times, 90):.1f}'
              f' ms')
        for gap, move, limits in worse:
            print(f'    {gap:.2e} short: {math.degrees(move):.1f} deg, {limits}')


if __name__ == '__main__':
    main()

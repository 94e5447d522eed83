"""plan() and the planner's settings over extreme valid input: what raises, hangs or runs
out of memory (an investigation; its findings are fixed and tested, CHANGELOG "Phases
shorter than the nanosecond grid").

Requests: moves of 1e-12-1e6 rad, durations of 1 ns-1e6 s or min-time, every method, b of
1e-12-0.5, each limit set with probability 0.35 at 1e-30-1e30 or 0.1-1e4, random motors and
modes; those PlanRequest accepts are planned, and their points built. Settings: every
planner parameter drawn within its declared range; those the planner's check accepts have
both rest moves planned, sampled and rendered as a trajectory message, as it plans ahead.
Each plan runs under a 20 s alarm (30 s for settings) and, run as below, a 5 GB address
space, so that a hang or a memory blow-up is counted rather than suffered. Prints the count
of each kind of failure and the first request of each.

Run: (ulimit -v 5000000; .venv/bin/python -W ignore bench/investigations/fuzz_plan.py
     [--settings] [--seed S] [--count N])
"""
from __future__ import annotations

import argparse
import math
import random
import signal
import time
import traceback

from cover_planner.limits import UNITS, Limits
from cover_planner.motor import MotorParameters
from cover_planner.plan import Method, PlanRequest, plan
from cover_planner.plan_cache import plan_points, rest_moves
from cover_planner.ros import messages
from cover_planner.ros.planner_node import PARAMS, Planner, _travel
from cover_planner.vibration import Mode


class Hang(Exception):
    """The alarm went off."""


def _alarm(*_) -> None:
    raise Hang()


def log_uniform(rng: random.Random, low: float, high: float) -> float:
    return 10 ** rng.uniform(math.log10(low), math.log10(high))


def random_request(rng: random.Random):
    """A PlanRequest of the module docstring's ranges, or None where it refuses it."""
    start = rng.choice([0.0, rng.uniform(-10, 10), log_uniform(rng, 1e-9, 1e6)])
    fields = dict(min_time=rng.random() < 0.4, method=rng.choice(list(Method)))
    if not fields['min_time']:
        fields['duration'] = log_uniform(rng, 1e-9, 1e6)
    if rng.random() < 0.5:
        fields['b'] = log_uniform(rng, 1e-12, 0.5)
    fields['limits'] = Limits(**{
        name: log_uniform(rng, 1e-30, 1e30) if rng.random() < 0.3 else
        log_uniform(rng, 0.1, 1e4) for name in UNITS if rng.random() < 0.35})
    if rng.random() < 0.3:
        fields['motor'] = MotorParameters(gain=log_uniform(rng, 1e-3, 1e3),
                                          time_constant=log_uniform(rng, 1e-5, 10))
    if rng.random() < 0.2:
        fields['mode'] = Mode(log_uniform(rng, 1, 500), rng.uniform(0, 0.5),
                              log_uniform(rng, 0.01, 1))
    angle = log_uniform(rng, 1e-12, 1e6) * rng.choice([-1, 1])
    try:
        return PlanRequest(start, start + angle, **fields)
    except ValueError:
        return None


def plan_request(request: PlanRequest) -> None:
    result = plan(request)
    if result.ok:
        result.points()


def random_settings(rng: random.Random):
    """Planner parameter values within their ranges, or None where its check refuses them."""
    values = {param.name: _draw(rng, param) for param in PARAMS}
    if any(param.problem(values[param.name]) for param in PARAMS):
        return None
    try:
        _travel(values)
        return values, Planner._check(values)
    except ValueError:
        return None


def _draw(rng: random.Random, param):
    if isinstance(param.default, bool):
        return rng.random() < 0.5
    if param.choices:
        return rng.choice(param.choices)
    if not isinstance(param.default, float) or rng.random() < 0.3:
        return param.default
    if param.off is not None and rng.random() < 0.1:
        return param.off
    low = -1e6 if param.low is None else param.low
    high = 1e30 if param.high is None else param.high
    if rng.random() < 0.15:
        return high
    if low >= 0.0:
        return log_uniform(rng, max(low, 1e-30), max(high, 10 * max(low, 1e-30)))
    return rng.uniform(low, min(high, 1e6))


def plan_ahead(drawn) -> None:
    values, fixed = drawn
    for request in rest_moves(values['open_position'], values['closed_position'],
                              lambda start, target: PlanRequest(start, target, **fixed)):
        _, points = plan_points(request, values['sample_period'])
        if points is not None:
            messages.to_message(points, values['joint_name'])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--settings', action='store_true', help="the planner's settings")
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--count', type=int, default=300)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    draw, run, alarm = (random_settings, plan_ahead, 30) if args.settings else \
        (random_request, plan_request, 20)
    signal.signal(signal.SIGALRM, _alarm)
    found: dict[str, list] = {}
    tried, started = 0, time.time()
    for _ in range(args.count):
        drawn = draw(rng)
        if drawn is None:
            continue
        tried += 1
        signal.alarm(alarm)
        try:
            run(drawn)
        except Hang:
            found.setdefault('hang', []).append(drawn)
        except MemoryError:
            found.setdefault('out of memory', []).append(drawn)
        except Exception as error:  # noqa: B902 (what this looks for)
            where = traceback.extract_tb(error.__traceback__)[-1]
            found.setdefault(f'{type(error).__name__}: {str(error)[:80]} at {where.name}',
                             []).append(drawn)
        finally:
            signal.alarm(0)
    print(f'seed {args.seed}: {tried} of {args.count} drawn accepted and planned in '
          f'{time.time() - started:.0f} s; failures: {sum(map(len, found.values()))}')
    for kind, cases in found.items():
        print(f'{len(cases):4d} {kind}\n     first: {cases[0]!r}')


if __name__ == '__main__':
    main()

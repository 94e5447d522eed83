"""plan(), the planner's settings and the control law's over extreme valid input: what
raises, hangs or runs out of memory (an investigation; its findings are fixed and tested,
CHANGELOG "Phases shorter than the nanosecond grid").

Requests: moves of 1e-12-1e6 rad, durations of 1 ns-1e6 s or min-time, every method, b of
1e-12-0.5, each limit set with probability 0.35 at 1e-30-1e30 or 0.1-1e4, random motors and
modes; those PlanRequest accepts are planned, and their points built. Settings: every
planner parameter drawn within its declared range; those the planner's check accepts have
both rest moves planned, sampled and rendered as a trajectory message, as it plans ahead.
Controller: every controller parameter drawn within its declared range, the control law
built from them as the node builds it, and 1.5 s of its stamped loop against the drive
(cover_sim.drive) through a move it accepts or refuses.
Each plan runs under a 20 s alarm (30 s for settings) and, run as below, a 5 GB address
space, so that a hang or a memory blow-up is counted rather than suffered. Prints the count
of each kind of failure and the first request of each.

Run: (ulimit -v 5000000; .venv/bin/python -W ignore bench/investigations/fuzz_plan.py
     [--settings | --controller] [--seed S] [--count N])
"""
from __future__ import annotations

import argparse
import math
import random
import signal
import time
import traceback

from cover_planner.codes import Refused
from cover_planner.control import CommandSchedule, ControlLaw
from cover_planner.limits import UNITS, Limits
from cover_planner.motor import MotorParameters
from cover_planner.plan import Method, PlanRequest, plan
from cover_planner.plan_cache import plan_points, rest_moves
from cover_planner.plant import Plant
from cover_planner.ros import controller_node, messages
from cover_planner.ros.planner_node import PARAMS, Planner, _travel
from cover_planner.vibration import Mode
from cover_sim.drive import Drive

#: the controller loop's epoch (ns, a system-clock-like one) and its length (s)
EPOCH, LOOP_SECONDS = 10**15, 1.5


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


def random_law(rng: random.Random):
    """Controller parameter values within their ranges and a move, or None where the law
    refuses them."""
    values = {param.name: _draw(rng, param) for param in controller_node.PARAMS}
    if any(param.problem(values[param.name]) for param in controller_node.PARAMS):
        return None
    try:
        law = ControlLaw(controller_node.control_settings(values))
    except ValueError:
        return None
    target = rng.uniform(values['min_position'], values['max_position']) or 0.1
    return law, values['rate_hz'], plan(PlanRequest(0.0, target, rng.choice(
        [0.05, 0.2, 1.0]))).points()


def run_law(drawn) -> None:
    """LOOP_SECONDS of the law's stamped loop against the drive, the move accepted (or
    refused) at its tenth period."""
    law, rate, points = drawn
    schedule, period = CommandSchedule(law), round(1e9 / rate)
    drive = Drive(Plant(MotorParameters(), Mode(30.0, 0.02, 0.3)), EPOCH)
    law.feedback(0.0, 0.0, EPOCH)
    for k in range(1, int(LOOP_SECONDS * 1e9 / period)):
        now = EPOCH + k * period
        drive.advance_to(now)
        law.feedback(drive.plant.position, drive.plant.velocity, now)
        if k == 10:
            try:
                law.accept(points, now, schedule.first_instant(now))
            except Refused:
                return
        for stamp, voltage in schedule.wake(now):
            drive.submit(voltage, stamp, now)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    which = parser.add_mutually_exclusive_group()
    which.add_argument('--settings', action='store_true', help="the planner's settings")
    which.add_argument('--controller', action='store_true', help="the control law's")
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--count', type=int, default=300)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    draw, run, alarm = (random_settings, plan_ahead, 30) if args.settings else \
        (random_law, run_law, 20) if args.controller else (random_request, plan_request, 20)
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

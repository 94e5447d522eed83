"""Per-period cost of the control law (no ROS, no DDS), and of the pieces it replaced.

    .venv/bin/python bench/bench_control.py [--repeats 5]

Prints median and p99 microseconds per control period over a whole 120 deg open
(feedback + tick), and beside it the numpy calls the controller made per period
before (PointTrajectory.sample of two times, a 2x2 ZOH by matrix product).
"""
import argparse
import math
import statistics
import time

import numpy as np

from cover_planner.control import ControlLaw, ControlSettings
from cover_planner.motor import MotorParameters
from cover_planner.plan import PlanRequest, plan
from cover_planner.plant import Plant, motor_step
from cover_planner.trajectory import profile_points

MS = 1_000_000


def law_periods() -> list[float]:
    """Seconds per period of feedback + tick over one open and 200 ms of hold."""
    points = profile_points(plan(PlanRequest(0.0, math.radians(120.0), 0.2)).profile)
    law, plant = ControlLaw(ControlSettings(), realtime=False), Plant(MotorParameters())
    law.feedback(0.0, 0.0, 0)
    law.accept(points, 0)
    costs = []
    for k in range(400):
        started = time.perf_counter()
        law.feedback(plant.position, plant.velocity, k * MS - MS // 2)  # half a period old
        command = law.tick(k * MS)
        costs.append(time.perf_counter() - started)
        plant.step(command, 1e-3)
    return costs


def step_by_matrices(motor: MotorParameters, state: np.ndarray, voltage: float,
                     duration: float) -> np.ndarray:
    a_d, b_d = motor.discretise(duration)
    return a_d @ state + b_d * voltage


def per_call(function, count=2000) -> float:
    started = time.perf_counter()
    for _ in range(count):
        function()
    return (time.perf_counter() - started) / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    repeats = parser.parse_args().repeats
    points = profile_points(plan(PlanRequest(0.0, math.radians(120.0), 0.2)).profile)
    motor = MotorParameters()
    state = np.array([0.1, 2.0])
    rows = {'control law, one period (feedback + tick)': [], 'of which: state_at, one time': [],
            'before: PointTrajectory.sample, two times': [], 'motor_step, closed form': [],
            'before: discretise + 2x2 matrix product': []}
    for _ in range(repeats):
        costs = sorted(law_periods())
        rows['control law, one period (feedback + tick)'].append(
            (statistics.median(costs), costs[int(0.99 * len(costs))]))
        for name, function in (
                ('of which: state_at, one time', lambda: points.state_at(0.1234)),
                ('before: PointTrajectory.sample, two times',
                 lambda: points.sample([0.1234, 0.1239])),
                ('motor_step, closed form', lambda: motor_step(motor, 0.1, 2.0, 5.0, 1e-3)),
                ('before: discretise + 2x2 matrix product',
                 lambda: step_by_matrices(motor, state, 5.0, 1e-3))):
            cost = per_call(function)
            rows[name].append((cost, cost))
    print(f'{"per period (us)":46s} {"median":>16s} {"p99":>16s}   ({repeats} runs: min-max)')
    for name, runs in rows.items():
        medians = [1e6 * m for m, _ in runs]
        p99s = [1e6 * p for _, p in runs]
        print(f'{name:46s} {min(medians):7.1f}-{max(medians):<7.1f} '
              f'{min(p99s):7.1f}-{max(p99s):<7.1f}')


if __name__ == '__main__':
    main()

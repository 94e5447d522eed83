"""Request latency: service call to the trajectory received by a client (cover/open, close).

The full closed loop in realtime (sim and controller at 1 kHz, as bench_loop.py), in one
process and as three processes, with the planner's defaults (closed-form optimum, 0.2 s)
and in min-time mode (Table I limits). "planned on request" turns plan-ahead off (in
one process only: the planner's PlanCache then plans every request when it comes).
Machines here are shared and noisy: compare rows of one run.
Run: .venv/bin/python bench/bench_latency.py [--cycles N] [--domain ID]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_loop import Processes  # noqa: E402
from cover_sim.closed_loop import ClosedLoop  # noqa: E402
from cover_planner.plan_cache import PlanCache  # noqa: E402

MIN_TIME = {'min_time': True}


def trips(system, cycles: int) -> np.ndarray:
    """Round trips of accepted requests, alternating open and close; each waits until the
    motion has ended and the cover is at rest (a request refused under load is skipped)."""
    recording, samples = system.client.recording, []
    for _ in range(cycles):
        for name in ('open', 'close'):
            trigger = system.client.triggers[name]
            trajectories, statuses = len(recording.trajectories), len(recording.statuses)
            system.spin_until(lambda: trigger.service_is_ready() and recording.states, 30.0)
            started = time.perf_counter()
            future = trigger.call_async(trigger.srv_type.Request())
            system.spin_until(lambda: len(recording.trajectories) > trajectories
                              or future.done(), 10.0)
            elapsed = time.perf_counter() - started
            system.spin_until(future.done, 10.0)
            if future.done() and future.result().success:
                samples.append(elapsed)
                system.spin_until(lambda: any(s['state'] in ('succeeded', 'aborted')
                                              for s in recording.statuses[statuses:]), 20.0)
            system.run_for(0.4)
    return np.array(samples)


def one_process(domain: int, cycles: int, planner: dict) -> np.ndarray:
    loop = ClosedLoop(time_mode='realtime', domain_id=domain, planner=planner)
    try:
        return trips(loop, cycles)
    finally:
        loop.close()


def processes(domain: int, cycles: int, planner_args: tuple) -> np.ndarray:
    system = Processes(domain, planner_args)
    try:
        return trips(system, cycles)
    finally:
        system.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--cycles', type=int, default=30, help='open+close pairs per row')
    parser.add_argument('--domain', type=int, default=120, help='first of two ROS domain ids')
    args = parser.parse_args()
    rows = {}
    rows['one process, optimal'] = one_process(args.domain, args.cycles, {})
    rows['one process, min-time'] = one_process(args.domain, args.cycles, MIN_TIME)
    with mock.patch.object(PlanCache, 'prepare', lambda self, *a, **k: None):
        rows['one process, min-time, planned on request'] = one_process(
            args.domain, args.cycles, MIN_TIME)
    rows['three processes, optimal'] = processes(args.domain + 1, args.cycles, ())
    rows['three processes, min-time'] = processes(
        args.domain + 1, args.cycles, ('--ros-args', '-p', 'min_time:=true'))
    print(f'{"setup (realtime, full closed loop)":<44} {"median":>8} {"p99":>8} {"max":>8}  n'
          ' (accepted requests)')
    for name, values in rows.items():
        ms = values * 1e3
        print(f'{name:<44} {np.median(ms):6.2f}ms {np.percentile(ms, 99):6.2f}ms '
              f'{ms.max():6.2f}ms  {len(ms)}')


if __name__ == '__main__':
    main()

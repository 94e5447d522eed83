"""Does the machine itself stop? The floor under every realtime figure of the deployment.

One process per CPU, pinned to it, under SCHED_FIFO (priority 90, above every thread of the
nodes), sleeps 1 ms at a time and notes each wake-up that comes more than --threshold-ms
late. Nothing of ROS runs here. A late wake-up on one CPU is that CPU busy in the kernel (this
VM's kernel does not preempt kernel code: preempt=none); one on every CPU at the same instant
is the whole machine stopped (a VM's vCPUs descheduled by its host), which no process inside
can prevent: a 1 kHz loop, its DDS traffic and its peers all stop with it.

Run: .venv/bin/python bench/bench_freeze.py [--seconds 300] [--threshold-ms 5]
(alongside a deployment or a bench, to tell its gaps from the machine's)
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import time

PRIORITY = 90
PERIOD_S = 1e-3


def watch(cpu: int, seconds: float, threshold: float, out) -> None:
    """Late wake-ups on one CPU as (monotonic time slept from, length in s)."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
        realtime = True
    except OSError:
        realtime = False
    late = []
    last = time.monotonic()
    end = last + seconds
    while last < end:
        time.sleep(PERIOD_S)
        now = time.monotonic()
        if now - last > threshold:
            late.append((last, now - last))
        last = now
    out.put((cpu, realtime, late))


def machine_wide(late: dict[int, list], threshold: float) -> list[tuple[float, float]]:
    """Intervals during which every CPU was stalled at once, longer than threshold: (start,
    length)."""
    intervals = sorted(((start, start + length) for start, length in next(iter(late.values()))))
    for other in list(late.values())[1:]:
        spans = [(s, s + length) for s, length in other]
        intervals = [(max(a, c), min(b, d)) for a, b in intervals for c, d in spans
                     if min(b, d) - max(a, c) > threshold]
    return [(a, b - a) for a, b in intervals]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=300.0)
    parser.add_argument('--threshold-ms', type=float, default=5.0)
    args = parser.parse_args()
    if args.seconds <= 0.0 or args.threshold_ms <= 1.0:
        parser.error(f'need --seconds > 0 and --threshold-ms > 1, got {args.seconds} and '
                     f'{args.threshold_ms}')
    threshold = args.threshold_ms * 1e-3
    cpus = sorted(os.sched_getaffinity(0))
    out = multiprocessing.Queue()
    workers = [multiprocessing.Process(target=watch, args=(cpu, args.seconds, threshold, out))
               for cpu in cpus]
    for worker in workers:
        worker.start()
    results = [out.get() for _ in workers]
    for worker in workers:
        worker.join()
    late = {cpu: events for cpu, _, events in sorted(results)}
    if not all(realtime for _, realtime, _ in results):
        print('note: SCHED_FIFO refused; the watchers ran with ordinary scheduling')
    print(f'{args.seconds:.0f} s, wake-ups more than {args.threshold_ms:g} ms late:')
    for cpu, events in late.items():
        lengths = sorted((length * 1e3 for _, length in events), reverse=True)
        print(f'  cpu {cpu}: {len(events)}, {sum(x > 20.0 for x in lengths)} over 20 ms; longest '
              + ', '.join(f'{x:.1f}' for x in lengths[:5]) + ' ms')
    everywhere = machine_wide(late, threshold)
    lengths = ', '.join(f'{length * 1e3:.1f}' for _, length in everywhere)
    print(f'every cpu at once: {len(everywhere)} ({lengths or "none"} ms)')
    wall = time.time() - time.monotonic()
    for start, length in everywhere:
        print(f'  at {time.strftime("%H:%M:%S", time.gmtime(start + wall))}'
              f'.{int((start + wall) % 1 * 1000):03d} UTC: {length * 1e3:.1f} ms')


if __name__ == '__main__':
    main()

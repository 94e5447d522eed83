"""Does the machine itself stop? The floor under every realtime figure of the deployment.

cover_sim/freeze.py watches every CPU (how, and what a stall on every CPU at once means);
this prints what it saw over --seconds.

Run: .venv/bin/python bench/bench_freeze.py [--seconds 300] [--threshold-ms 5]
(alongside a deployment or a bench, to tell its gaps from the machine's)
"""
from __future__ import annotations

import argparse
import time

from cover_sim.freeze import FreezeWatch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=300.0)
    parser.add_argument('--threshold-ms', type=float, default=5.0)
    args = parser.parse_args()
    if args.seconds <= 0.0 or args.threshold_ms <= 1.0:
        parser.error(f'need --seconds > 0 and --threshold-ms > 1, got {args.seconds} and '
                     f'{args.threshold_ms}')
    watcher = FreezeWatch(args.threshold_ms * 1e-3)
    with watcher:
        time.sleep(args.seconds)
    late = watcher.late
    if not all(watcher.realtime.values()):
        print('note: SCHED_FIFO refused; the watchers ran with ordinary scheduling')
    print(f'{args.seconds:.0f} s, wake-ups more than {args.threshold_ms:g} ms late:')
    for cpu, events in late.items():
        lengths = sorted((length * 1e3 for _, length in events), reverse=True)
        print(f'  cpu {cpu}: {len(events)}, {sum(x > 20.0 for x in lengths)} over 20 ms; longest '
              + ', '.join(f'{x:.1f}' for x in lengths[:5]) + ' ms')
    everywhere = watcher.stalls()
    lengths = ', '.join(f'{length * 1e3:.1f}' for _, length in everywhere)
    print(f'every cpu at once: {len(everywhere)} ({lengths or "none"} ms)')
    wall = time.time() - time.monotonic()
    for start, length in everywhere:
        print(f'  at {time.strftime("%H:%M:%S", time.gmtime(start + wall))}'
              f'.{int((start + wall) % 1 * 1000):03d} UTC: {length * 1e3:.1f} ms')


if __name__ == '__main__':
    main()

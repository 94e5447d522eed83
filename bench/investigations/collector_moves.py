"""What a full garbage collection in the controller and the sim does to a realtime move, and
what freezing the start-up's objects (node_main.run) leaves of it. Consecutive moves of the
deployment (separate processes, defaults, realtime) beside cover_sim/freeze.py's watchers,
while a thread in each of the two nodes forces a full collection every --every s: first as
the nodes run (frozen), then as they ran before the freeze (each collection unfreezes the
objects, collects and freezes them again). Per pass: the collections' times and each move's
tracking, periods and the machine's stops (to show that the machine was there).

The thread enters the nodes through a sitecustomize module on PYTHONPATH, written to a
temporary folder: this investigation's only way into the console scripts' processes.

Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=161
.venv/bin/python bench/investigations/collector_moves.py [--moves 40] [--every 0.7]
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from cover_sim.deployment import Deployment, consecutive_moves
from cover_sim.freeze import FreezeWatch

THRESHOLD_S, PERIOD_S, SHOWN_STOP_S = 0.003, 0.005, 0.005  # as machine_away.py
#: the nodes the collections run in, by their console scripts' names
NODES = ('controller', 'sim')

SITECUSTOMIZE = '''
import gc, os, sys, threading, time
if os.path.basename(sys.argv[0]) in {nodes!r}:
    def collect():
        log = open(os.path.join({folder!r}, f'{{os.path.basename(sys.argv[0])}}.txt'), 'a',
                   buffering=1)
        time.sleep(3.0)  # past start-up, where node_main.run freezes
        while True:
            time.sleep({every!r})
            started = time.perf_counter()
            if {unfrozen!r}:
                gc.unfreeze()
            walked = len(gc.get_objects())
            gc.collect()
            if {unfrozen!r}:
                gc.freeze()
            log.write(f'{{walked}} {{(time.perf_counter() - started) * 1e3:.2f}}\\n')
    threading.Thread(target=collect, daemon=True).start()
'''


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--moves', type=int, default=40)
    parser.add_argument('--every', type=float, default=0.7)
    args = parser.parse_args()
    if args.moves < 1:
        parser.error(f'--moves must be at least 1, got {args.moves}')
    if not args.every > 0.0:
        parser.error(f'--every must be > 0 s, got {args.every}')
    domain = int(os.environ.get('ROS_DOMAIN_ID', '161'))
    for unfrozen in (False, True):
        kind = 'unfrozen (as before the freeze)' if unfrozen else 'frozen (as the nodes run)'
        print(f'--- {kind}')
        run_pass(domain, args.moves, args.every, unfrozen)


def run_pass(domain: int, moves: int, every: float, unfrozen: bool) -> None:
    folder = Path(tempfile.mkdtemp())
    (folder / 'sitecustomize.py').write_text(SITECUSTOMIZE.format(
        nodes=NODES, folder=str(folder), every=every, unfrozen=unfrozen))
    path = os.environ.get('PYTHONPATH')
    os.environ['PYTHONPATH'] = os.pathsep.join(filter(None, (str(folder), path)))
    errors, periods = [], []
    try:
        with FreezeWatch(THRESHOLD_S, PERIOD_S) as watch, \
                Deployment(domain, folder) as deployment:
            deployment.start()
            for move in consecutive_moves(deployment, moves):
                start, end = move.data['t_request'], move.data['t_done']
                stops = [round(length * 1e3, 1) for _, length in
                         watch.stalls(start, end, SHOWN_STOP_S, every_cpu=False)]
                print(f'{move.line()[:62]} steal {watch.stolen(start, end):5.1%}  '
                      f'stops {stops} ms', flush=True)
                errors.append(move.tracking_error_deg)
                periods.append(move.data['control_periods'])
    finally:
        if path is None:
            os.environ.pop('PYTHONPATH')
        else:
            os.environ['PYTHONPATH'] = path
    for node in NODES:
        lines = (folder / f'{node}.txt').read_text().split()
        walked, times = [int(v) for v in lines[::2]], [float(v) for v in lines[1::2]]
        print(f'{node}: {len(times)} collections of {min(walked)}-{max(walked)} objects, '
              f'{min(times):.2f}-{max(times):.2f} ms')
    print(f'moves: tracking median {statistics.median(errors):.4f} deg, worst '
          f'{max(errors):.4f} deg; control periods {min(periods)}-{max(periods)}')


if __name__ == '__main__':
    main()

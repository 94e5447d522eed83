"""Which realtime moves did the machine spoil? Consecutive moves of the deployment (separate
processes, defaults, realtime) beside cover_sim/freeze.py's watchers: each move's tracking
and late periods, the host's steal share over it and every stop of a CPU over 5 ms in it,
then how the moves the tests would try again (FreezeWatch.away) compare with the rest.

Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=160
.venv/bin/python bench/investigations/machine_away.py [--moves 80]
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from cover_sim.deployment import Deployment, consecutive_moves
from cover_sim.freeze import FreezeWatch

THRESHOLD_S, PERIOD_S, SHOWN_STOP_S = 0.003, 0.005, 0.005  # as test/conftest.py's watch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--moves', type=int, default=80)
    args = parser.parse_args()
    if args.moves < 1:
        parser.error(f'--moves must be at least 1, got {args.moves}')
    domain = int(os.environ.get('ROS_DOMAIN_ID', '160'))
    spoiled, kept = [], []
    with FreezeWatch(THRESHOLD_S, PERIOD_S) as watch, \
            Deployment(domain, Path(tempfile.mkdtemp())) as deployment:
        deployment.start()
        for move in consecutive_moves(deployment, args.moves):
            start, end = move.data['t_request'], move.data['t_done']
            away = watch.away(start, end)
            stops = [round(length * 1e3, 1) for _, length in
                     watch.stalls(start, end, SHOWN_STOP_S, every_cpu=False)]
            print(f'{move.line()[:62]} steal {watch.stolen(start, end):5.1%}  stops {stops} ms'
                  + (f'  away: {away}' if away else ''), flush=True)
            (spoiled if away else kept).append(move.tracking_error_deg)
        time.sleep(0.1)
    for name, errors in (('the machine away', spoiled), ('the machine there', kept)):
        if errors:
            print(f'{name}: {len(errors)} moves, tracking median {statistics.median(errors):.4f}'
                  f' deg, worst {max(errors):.4f} deg')


if __name__ == '__main__':
    main()

"""Residual vibration measured in closed loop, realtime, the three executables as separate
processes (doc/vibration.md): the sim carries the example mode (30 Hz, zeta 0.02, L 0.3 m; the
paper gives none), the planner plans rigid or for that mode.

    .venv/bin/python bench/bench_vibration_moves.py [--moves 6] [--plans aware] [--busy 2]
        [--io] [--controller motor_learning=false ...]

--busy N runs N busy loops (one Python process each) beside the deployment for the moves.
--io shell runs a bystander that writes 200 MB files with fsync (dd) and starts 50 short
processes (bash), as a logger or a recorder on the same computer does: the kernel paths it
takes stall even the SCHED_FIFO loops here by 3-12 ms (bench_freeze.py beside it: 135
wake-ups over 3 ms in 20 s). --io python does the same from a Python process, whose forks
copy a larger process: harsher.

Residual: max |q| over [t3, t3 + 0.5 s] after the trajectory's start, from
cover/tip_deflection as a client process receives it (interface.md).
"""
import argparse
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
from bench_loop import Processes  # noqa: E402

DOMAIN = 95
#: --io's bystanders, given the file they write: 200 MB written and synced, 50 short
#: processes started, again
IO_BYSTANDERS = {'shell': ['bash', '-c', '''
while true; do
    dd if=/dev/zero of="$0" bs=1M count=200 conv=fsync status=none
    for i in $(seq 50); do /bin/true; done
    rm -f "$0"
done
'''], 'python': [sys.executable, '-c', '''
import os, subprocess, sys
block, path = bytes(1 << 20), sys.argv[1]
while True:
    with open(path, 'wb') as file:
        for _ in range(200):
            file.write(block)
        file.flush()
        os.fsync(file.fileno())
    for _ in range(50):
        subprocess.run(['true'])
    os.remove(path)
''']}
MODE = ('-p', 'mode_frequency:=30.0', '-p', 'mode_damping:=0.02', '-p', 'mode_lever:=0.3')


def measure(planner_mode: bool, moves: int, controller: tuple = ()
            ) -> list[tuple[str, str, float, float, str]]:
    """(move, state, max tracking error deg, residual um, UTC time at its end) of alternating
    opens and closes; the times match a move to bench_freeze's stalls of the machine."""
    ros = ('--ros-args',)
    system = Processes(DOMAIN, planner_args=ros + MODE if planner_mode else (),
                       sim_args=ros + MODE,
                       controller_args=ros + tuple(a for p in controller for a in ('-p', p)))
    rows = []
    try:
        for index in range(moves):
            name = ('open', 'close')[index % 2]
            report = system.move(name, settle=0.6)
            if report.status is None:
                rows.append((name, report.response.message, math.nan, math.nan, utc()))
                continue
            rows.append((name, report.status['state'],
                         math.degrees(report.value('max_tracking_error_rad')),
                         report.residual_vibration * 1e6, utc()))
            system.run_for(1.5)  # let the rigid plan's ringing decay before the next move
    finally:
        system.close()
    return rows


def utc() -> str:
    return time.strftime('%H:%M:%S', time.gmtime())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--moves', type=int, default=6)
    parser.add_argument('--plans', choices=('both', 'aware', 'rigid'), default='both')
    parser.add_argument('--busy', type=int, default=0, help='busy loops beside the moves')
    parser.add_argument('--io', choices=sorted(IO_BYSTANDERS),
                        help='a disk-writing bystander beside them')
    parser.add_argument('--controller', nargs='*', default=[], metavar='NAME=VALUE',
                        help='controller parameters, e.g. motor_learning=false')
    args = parser.parse_args()
    plans = [(label, aware) for label, aware in (('aware', True), ('rigid', False))
             if args.plans in ('both', label)]
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(args.busy)]
    folder = tempfile.mkdtemp(prefix='bench_io_')  # on the disk /tmp is on, not in memory
    if args.io:
        busy.append(subprocess.Popen(IO_BYSTANDERS[args.io] +
                                     [os.path.join(folder, 'bystander')]))
    load = os.getloadavg()[0]
    try:
        print(f'{"plan":<7} {"move":<6} {"state":<10} {"max track err (deg)":>19} '
              f'{"residual (um)":>14}  end (UTC)', flush=True)
        for label, aware in plans:
            rows = measure(aware, args.moves,
                           tuple(setting.replace('=', ':=', 1) for setting in args.controller))
            for name, state, error, residual, ended in rows:
                print(f'{label:<7} {name:<6} {state:<10} {error:19.4f} {residual:14.2f}  {ended}',
                      flush=True)
            residuals = [r for _, _, _, r, _ in rows]
            print(f'{label}: residual median {statistics.median(residuals):.2f} um, max '
                  f'{max(residuals):.2f} um, {sum(r > 5.0 for r in residuals)} of {len(rows)} '
                  f'above 5 um; max tracking {max(e for _, _, e, _, _ in rows):.4f} deg')
    finally:
        for process in busy:
            process.kill()
            process.wait()
        shutil.rmtree(folder)
    print(f'three processes, realtime, {args.busy} busy loops, I/O bystander '
          f'{args.io or "none"}; load average {load:.2f} before, '
          f'{os.getloadavg()[0]:.2f} after; requirement: residual <= 5 um')


if __name__ == '__main__':
    main()

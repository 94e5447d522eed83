"""Plans made in cover-system's one process while the cover moves: what the control sees.

cover-system holds the planner, the controller and the sim in one process. A parameter
change makes the planner plan both rest moves again (plan-ahead), on the executor's thread;
in min-time mode under Table I that is two min-time searches, about 10 ms of Python each,
while the controller's and the sim's threads run at 1 kHz beside it. Each round makes two
moves, one quiet and one during which the tuner client sets the planner's max_voltage (to
alternate values, so that each set is a change) 0.08 s after the move began; the two kinds
take turns at opening and closing. The planner makes such plans once the motion has ended
(planner_node.Planner._prepare): the two kinds should not differ. Per move:
the controller's late periods (from cover/motion_status), the least lead with which a
voltage command reached the monitor before the instant it is stamped for, the commands
that arrived after it, and the tracking error; then the medians and worst of each kind.
Machines here are shared and noisy: compare the two kinds within one run.
Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python
     bench/bench_plan_system.py [--rounds 10] [--domain 161]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from cover_sim.deployment import Deployment, Move

#: min-time under Table I: each parameter change plans two min-time moves ahead
PARAMETERS = {'planner': {'min_time': True, 'max_voltage': 24.0, 'max_torque': 1.27}}
VOLTAGES = (23.5, 24.0)  # V: what the tuner sets in turn (each a change)


def tuned_move(deployment: Deployment, tuner, voltage: float) -> tuple[Move, float]:
    """A move with max_voltage set mid-move; the move, and how long the set call took."""
    took = []

    def during() -> float:
        tuner.send(cmd='set', node='planner', name='max_voltage', value=voltage)
        answer = tuner.expect('set', timeout=30.0)
        if answer is None or not answer['ok']:
            raise RuntimeError(f'max_voltage not set: {answer}')
        took.append(answer['t_answered'] - answer['t_sent'])
        return answer['t_sent']

    return deployment.move(during=during), took[0]


def row(kind: str, moves: list[Move]) -> str:
    late = [m.data['late_periods'] for m in moves]
    lead = [m.data['min_command_lead_s'] * 1e3 for m in moves]
    error = [m.tracking_error_deg for m in moves]
    return (f'{kind:<28} {len(moves):3d} moves, {sum(m.succeeded for m in moves):3d} succeeded; '
            f'late periods median {statistics.median(late):.0f} max {max(late)}; least '
            f'command lead median {statistics.median(lead):.2f} ms min {min(lead):.2f} ms; '
            f'late commands {sum(m.data["late_commands"] for m in moves)}; tracking median '
            f'{statistics.median(error):.4f} max {max(error):.4f} deg')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rounds', type=int, default=10)
    parser.add_argument('--domain', type=int, default=161)
    args = parser.parse_args()
    quiet, tuned, calls = [], [], []
    with tempfile.TemporaryDirectory() as logs, \
            Deployment(args.domain, Path(logs), parameters=PARAMETERS) as deployment:
        deployment.start(system=True)
        tuner = deployment.tuner('planner')
        for index in range(args.rounds):
            # the kinds take turns at opening and closing
            for kind in (('quiet', 'tuned') if index % 2 else ('tuned', 'quiet')):
                if kind == 'quiet':
                    done = deployment.move()
                    quiet.append(done)
                else:
                    done, took = tuned_move(deployment, tuner, VOLTAGES[index % 2])
                    tuned.append(done)
                    calls.append(took)
                print(f'{index:3d} {kind:<6} {done.line()}  least lead '
                      f'{done.data["min_command_lead_s"] * 1e3:.2f} ms', flush=True)
    print()
    print(row('quiet', quiet))
    print(row('max_voltage set mid-move', tuned))
    print(f'set_parameters answered in median {statistics.median(calls) * 1e3:.1f} ms, '
          f'max {max(calls) * 1e3:.1f} ms')


if __name__ == '__main__':
    main()

"""Plans made in cover-system's one process at rest: how close the controller's commands
then come to their instants, at the drive.

cover-system holds the planner, the controller and the sim in one process. At rest a
parameter change has the planner plan both rest moves at once (in its worker process,
cover_planner.plan_worker, since the worker came). Here each is min-time under 9 V and
1.27 N m, where the voltage binds: the SLSQP search, about 8-13 ms a plan. The tuner
client sets the planner's max_voltage to 8.9 and 9.0 V in turn every --every s; the
controller runs at full rate at rest (idle_rate_hz 0, so that its 1 kHz thread runs beside
the plans: at its default 20 Hz a plan rarely meets a period). The rates client records
/diagnostics and the voltage commands. The figures to go by are the drive's, from the sim's
/diagnostics each second: the least lead of a command at its arrival
(least_command_lead_s) and the commands late, in the 1 s windows that held a set's plans
against the others; and the controller's, from its /diagnostics: its worst lateness
(worst_lateness_s, its latest wake after a grid instant) and its late periods. Also
printed, the longest gap between commands as the client received them in the WINDOW after
each set against the same window a second later: that is the client's reception too, which
the machine's load delays (doc/performance.md). Machines here are shared and noisy: compare
the kinds within one run.
Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python
     bench/bench_plan_rest.py [--sets 20] [--every 2.0] [--domain 162]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from cover_sim.deployment import Deployment

PARAMETERS = {'planner': {'min_time': True, 'max_voltage': 9.0, 'max_torque': 1.27},
              'controller': {'idle_rate_hz': 0.0}}
VOLTAGES = (8.9, 9.0)  # V: what the tuner sets in turn (each a change)
#: s after a set that hold its plans (two searches, ~20 ms), and where the quiet window starts
WINDOW, QUIET_AFTER = 0.2, 1.0


def longest_gap(times: list[float], start: float) -> float:
    """The longest gap between arrivals within [start, start + WINDOW], in s."""
    inside = [t for t in times if start <= t <= start + WINDOW]
    return max((b - a for a, b in zip(inside, inside[1:])), default=float('nan'))


def late_commands(times: list[float], leads: list[float], start: float) -> int:
    """How many commands within [start, start + WINDOW] arrived after their stamp."""
    return sum(1 for t, lead in zip(times, leads) if start <= t <= start + WINDOW and lead < 0)


def row(kind: str, gaps: list[float], late: list[int]) -> str:
    ms = sorted(gap * 1e3 for gap in gaps)
    return (f'{kind:<24} {len(ms):3d} windows of {WINDOW * 1e3:.0f} ms; longest gap between '
            f'commands median {statistics.median(ms):.2f} ms, max {ms[-1]:.2f} ms; '
            f'{sum(late)} commands after their stamp')


def windows(diagnostics: list[list], node: str, sets: list[float]) -> dict[str, list]:
    """A node's /diagnostics values, one per 1 s window, as (values, the window before's
    values), split into the windows that held a set's plans and the others."""
    reports = [(t, values) for t, name, values in diagnostics if name == node]
    kinds: dict[str, list] = {'with plans': [], 'without': []}
    for (t, values), (_, before) in zip(reports[1:], reports):
        planned = any(t - 1.0 <= s <= t for s in sets)
        kinds['with plans' if planned else 'without'].append((values, before))
    return kinds


#: the figures each node reports per 1 s window: (node, its label, the value key (s), which
#: end of the sorted values is the worst, the counter key of what went wrong)
FIGURES = (('/sim', 'drive', 'least_command_lead_s', 'least', 'commands_late'),
           ('/controller', 'controller', 'worst_lateness_s', 'max', 'late_periods'))


def figure_rows(diagnostics: list[list], sets: list[float]) -> list[str]:
    """Each node's own figures in the 1 s windows of its /diagnostics that held a set's plans
    against the others: the drive's least lead of a command at its arrival (3 ms less the
    controller's worst lateness, as the drive sees it) and its commands that came after
    their stamp; the controller's worst lateness (its latest wake after a grid instant) and
    its late periods."""
    lines = []
    for node, label, key, worst, counter in FIGURES:
        for kind, reports in windows(diagnostics, node, sets).items():
            values = sorted(float(report[key]) * 1e3 for report, _ in reports)
            count = sum(int(report[counter]) - int(before[counter]) for report, before in reports)
            lines.append(f'{label}, 1 s windows {kind:<10}: {len(values):3d}; {key} median '
                         f'{statistics.median(values):.3f} ms, {worst} '
                         f'{values[0 if worst == "least" else -1]:.3f} ms; {count} {counter}')
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--sets', type=int, default=20)
    parser.add_argument('--every', type=float, default=2.0, help='s between sets')
    parser.add_argument('--domain', type=int, default=162)
    args = parser.parse_args()
    sets = []
    with tempfile.TemporaryDirectory() as logs, \
            Deployment(args.domain, Path(logs), parameters=PARAMETERS) as deployment:
        deployment.start(system=True)
        tuner = deployment.tuner('planner')
        rates = deployment.start_client('rates')
        rates.send(cmd='record', seconds=(args.sets + 1) * args.every + 1.0)
        time.sleep(args.every)
        for index in range(args.sets):
            tuner.send(cmd='set', node='planner', name='max_voltage',
                       value=VOLTAGES[index % 2])
            answer = tuner.expect('set', timeout=30.0)
            if answer is None or not answer['ok']:
                raise RuntimeError(f'max_voltage not set: {answer}')
            sets.append(answer['t_sent'])
            time.sleep(args.every)
        recorded = rates.expect('rates', timeout=60.0)
    commands, leads = recorded['commands'], recorded['leads']
    print(f'{args.sets} sets of max_voltage every {args.every} s, each planning two min-time '
          f'moves under 9 V; {len(commands)} commands')
    for kind, offset in (('after a set (plans)', 0.0), ('a second later (quiet)', QUIET_AFTER)):
        print(row(kind, [longest_gap(commands, t + offset) for t in sets],
                  [late_commands(commands, leads, t + offset) for t in sets]))
    print('\n'.join(figure_rows(recorded['diagnostics'], sets)))


if __name__ == '__main__':
    main()

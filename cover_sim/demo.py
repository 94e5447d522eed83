"""cover-demo: open and close the cover in closed loop, print the figures, plot Fig. 7-9.

Starts planner, controller and sim in one process (simulated time unless
--realtime), calls cover/open from a client node, waits for `succeeded`,
then cover/close, and writes planned-against-measured plots.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from cover_sim.closed_loop import ClosedLoop, MoveReport
from cover_planner.motor import MotorParameters


def tracking_rows(report: MoveReport, motor: MotorParameters) -> tuple:
    """Times, planned and measured (position, velocity, acceleration) over the motion."""
    points = report.points
    rows = report.measured()
    rows = rows[rows[:, 0] <= points.duration + 0.1]
    t = rows[:, 0]
    planned = np.array(points.sample(t))
    # the sim reports effort = J alpha + f omega (eq. 21), so alpha follows exactly
    alpha = (rows[:, 3] - motor.damping * rows[:, 2]) / motor.inertia
    return t, planned, np.array([rows[:, 1], rows[:, 2], alpha])


def summarise(name: str, report: MoveReport, loop: ClosedLoop) -> dict:
    points = report.points
    start, end = report.start, report.start + points.duration
    sent = np.array([(t, v) for t, v in loop.client.recording.voltages if start <= t <= end])
    return {
        'move': name,
        'state': report.status['state'],
        'duration_s': points.duration,
        'peak_accel_deg_s2': math.degrees(points.peak_acceleration()),
        'max_tracking_error_deg': math.degrees(report.value('max_tracking_error_rad')),
        'final_error_deg': math.degrees(report.final_error(points.duration + 0.1)),
        'peak_voltage_v': float(np.abs(sent[:, 1]).max()),
        # the controller's count of control periods from the start until it declared success
        'control_rate_hz': report.value('control_periods') / (report.value('received') - start),
    }


def print_table(rows: list[dict], mode: str) -> None:
    print(f'closed loop, {mode} time')
    print(f'{"move":<6} {"state":<10} {"t3 (s)":>8} {"peak acc (deg/s^2)":>19} '
          f'{"max track err (deg)":>20} {"final err (deg)":>16} {"peak u (V)":>11} '
          f'{"rate (Hz)":>10}')
    for r in rows:
        print(f'{r["move"]:<6} {r["state"]:<10} {r["duration_s"]:>8.4f} '
              f'{r["peak_accel_deg_s2"]:>19,.0f} {r["max_tracking_error_deg"]:>20.5f} '
              f'{r["final_error_deg"]:>16.2e} {r["peak_voltage_v"]:>11.3f} '
              f'{r["control_rate_hz"]:>10.1f}')


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='cover-demo', description=__doc__)
    parser.add_argument('--realtime', action='store_true', help='wall-clock time, as hardware')
    parser.add_argument('--no-feedforward', action='store_true', help="the paper's pure PID")
    parser.add_argument('--min-time', action='store_true', help='open as fast as Table I allows')
    parser.add_argument('--out', default='out', help='folder for the plots (default out/)')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mode = 'realtime' if args.realtime else 'simulated'
    loop = ClosedLoop(time_mode=mode, planner={'min_time': args.min_time},
                      controller={'feedforward': not args.no_feedforward})
    rows = []
    try:
        for name in ('open', 'close'):
            report = loop.move(name)
            if not report.response.success or report.status['state'] != 'succeeded':
                print(f'cover/{name} failed: {report.response.message} '
                      f'{report.status and report.status["message"]}', file=sys.stderr)
                return 1
            rows.append(summarise(name, report, loop))
            from cover_planner.figures import plot_tracking
            t, planned, measured = tracking_rows(report, MotorParameters())
            plot_tracking(str(out / f'fig7-9_{name}.png'), t, planned, measured,
                          title=f'cover/{name}, {mode} time')
    finally:
        loop.close()
    print_table(rows, mode)
    print(f'plots: {out / "fig7-9_open.png"}, {out / "fig7-9_close.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

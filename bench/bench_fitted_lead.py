"""What the longer lead after the motor is confirmed buys, in the pure loop (no ROS): the
package's CommandSchedule and ControlLaw against the sim's Drive and Plant on one clock, as
bench_lead.py, over two moves: a mode-aware 120 deg open, which starts at command_lead (3 ms)
and in which the on-line fit confirms the motor (the lead then grows to the fitted one), then
the close, which starts at each of --fitted-leads, through one stall of --stalls ms
somewhere in it (--in-first: in the first move instead, after its first 20 ms). The motor
is each of the nine corners K1 x {1 - s, 1, 1 + s} x Tm x {1 - s, 1, 1 + s} (--spread s),
feedback positions with --noise rad of Gaussian noise.

    .venv/bin/python bench/bench_fitted_lead.py [--spread 0.1] [--noise 1e-5]
        [--stalls 0 4 6] [--fitted-leads 3 8] [--in-first]

Prints per stall and fitted lead: the worst residual (um) of the first move over corners
and seeds, and the worst and median of the second.
"""
import argparse
import math
import random
import statistics
from dataclasses import replace

from bench_lead import MODE, MS, T0, drive_to
from cover_planner.control import CommandSchedule, ControlLaw, ControlSettings
from cover_planner.motor import MotorParameters
from cover_planner.plan import PlanRequest, plan
from cover_planner.plant import Plant
from cover_sim.drive import Drive

MOVE = math.radians(120.0)
#: the periods each move starts at, and the last one
STARTS, PERIODS = (100, 1500), 2600


def moves(motor, fitted_lead_ms, stall_ms, noise, seed, plans, in_first=False):
    """The residuals (m) of the two moves; the controller wakes up to 300 us late, commands
    reach the drive 300 us after they are sent."""
    rng = random.Random(seed)
    law = ControlLaw(ControlSettings(fitted_command_lead=fitted_lead_ms * 1e-3))
    schedule = CommandSchedule(law)
    drive = Drive(Plant(motor, MODE), T0)
    law.feedback(0.0, 0.0, T0)
    in_flight, tips, windows = [], [], []
    stall_at = STARTS[0 if in_first else 1] + rng.randint(20, 180)
    for k in range(1, PERIODS):
        now = T0 + k * MS
        drive_to(drive, in_flight, tips, now)
        law.feedback(drive.plant.position + rng.gauss(0.0, noise), drive.plant.velocity, now)
        if stall_at <= k < stall_at + stall_ms:
            continue  # the controller's process is stopped; the drive goes on
        wake = now + rng.randint(0, 300_000)
        if k in STARTS:
            points = plans[STARTS.index(k)]
            start = schedule.first_instant(wake)
            law.accept(points, wake, start)
            windows.append(start + round(points.duration * 1e9))
        for at, voltage in schedule.wake(wake):
            in_flight.append((wake + 300_000, at, voltage))
    return [max(abs(q) for t, q in tips if end <= t <= end + 500 * MS) for end in windows]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--spread', type=float, default=0.1)
    parser.add_argument('--noise', type=float, default=0.0, help='position noise (rad)')
    parser.add_argument('--stalls', type=int, nargs='+', default=[0, 4, 6])
    parser.add_argument('--fitted-leads', type=float, nargs='+', default=[3, 8])
    parser.add_argument('--seeds', type=int, default=2)
    parser.add_argument('--in-first', action='store_true', help='the stall in the first move')
    args = parser.parse_args()
    plans = [plan(PlanRequest(a, b, 0.2, mode=MODE)).vibration.points
             for a, b in ((0.0, MOVE), (MOVE, 0.0))]
    base, s = MotorParameters(), args.spread
    corners = [replace(base, gain=base.gain * k, time_constant=base.time_constant * t)
               for k in (1 - s, 1, 1 + s) for t in (1 - s, 1, 1 + s)]
    print(f'nine corners at +-{s:g}, noise {args.noise:g} rad, {args.seeds} seeds; '
          f'residual um: first move, second move')
    for stall in args.stalls:
        for lead in args.fitted_leads:
            runs = [moves(m, lead, stall, args.noise, seed, plans, args.in_first)
                    for m in corners for seed in range(args.seeds)]
            second = [r[1] * 1e6 for r in runs]
            print(f'stall {stall:2d} ms, fitted lead {lead:g} ms: first max '
                  f'{max(r[0] for r in runs) * 1e6:8.2f}; second max {max(second):8.2f}, '
                  f'median {statistics.median(second):6.2f}', flush=True)


if __name__ == '__main__':
    main()

"""What the command lead buys and costs, in the pure loop (no ROS): the package's
CommandSchedule and ControlLaw against the sim's Drive and Plant on one clock, the
controller waking up to --jitter after each grid instant, commands delivered --delivery
later, the machine stalling for --stall ms once mid-move; each lead with the motor as
modelled and with K1 10 % above the model.

    .venv/bin/python bench/bench_lead.py [--leads 0 1 2 3 5 8] [--stall 4]

Prints per lead: residual vibration (um) and max tracking error (deg) of the mode-aware
120 deg open, and commands late at the drive.
"""
import argparse
import math
import random

from cover_planner.control import CommandSchedule, ControlLaw, ControlSettings
from cover_planner.motor import MotorParameters
from cover_planner.plan import PlanRequest, plan
from cover_planner.plant import Plant
from cover_planner.vibration import Mode
from cover_sim.drive import Drive

MS = 1_000_000
T0 = 10**15
MODE = Mode(30.0, 0.02, 0.3)


def move(points, lead_ms, motor, jitter_us, delivery_us, stall_ms, seed):
    rng = random.Random(seed)
    # one lead throughout: not the longer one once the fit has confirmed the motor
    law = ControlLaw(ControlSettings(command_lead=lead_ms * 1e-3,
                                     fitted_command_lead=lead_ms * 1e-3))
    schedule = CommandSchedule(law)
    drive = Drive(Plant(motor, MODE), T0)
    law.feedback(0.0, 0.0, T0)
    in_flight, tips, start = [], [], None
    stall_at = 100 + rng.randint(20, 180)  # somewhere in the move
    for k in range(1, 1000):
        now = T0 + k * MS
        drive_to(drive, in_flight, tips, now)
        law.feedback(drive.plant.position, drive.plant.velocity, now)
        if stall_at <= k < stall_at + stall_ms:
            continue  # the controller's process is stopped; the drive goes on
        wake = now + rng.randint(0, jitter_us * 1000)
        if k == 100:
            start = schedule.first_instant(wake)
            law.accept(points, wake, start)
        for at, voltage in schedule.wake(wake):
            in_flight.append((wake + delivery_us * 1000, at, voltage))
    end = start + round(points.duration * 1e9)
    residual = max(abs(q) for t, q in tips if end <= t <= end + 500 * MS)
    return residual, math.degrees(law.motion.max_error), drive.late


def drive_to(drive, in_flight, tips, now):
    """The drive's step to now: the commands in flight that arrived, then the tip's
    deflection recorded."""
    for item in [i for i in in_flight if i[0] <= now]:
        in_flight.remove(item)
        drive.submit(item[2], item[1], item[0])
    drive.advance_to(now)
    tips.append((now, drive.plant.deflection))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--leads', type=float, nargs='+', default=[0, 1, 2, 3, 5, 8])
    parser.add_argument('--jitter', type=int, default=300, help='wake jitter (us)')
    parser.add_argument('--delivery', type=int, default=300, help='delivery delay (us)')
    parser.add_argument('--stall', type=int, default=0, help='one stall mid-move (ms)')
    parser.add_argument('--seeds', type=int, default=5)
    args = parser.parse_args()
    points = plan(PlanRequest(0.0, math.radians(120.0), 0.2, mode=MODE)).vibration.points
    motors = {'model': MotorParameters(), 'K1 +10 %': MotorParameters(gain=1.87)}
    print(f'jitter {args.jitter} us, delivery {args.delivery} us, stall {args.stall} ms, '
          f'{args.seeds} seeds; residual um (max over seeds), tracking deg (max), late')
    print(f'{"lead ms":>7} ' + ' '.join(f'{name:>28}' for name in motors))
    for lead in args.leads:
        cells = []
        for motor in motors.values():
            runs = [move(points, lead, motor, args.jitter, args.delivery, args.stall, seed)
                    for seed in range(args.seeds)]
            cells.append(f'{max(r[0] for r in runs) * 1e6:9.2f} {max(r[1] for r in runs):9.4f} '
                         f'{max(r[2] for r in runs):8d}')
        print(f'{lead:7g} ' + ' '.join(f'{c:>28}' for c in cells))


if __name__ == '__main__':
    main()

"""cover-plan: plan one move offline, print its numbers, write CSV and the paper's figures.

Angles on the command line and in the table are in degrees, as people read
them; limits, JSON and CSV are SI (rad, s, V, N m).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from typing import Optional, Sequence

import numpy as np

from cover_planner.codes import coded
from cover_planner.limits import UNITS, Limits
from cover_planner.plan import PAPER_B, PAPER_DURATION, Method, PlanRequest, PlanResult, plan
from cover_planner.profile import paper_duration_floor, paper_profile
from cover_planner.vibration import DEFAULT_DAMPING, DEFAULT_FREQUENCY_TOLERANCE, DEFAULT_LEVER, \
    DEFAULT_MAX_RESIDUAL, Mode, deflection, peak_deflection

#: --csv samples the reconstruction at most this far apart (interface.md)
CSV_SPACING = 2e-4
#: the move planned may differ from --angle-deg by this (rad) in floats, no more
ANGLE_TOLERANCE = 1e-9
#: --csv writes at most this many rows (about 2 GB; 2,000 s of trajectory)
MAX_CSV_ROWS = 10_000_000
MODE_OPTIONS = (('mode-frequency', 'HZ', None, "the cover's first mode (Hz); without it the "
                 'plan is rigid'),
                ('mode-damping', 'Z', DEFAULT_DAMPING, 'damping ratio zeta of the mode'),
                ('mode-lever', 'M', DEFAULT_LEVER, 'effective lever L of the mode (m)'),
                ('max-residual', 'M', DEFAULT_MAX_RESIDUAL, 'bound on the residual vibration '
                 'A (m)'),
                ('frequency-tolerance', 'F', DEFAULT_FREQUENCY_TOLERANCE,
                 'relative half-width of the band the bound must hold over'))


#: a negative number as an option's value, exponents included ('-1e2'): argparse's own
#: pattern (3.11, 3.12) takes '-1e2' for an option and says "expected one argument"
NEGATIVE_NUMBER = re.compile(r'^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$')


class OneLineParser(argparse.ArgumentParser):
    """Bad options end with status 2 and one line on standard error, 'PROG: error: ...';
    negative numbers in any float notation are values."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        raise SystemExit(2)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'not a finite number: {text!r}')
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog='cover-plan', description=__doc__)
    parser.add_argument('--angle-deg', type=_number, required=True,
                        help='signed move, target - start (deg)')
    parser.add_argument('--start-deg', type=_number, default=0.0, help='start angle (deg)')
    parser.add_argument('--duration', type=_number, default=None,
                        help=f't3 in s (default {PAPER_DURATION}; not with --min-time)')
    parser.add_argument('--method', default=Method.OPTIMAL.value,
                        choices=['optimal', 'search', 'paper-b', 'paper_b'])
    parser.add_argument('--b', type=_number, default=None,
                        help=f't1/t3 of method paper-b (default {PAPER_B})')
    for name, unit in UNITS.items():
        parser.add_argument(f'--max-{name}', type=_number, default=None, metavar=unit.upper(),
                            help=f'peak |{name}| limit ({unit})')
    parser.add_argument('--min-time', action='store_true',
                        help='shortest duration within the limits (Table I torque, 24 V '
                             'unless given)')
    for flag, metavar, default, text in MODE_OPTIONS:
        # None when not given: the mode's options apply only with --mode-frequency
        parser.add_argument(f'--{flag}', type=_number, default=None, metavar=metavar,
                            help=text + ('' if default is None else f' (default {default:g})'))
    parser.add_argument('--json', action='store_true', help='one JSON object, SI units')
    parser.add_argument('--csv', metavar='FILE', type=_file_name, help='time series, SI units')
    parser.add_argument('--plot', metavar='FILE.png', type=_file_name,
                        help="figures like the paper's Fig. 3-6")
    return parser


def _file_name(text: str) -> str:
    if not text:
        raise argparse.ArgumentTypeError('empty file name')
    return text


def request_from(args: argparse.Namespace) -> PlanRequest:
    """Turn parsed options into a request; contradictions raise ValueError."""
    method = Method.parse(args.method)
    if args.min_time and args.duration is not None:
        raise ValueError('--min-time chooses the duration: do not give --duration '
                         f'({args.duration:g})')
    if args.b is not None and method is not Method.PAPER_B:
        raise ValueError(f'--b {args.b:g} applies only to --method paper-b')
    if args.angle_deg == 0.0:
        raise ValueError('--angle-deg 0 asks for no move')
    limits = Limits(**{name: getattr(args, f'max_{name}') for name in UNITS
                       if getattr(args, f'max_{name}') is not None})
    start, angle = math.radians(args.start_deg), math.radians(args.angle_deg)
    if angle == 0.0:
        raise ValueError(f'--angle-deg {args.angle_deg!r} is too small to move (0 rad)')
    moved = (start + angle) - start
    if abs(moved - angle) > ANGLE_TOLERANCE:
        raise ValueError(f'--start-deg {args.start_deg:g} is too large for --angle-deg '
                         f'{args.angle_deg:g} to be planned as asked: floats there would move '
                         f'{math.degrees(moved):.10g} deg')
    duration = PAPER_DURATION if args.duration is None else args.duration
    mode = mode_settings(args)
    return PlanRequest(start=start, target=start + angle,
                       duration=duration, method=method,
                       b=PAPER_B if args.b is None else args.b, limits=limits,
                       min_time=args.min_time, mode=mode_from(mode),
                       max_residual_vibration=mode['max-residual'],
                       frequency_tolerance=mode['frequency-tolerance'])


def mode_settings(args: argparse.Namespace) -> dict[str, Optional[float]]:
    """MODE_OPTIONS' values by flag, their defaults where not given; without
    --mode-frequency the others are refused if given (they would be dropped unseen)."""
    given = {flag: getattr(args, flag.replace('-', '_')) for flag, *_ in MODE_OPTIONS}
    if given['mode-frequency'] is None:
        flag, value = next(((f, v) for f, v in given.items() if v is not None), (None, None))
        if flag is not None:
            raise ValueError(f'--{flag} {value:g} applies only with --mode-frequency')
    return {flag: default if given[flag] is None else given[flag]
            for flag, _, default, _ in MODE_OPTIONS}


def mode_from(settings: dict[str, Optional[float]]) -> Optional[Mode]:
    """The mode of mode_settings, None without a frequency."""
    if settings['mode-frequency'] is None:
        return None
    return Mode(settings['mode-frequency'], settings['mode-damping'], settings['mode-lever'])


def as_json(result: PlanResult) -> dict:
    """The keys of doc/interface.md, SI units."""
    profile, peaks, request = result.profile, result.peaks, result.request
    phases = lambda name: None if profile is None else getattr(profile, name)  # noqa: E731
    return {
        'method': request.method.value,
        'start_rad': request.start,
        'angle_rad': request.angle,
        'duration_s': result.duration,
        't1_s': phases('t1'),
        'theta1_rad': phases('theta1'),
        't2_s': phases('t2'),
        'theta2_rad': phases('theta2'),
        'cruise_velocity_rad_s': phases('cruise_velocity'),
        'peak_velocity_rad_s': peaks.velocity,
        'peak_acceleration_rad_s2': peaks.acceleration,
        'peak_jerk_rad_s3': peaks.jerk,
        'peak_voltage_v': peaks.voltage,
        'peak_torque_nm': peaks.torque,
        'binding_limit': result.binding_limit,
        'compute_time_s': result.compute_time,
        'evaluations': result.evaluations,
        'min_time': request.min_time,
        **vibration_json(result),
    }


def vibration_json(result: PlanResult) -> dict:
    """interface.md's residual keys (null when rigid) and, when shaped, the shaping."""
    found, shaper = result.vibration, result.vibration and result.vibration.shaper
    data = {'residual_vibration_m': result.residual_vibration,
            'residual_vibration_band_m': result.residual_vibration_band,
            'shaper': None if shaper is None else shaper.name,
            'shaper_times_s': None if shaper is None else list(shaper.times),
            'shaper_amplitudes': None if shaper is None else list(shaper.amplitudes),
            'base_duration_s': None if shaper is None else found.motion.base.t3,
            'points': len(result.points().times)}
    if found is not None:
        data['peak_deflection_m'] = peak_deflection_of(result)
    return data


def peak_deflection_of(result: PlanResult) -> float:
    """Largest |q| during the motion, from the points the controller rebuilds."""
    points = result.points()
    return peak_deflection(list(points.times), points.coefficients(2).tolist(),
                           result.request.mode)[0]


def as_table(result: PlanResult) -> str:
    """The numbers people read, in degrees."""
    p, k, request = result.profile, result.peaks, result.request
    deg = math.degrees
    rows = [('method', request.method.value),
            ('move', f'{deg(request.start):.3f} -> {deg(request.target):.3f} deg')]
    if p is not None:
        rows += [('t1', f'{p.t1:.6f} s'), ('theta1', f'{deg(p.theta1):.4f} deg'),
                 ('t2', f'{p.t2:.6f} s'), ('theta2', f'{deg(p.theta2):.4f} deg'),
                 ('cruise velocity', f'{deg(p.cruise_velocity):,.2f} deg/s')]
    rows += [('t3', f'{result.duration:.6f} s'), *vibration_rows(result)]
    rows += [
        ('peak velocity', f'{deg(k.velocity):,.2f} deg/s'),
        ('peak acceleration', f'{deg(k.acceleration):,.1f} deg/s^2'),
        ('peak jerk', f'{deg(k.jerk):,.0f} deg/s^3'),
        ('peak voltage', f'{k.voltage:.3f} V'),
        ('peak torque', f'{k.torque:.4f} N m'),
        ('binding limit', result.binding_limit or '-'),
        ('profile evaluations', str(result.evaluations) if result.evaluations else '-'),
        ('compute time', f'{result.compute_time * 1e3:.3f} ms'),
    ]
    width = max(len(name) for name, _ in rows)
    return '\n'.join(f'{name:<{width}}  {value}' for name, value in rows)


def vibration_rows(result: PlanResult) -> list[tuple[str, str]]:
    """Shaper and residual vibration rows, when a mode is declared."""
    found = result.vibration
    if found is None:
        return []
    shaper = found.shaper
    rows = [('shaper', '-' if shaper is None else
             f'{shaper.name} ({len(shaper.times)} impulses over {shaper.length * 1e3:.2f} ms, '
             f'base {found.motion.base.t3:.6f} s)'),
            ('residual vibration', f'{found.residual * 1e6:.3f} um at '
                                   f'{result.request.mode.frequency:g} Hz'),
            ('  worst over band', f'{found.band_residual * 1e6:.3f} um (bound '
                                  f'{result.request.max_residual_vibration * 1e6:g} um)'),
            ('peak deflection', f'{peak_deflection_of(result) * 1e6:,.1f} um during the motion')]
    return rows


def csv_rows(result: PlanResult) -> int:
    """How many rows write_csv writes."""
    return math.ceil(result.duration / CSV_SPACING) + 1


def write_csv(path: str, result: PlanResult) -> None:
    """The trajectory as the controller rebuilds it from the points, at most CSV_SPACING
    apart; with a mode, the tip deflection q too."""
    points, motor = result.points(), result.request.motor
    t = np.linspace(0.0, points.duration, csv_rows(result))
    position, velocity, acceleration = points.sample(t)
    jerk = points.evaluate(t, 3)
    columns = [t, position, velocity, acceleration, jerk, motor.voltage(velocity, acceleration),
               motor.torque(velocity, acceleration)]
    header = 't_s,position_rad,velocity_rad_s,acceleration_rad_s2,jerk_rad_s3,voltage_v,torque_nm'
    if result.request.mode is not None:
        breakpoints, pieces = list(points.times), points.coefficients(2).tolist()
        columns.append([deflection(breakpoints, pieces, result.request.mode, float(x))
                        for x in t])
        header += ',deflection_m'
    np.savetxt(path, np.column_stack(columns), delimiter=',', header=header, comments='',
               fmt='%.17g')


def write_plot(path: str, result: PlanResult) -> None:
    from cover_planner.figures import plot_profiles

    request, duration = result.request, result.duration
    label = f'{request.method.value} (t3 = {duration:.4f} s)'
    profiles = {label: result.points()}
    for b in (0.21, 0.302):
        if duration >= paper_duration_floor(b):  # a few ns: t1 = b t3 rounds to none
            profiles[f'paper, b = {b}'] = paper_profile(request.start, request.target,
                                                        duration, b)
    plot_profiles(path, profiles, request.mode)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    # floats past their range in an absurd request are refused below, not printed as warnings
    with np.errstate(all='ignore'):
        try:
            checked_outputs(args)
            result = plan(request_from(args))
        except ValueError as error:
            sys.stderr.write(f'cover-plan: error: {error}\n')
            return 2
        if not result.ok:
            sys.stderr.write(f'cover-plan: {coded(result.status, result.message)}\n')
            return 2
        if args.csv and csv_rows(result) > MAX_CSV_ROWS:
            sys.stderr.write(f'cover-plan: error: --csv {args.csv}: {result.duration:g} s at '
                             f'{CSV_SPACING * 1e3:g} ms is {csv_rows(result):.3g} rows, more '
                             f'than {MAX_CSV_ROWS:.0e}\n')
            return 2
        for path, write in ((args.csv, write_csv), (args.plot, write_plot)):
            if path is not None:
                try:
                    write(path, result)
                except OSError as error:
                    sys.stderr.write(f'cover-plan: error: cannot write {path!r}: '
                                     f'{error.strerror or error}\n')
                    return 2
        print(json.dumps(as_json(result)) if args.json else as_table(result))
    return 0


def checked_outputs(args: argparse.Namespace) -> None:
    """Refuse, before planning, output paths that cannot be written as given."""
    if args.csv is not None and os.path.isdir(args.csv):
        raise ValueError(f'--csv {args.csv}: is a directory')
    if args.plot is not None:
        from cover_planner.figures import figure_path_problem
        problem = figure_path_problem('--plot', args.plot)
        if problem:
            raise ValueError(problem)


if __name__ == '__main__':
    sys.exit(main())

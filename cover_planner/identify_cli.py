"""cover-identify BAG: estimate the cover's mode (frequency, damping, lever) and the motor
(K1, Tm of eq. 23) from a recording: joint_states give theta, cover/tip_deflection the
deflection q, cover/voltage_command the voltage u.

The bag is a rosbag2 folder from cover-record or `ros2 bag record -s mcap`. By default
each part whose topic the bag holds is fitted (the mode with cover/tip_deflection, the
motor with cover/voltage_command); --only picks one. Voltage commands are read as the
stamped sensor_msgs/JointState (effort = volts, applied from header.stamp) or, from older
recordings, std_msgs/Float64 (applied from their receive time). Prints the estimates with
one-sigma uncertainties and one line of YAML for the parameter file, or with --json one
JSON object in SI units.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from cover_planner.bag import BagError, read_topics
from cover_planner.identify import WHOLE_RECORD, Identification, IdentificationError, \
    identify, one_move, resample
from cover_planner.identify_motor import COMMAND_TIMEOUT, MAX_VOLTAGE, MotorIdentification, \
    MotorRecord, identify_motor, receipt_instants

JOINT_STATES = 'joint_states'
TIP_DEFLECTION = 'cover/tip_deflection'
VOLTAGE_COMMAND = 'cover/voltage_command'
DEFAULT_JOINT = 'cover_joint'
PARTS = ('mode', 'motor')


class _Parser(argparse.ArgumentParser):
    """Bad options end with status 2 and one line on standard error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f'cover-identify: error: {message}\n')
        raise SystemExit(2)


def stamp(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def read_bag(folder: Path, namespace: str) -> tuple[str, dict]:
    """(topic prefix, {topic: [(receive ns, message)]}) for the three topics."""
    prefix = namespace.rstrip('/') + '/'
    return prefix, read_topics(folder, [prefix + t for t in
                                        (JOINT_STATES, TIP_DEFLECTION, VOLTAGE_COMMAND)])


def state_rows(topics: dict, prefix: str, joint: str) -> np.ndarray:
    """(receive s, stamp s, position rad) of the joint's joint_states, one row each."""
    rows = [(1e-9 * received, stamp(m), m.position[m.name.index(joint)])
            for received, m in topics[prefix + JOINT_STATES]
            if joint in m.name and len(m.position) == len(m.name)]
    if not rows:
        raise IdentificationError(f'no motion: the bag has no {prefix}{JOINT_STATES} messages '
                                  f'with a position of joint {joint}')
    return np.array(rows)


def series(topics: dict, prefix: str, joint: str) -> tuple:
    """(state times, positions, deflection times, deflections) from the bag's stamps."""
    tips = topics[prefix + TIP_DEFLECTION]
    if not tips:
        raise IdentificationError(f'no tip deflection: the bag has no {prefix}{TIP_DEFLECTION} '
                                  f'messages (the sim publishes them when mode_frequency > 0)')
    state = state_rows(topics, prefix, joint)
    tip = np.array([(stamp(m), m.vector.z) for _, m in tips])
    return state[:, 1], state[:, 2], tip[:, 0], tip[:, 1]


def command_rows(topics: dict, prefix: str, joint: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """(instants or receive times s, volts, stamped) of the voltage commands: a JointState's
    effort of the joint (or its only effort when it names no joint) from header.stamp, a
    Float64's data from its receive time."""
    commands = topics[prefix + VOLTAGE_COMMAND]
    if not commands:
        raise IdentificationError(f'no voltage commands: the bag has no {prefix}'
                                  f'{VOLTAGE_COMMAND} messages (the controller publishes them)')
    rows, stamped = [], hasattr(commands[0][1], 'effort')
    for received, m in commands:
        if not stamped:
            rows.append((1e-9 * received, m.data))
        elif joint in m.name and len(m.effort) == len(m.name):
            rows.append((stamp(m), m.effort[m.name.index(joint)]))
        elif not m.name and len(m.effort) == 1:
            rows.append((stamp(m), m.effort[0]))
    if not rows:
        raise IdentificationError(f'no voltage commands: no {prefix}{VOLTAGE_COMMAND} message '
                                  f'carries an effort for joint {joint}')
    table = np.array(rows, dtype=float)
    return table[:, 0], table[:, 1], stamped


def motor_record(topics: dict, prefix: str, joint: str) -> MotorRecord:
    """Commands on the joint_states stamps' clock and the joint's positions."""
    instants, volts, stamped = command_rows(topics, prefix, joint)
    state = state_rows(topics, prefix, joint)
    if not stamped:
        instants = receipt_instants(instants, state[:, 0], state[:, 1])
    return MotorRecord(instants, volts, state[:, 1], state[:, 2])


def parts_to_fit(topics: dict, prefix: str, only: Optional[str]) -> tuple[str, ...]:
    """--only's part, or each part whose topic the bag holds."""
    if only is not None:
        return (only,)
    parts = tuple(p for p, topic in zip(PARTS, (TIP_DEFLECTION, VOLTAGE_COMMAND))
                  if topics[prefix + topic])
    if not parts:
        raise IdentificationError(
            f'nothing to identify: no tip deflection (no {prefix}{TIP_DEFLECTION} messages, '
            f'for the mode) and no voltage commands (no {prefix}{VOLTAGE_COMMAND} messages, '
            f'for the motor) in the bag')
    return parts


def print_mode(folder: Path, move: int, result: Identification) -> None:
    m, record = result.mode, result.record
    free = record.time[-1] - result.motion_end
    print(f'mode identified from {folder}, move {move}: {record.time.size} samples, moving '
          f'{result.motion_start:.3f}-{result.motion_end:.3f} s, {free:.3f} s after it')
    print(f'mode_frequency  {m.frequency:12.5f} Hz  +- {result.frequency_std:.2g}')
    print(f'mode_damping    {m.damping:12.5f}     +- {result.damping_std:.2g}')
    print(f'mode_lever      {m.lever:12.5f} m   +- {result.lever_std:.2g}')
    print(f'fit residual    {result.residual_rms * 1e6:12.3f} um rms')
    if result.fit == WHOLE_RECORD:
        print("note: from the whole record: the vibration after the move is too faint to fit "
              "alone, and the move's theta'' carries the position noise (a 61 Hz mode came out "
              "6 % off in frequency, 39 % in damping); identify from a move planned without a "
              "mode")


def print_motor(folder: Path, result: MotorIdentification, max_voltage: float) -> None:
    print(f'motor identified from {folder}: {result.samples} samples over '
          f'{result.fit_end - result.fit_start:.3f} s, {result.commands} commands '
          f'({result.clamped} clamped to +-{max_voltage:g} V)')
    print(f'motor_gain           {result.gain:12.6f} rad/(V s)  +- {result.gain_std:.2g}')
    print(f'motor_time_constant  {result.time_constant:12.6f} s          '
          f'+- {result.time_constant_std:.2g}')
    if result.load_voltage is not None:
        print(f'load (K2 Mc / K1)    {result.load_voltage:12.6f} V          '
              f'+- {result.load_voltage_std:.2g}')
    print(f'fit residual         {result.residual_rms * 1e6:12.3f} urad rms (position noise '
          f'{result.noise * 1e6:.3f} urad)')


def misfit_warning(result: MotorIdentification) -> str:
    return (f'cover-identify: warning: the motor fit leaves {result.residual_rms:.3g} rad rms, '
            f'{result.residual_rms / max(result.noise, 1e-12):.0f} times the position noise: '
            f'the voltage does not explain the motion (late commands, a load torque, '
            f'another command_timeout or supply?)\n')


def finite(text: str) -> float:
    """A finite float (argparse names the option when this fails)."""
    value = float(text)
    if not np.isfinite(value):
        raise ValueError(text)
    return value


def positive(text: str) -> float:
    """A finite float > 0 (argparse names the option when this fails)."""
    value = float(text)
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(text)
    return value


def _arguments(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    parser = _Parser(prog='cover-identify', description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', metavar='BAG', type=Path, help='rosbag2 folder (MCAP)')
    parser.add_argument('--json', action='store_true', help='one JSON object, SI units')
    parser.add_argument('--only', choices=PARTS, default=None,
                        help='fit only the mode or only the motor (default: each part whose '
                             'topic the bag holds)')
    parser.add_argument('--plot', metavar='FILE', help='plot measured against fitted deflection')
    parser.add_argument('--joint', default=DEFAULT_JOINT,
                        help='joint name in joint_states (default %(default)s)')
    parser.add_argument('--namespace', default='/',
                        help='namespace of the topics (default %(default)s)')
    parser.add_argument('--move', type=int, default=None, metavar='N',
                        help='which move of the bag to use for the mode, from 0 (default: the '
                             'one that leaves the largest free vibration)')
    parser.add_argument('--max-voltage', type=positive, default=MAX_VOLTAGE, metavar='V',
                        help="the drive's supply: commands beyond +-V applied as +-V "
                             '(default %(default)g, the sim\'s max_voltage)')
    parser.add_argument('--command-timeout', type=positive, default=COMMAND_TIMEOUT, metavar='S',
                        help="the drive's watchdog: 0 V this long after the last command "
                             "(default %(default)g, the sim's command_timeout)")
    parser.add_argument('--command-delay', type=finite, default=0.0, metavar='S',
                        help="the drive's output latency: each command applies S after its "
                             'stamp (default %(default)g)')
    parser.add_argument('--no-load', dest='load', action='store_false',
                        help='fit no constant load (by default its equivalent voltage '
                             'K2 Mc / K1 is fitted too)')
    return parser.parse_args(argv)


def fit_parts(args: argparse.Namespace) -> tuple[dict, dict]:
    """({part: result}, {part: error text}) of the parts to fit; raises the error itself
    when the bag cannot be read or nothing is left to fit."""
    prefix, topics = read_bag(args.bag, args.namespace)
    results, failures = {}, {}
    for part in parts_to_fit(topics, prefix, args.only):
        try:
            if part == 'mode':
                record, move = one_move(resample(*series(topics, prefix, args.joint)),
                                        args.move)
                results[part] = (identify(record), move)
            else:
                results[part] = (identify_motor(motor_record(topics, prefix, args.joint),
                                                args.max_voltage, args.command_timeout,
                                                args.command_delay, args.load), None)
        except IdentificationError as error:
            failures[part] = str(error)
    return results, failures


def report(args: argparse.Namespace, results: dict) -> None:
    """The JSON object or the table, with its one line of YAML."""
    mode, move = results.get('mode', (None, None))
    motor = results.get('motor', (None, None))[0]
    if args.plot and mode is not None:
        from cover_planner.figures import plot_identification
        plot_identification(args.plot, mode.record.time, mode.record.deflection,
                            mode.fitted, (mode.motion_start, mode.motion_end),
                            f'{args.bag}: {mode.yaml_snippet()}')
    if args.json:
        print(json.dumps({**(mode.as_json() if mode else {}),
                          **({'move': move} if mode else {}),
                          **(motor.as_json() if motor else {})}))
        return
    if mode is not None:
        print_mode(args.bag, move, mode)
    if motor is not None:
        print_motor(args.bag, motor, args.max_voltage)
    items = [r.yaml_items() for r in (mode, motor) if r is not None]
    print('parameters: {' + ', '.join(items) + '}')


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Exit 2 with one line when a part asked for (--only) or every part fails; a part
    that fails beside one that succeeds is named in a warning line."""
    args = _arguments(argv)
    try:
        results, failures = fit_parts(args)
    except (BagError, IdentificationError) as error:
        sys.stderr.write(f'cover-identify: {error}\n')
        return 2
    if not results:
        if len(failures) == 1:
            sys.stderr.write(f'cover-identify: {next(iter(failures.values()))}\n')
        else:
            sys.stderr.write('cover-identify: ' + '; '.join(
                f'{part} not identified: {text}' for part, text in failures.items()) + '\n')
        return 2
    for part, text in failures.items():
        sys.stderr.write(f'cover-identify: warning: {part} not identified: {text}\n')
    motor = results.get('motor', (None,))[0]
    if motor is not None and motor.misfit:
        sys.stderr.write(misfit_warning(motor))
    report(args, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())

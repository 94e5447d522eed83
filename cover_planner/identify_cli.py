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

from cover_planner.bag import BagError, BagTopics, read_topics
from cover_planner.cli import OneLineParser
from cover_planner.identify import WHOLE_RECORD, ChoiceError, Identification, \
    IdentificationError, identify, one_move, resample
from cover_planner.identify_motor import COMMAND_TIMEOUT, MAX_VOLTAGE, MotorIdentification, \
    MotorRecord, check_supply, check_watchdog, identify_motor, receipt_instants

JOINT_STATES = 'joint_states'
TIP_DEFLECTION = 'cover/tip_deflection'
VOLTAGE_COMMAND = 'cover/voltage_command'
DEFAULT_JOINT = 'cover_joint'
PARTS = ('mode', 'motor')
#: each topic's message types: commands from older recordings are std_msgs/Float64
TOPIC_TYPES = {JOINT_STATES: ('sensor_msgs/msg/JointState',),
               TIP_DEFLECTION: ('geometry_msgs/msg/Vector3Stamped',),
               VOLTAGE_COMMAND: ('sensor_msgs/msg/JointState', 'std_msgs/msg/Float64')}
#: of the topics a bag holds instead of the wanted ones, this many are named
NAMED_TOPICS = 8


def stamp(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def read_bag(folder: Path, namespace: str) -> tuple[str, BagTopics]:
    """(topic prefix, the three topics' messages and the names of all the bag holds)."""
    prefix = namespace.rstrip('/') + '/'
    return prefix, read_topics(folder, {prefix + t: types for t, types in TOPIC_TYPES.items()})


def held_topics(bag: BagTopics, prefix: str) -> str:
    """What the bag holds, and the --namespace under which it holds the wanted topics."""
    if not bag.held:
        return 'it holds no topics'
    more = len(bag.held) - NAMED_TOPICS
    names = ', '.join(bag.held[:NAMED_TOPICS]) + (f' and {more} more' if more > 0 else '')
    spaces = sorted({h[:-len(t)] for h in bag.held for t in TOPIC_TYPES if h.endswith('/' + t)}
                    - {'/' + prefix.lstrip('/')})
    hint = ' or '.join(s.rstrip('/') or '/' for s in spaces)
    return f'it holds {names}' + (f' (--namespace {hint}?)' if hint else '')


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
    if any(hasattr(m, 'effort') != stamped for _, m in commands):
        raise IdentificationError(f'{prefix}{VOLTAGE_COMMAND} holds both stamped (JointState) '
                                  f'and unstamped (Float64) commands: their instants differ')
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


def parts_to_fit(bag: BagTopics, prefix: str, args: argparse.Namespace) -> tuple[str, ...]:
    """--only's part, or each part whose topic the bag holds (and the mode that --move or
    --plot ask for); IdentificationError, naming the topics the bag does hold, when it
    holds none of the three (another namespace?) or nothing to fit."""
    topics = bag.messages
    if any(topics[prefix + t] for t in TOPIC_TYPES):
        if args.only is not None:
            return (args.only,)
        asked = args.move is not None or args.plot is not None
        parts = tuple(p for p, topic in zip(PARTS, (TIP_DEFLECTION, VOLTAGE_COMMAND))
                      if topics[prefix + topic] or (p == 'mode' and asked))
        if parts:
            return parts
    raise IdentificationError(
        f'nothing to identify: no tip deflection (no {prefix}{TIP_DEFLECTION} messages, '
        f'for the mode) and no voltage commands (no {prefix}{VOLTAGE_COMMAND} messages, '
        f'for the motor) in the bag; {held_topics(bag, prefix)}')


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


def check_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse, before the bag is read, options that cannot be honoured."""
    if args.move is not None and args.move < 0:
        parser.error(f'argument --move: {args.move}: moves are numbered from 0')
    try:
        check_supply(args.max_voltage)
    except IdentificationError as error:
        parser.error(f'argument --max-voltage: {error}')
    if args.only == 'motor':
        for option, value in (('--plot', args.plot), ('--move', args.move)):
            if value is not None:
                parser.error(f'{option} {value} is for the mode: not with --only motor')
    if args.plot is not None:
        from cover_planner.figures import figure_path_problem
        problem = figure_path_problem('--plot', args.plot)
        if problem:
            parser.error(problem)


def _arguments(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    parser = OneLineParser(prog='cover-identify', description=__doc__,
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
    args = parser.parse_args(argv)
    check_options(parser, args)
    return args


def mode_input(bag: BagTopics, prefix: str, args: argparse.Namespace) -> tuple:
    """(the record around the move to fit, its number)."""
    return one_move(resample(*series(bag.messages, prefix, args.joint)), args.move)


def motor_input(bag: BagTopics, prefix: str, args: argparse.Namespace) -> MotorRecord:
    """The motor's record, its commands checked against --command-timeout before any fit."""
    record = motor_record(bag.messages, prefix, args.joint)
    check_watchdog(record.command_time, record.voltage, args.command_timeout)
    return record


def fit_mode(data: tuple, args: argparse.Namespace) -> tuple:
    record, move = data
    return identify(record), move


def fit_motor(record: MotorRecord, args: argparse.Namespace) -> tuple:
    return identify_motor(record, args.max_voltage, args.command_timeout, args.command_delay,
                          args.load), None


#: each part's input from the bag (quick) and its fit (the long work)
STEPS = {'mode': (mode_input, fit_mode), 'motor': (motor_input, fit_motor)}


def _attempt(part: str, failures: dict, step, *arguments):
    """step(*arguments), or None with its error's text in failures[part]; a ChoiceError
    (an option that the bag rules out) goes up: what was asked for cannot be done."""
    try:
        return step(*arguments)
    except ChoiceError:
        raise
    except IdentificationError as error:
        failures[part] = str(error)
        return None


def fit_parts(args: argparse.Namespace) -> tuple[dict, dict]:
    """({part: result}, {part: error text}) of the parts to fit, every input read and
    checked before the first fit; raises the error itself when the bag cannot be read,
    nothing is left to fit or an option does not fit the bag (ChoiceError)."""
    prefix, bag = read_bag(args.bag, args.namespace)
    failures: dict = {}
    inputs = {part: _attempt(part, failures, STEPS[part][0], bag, prefix, args)
              for part in parts_to_fit(bag, prefix, args)}
    results = {part: _attempt(part, failures, STEPS[part][1], data, args)
               for part, data in inputs.items() if data is not None}
    return ({p: r for p, r in results.items() if r is not None},
            {p: failures[p] for p in PARTS if p in failures})


def report(args: argparse.Namespace, results: dict) -> None:
    """The JSON object or the table, with its one line of YAML."""
    mode, move = results.get('mode', (None, None))
    motor = results.get('motor', (None, None))[0]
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


def write_plot(args: argparse.Namespace, mode: Optional[Identification]) -> int:
    """The exit status after --plot's figure of the mode's fit: 2, with one line, when it
    cannot be written after all (figures.figure_path_problem tried the path before the fit)."""
    if args.plot is None or mode is None:
        return 0
    from cover_planner.figures import plot_identification
    try:
        plot_identification(args.plot, mode.record.time, mode.record.deflection,
                            mode.fitted, (mode.motion_start, mode.motion_end),
                            f'{args.bag}: {mode.yaml_snippet()}')
    except (OSError, ValueError) as error:
        sys.stderr.write(f"cover-identify: cannot write '{args.plot}': "
                         f"{getattr(error, 'strerror', None) or error}\n")
        return 2
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Exit 2 with one line when a part asked for (--only) or every part fails, or the bag
    rules out an option (--move, --command-timeout); a part that fails beside one that
    succeeds is named in a warning line."""
    args = _arguments(argv)
    try:
        results, failures = fit_parts(args)
    except ChoiceError as error:
        sys.stderr.write(f'cover-identify: error: --{error.name.replace("_", "-")} '
                         f'{error.value:g}: {error.detail}\n')
        return 2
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
    if args.plot is not None and 'mode' not in results:
        sys.stderr.write(f'cover-identify: warning: --plot {args.plot} not written: the mode '
                         f'was not identified\n')
    motor = results.get('motor', (None,))[0]
    if motor is not None and motor.misfit:
        sys.stderr.write(misfit_warning(motor))
    report(args, results)
    return write_plot(args, results.get('mode', (None,))[0])


if __name__ == '__main__':
    sys.exit(main())

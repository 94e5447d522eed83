"""cover-identify BAG: estimate the cover's mode (frequency, damping, lever) from a recorded
move: joint_states give theta, cover/tip_deflection the deflection q.

The bag is a rosbag2 folder from cover-record or `ros2 bag record -s mcap`. Prints the
estimates with one-sigma uncertainties and a line of YAML for the parameter file, or
with --json one JSON object in SI units.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from cover_planner.bag import BagError, read_topics
from cover_planner.identify import Identification, IdentificationError, identify, one_move, \
    resample

JOINT_STATES = 'joint_states'
TIP_DEFLECTION = 'cover/tip_deflection'
DEFAULT_JOINT = 'cover_joint'


class _Parser(argparse.ArgumentParser):
    """Bad options end with status 2 and one line on standard error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f'cover-identify: error: {message}\n')
        raise SystemExit(2)


def stamp(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def series(folder: Path, joint: str, namespace: str) -> tuple:
    """(state times, positions, deflection times, deflections) from the bag's stamps."""
    prefix = namespace.rstrip('/') + '/'
    topics = read_topics(folder, [prefix + JOINT_STATES, prefix + TIP_DEFLECTION])
    states, tips = topics[prefix + JOINT_STATES], topics[prefix + TIP_DEFLECTION]
    if not tips:
        raise IdentificationError(f'no tip deflection: the bag has no {prefix}{TIP_DEFLECTION} '
                                  f'messages (the sim publishes them when mode_frequency > 0)')
    rows = [(stamp(m), m.position[m.name.index(joint)]) for _, m in states
            if joint in m.name and len(m.position) == len(m.name)]
    if not rows:
        raise IdentificationError(f'no motion: the bag has no {prefix}{JOINT_STATES} messages '
                                  f'with a position of joint {joint}')
    state = np.array(rows)
    tip = np.array([(stamp(m), m.vector.z) for _, m in tips])
    return state[:, 0], state[:, 1], tip[:, 0], tip[:, 1]


def print_table(folder: Path, move: int, result: Identification) -> None:
    m, record = result.mode, result.record
    free = record.time[-1] - result.motion_end
    print(f'mode identified from {folder}, move {move}: {record.time.size} samples, moving '
          f'{result.motion_start:.3f}-{result.motion_end:.3f} s, {free:.3f} s after it')
    print(f'mode_frequency  {m.frequency:12.5f} Hz  +- {result.frequency_std:.2g}')
    print(f'mode_damping    {m.damping:12.5f}     +- {result.damping_std:.2g}')
    print(f'mode_lever      {m.lever:12.5f} m   +- {result.lever_std:.2g}')
    print(f'fit residual    {result.residual_rms * 1e6:12.3f} um rms')
    print(f'parameters: {result.yaml_snippet()}')


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = _Parser(prog='cover-identify', description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', metavar='BAG', type=Path, help='rosbag2 folder (MCAP)')
    parser.add_argument('--json', action='store_true', help='one JSON object, SI units')
    parser.add_argument('--plot', metavar='FILE', help='plot measured against fitted deflection')
    parser.add_argument('--joint', default=DEFAULT_JOINT,
                        help='joint name in joint_states (default %(default)s)')
    parser.add_argument('--namespace', default='/',
                        help='namespace of the topics (default %(default)s)')
    parser.add_argument('--move', type=int, default=None, metavar='N',
                        help='which move of the bag to use, from 0 (default: the one that '
                             'leaves the largest free vibration)')
    args = parser.parse_args(argv)
    try:
        record, move = one_move(resample(*series(args.bag, args.joint, args.namespace)),
                                args.move)
        result = identify(record)
    except (BagError, IdentificationError) as error:
        sys.stderr.write(f'cover-identify: {error}\n')
        return 2
    if args.plot:
        from cover_planner.figures import plot_identification
        plot_identification(args.plot, result.record.time, result.record.deflection,
                            result.fitted, (result.motion_start, result.motion_end),
                            f'{args.bag}: {result.yaml_snippet()}')
    if args.json:
        print(json.dumps({**result.as_json(), 'move': move}))
    else:
        print_table(args.bag, move, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())

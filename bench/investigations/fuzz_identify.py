"""A fuzz of cover-identify over damaged recordings: a synthetic move (cover_sim) with its
tip deflection, written as cover-record writes a bag after one or more random mutations
(non-finite values, repeated, reversed or jumping stamps, a few samples, no motion, huge
volts), and cover-identify run on it in this process. Each run must end with exit 0 or 2
and no traceback; anything else is printed (an investigation, not a test).

Run: .venv/bin/python -W ignore bench/investigations/fuzz_identify.py [--seed S] [--count N]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import signal
import struct
import sys
import tempfile
import traceback
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'test'))
from motor_bag import write  # noqa: E402

from cover_planner.identify_cli import main as identify  # noqa: E402
from cover_planner.vibration import Mode  # noqa: E402
from cover_sim.synthetic_motor import Move, draw_motor, record_with_tip  # noqa: E402

#: seconds a run may take before it counts as a hang
ALARM = 60
FIELDS = ('command_time', 'voltage', 'state_time', 'position', 'tip')


def _mutate(rng, arrays: dict) -> str:
    """One random damage to one of the arrays, in place; its description."""
    name = FIELDS[rng.integers(len(FIELDS))]
    values = arrays[name]
    n = values.size
    kind = rng.integers(9)
    if n == 0:
        return f'{name}: empty already'
    i = int(rng.integers(n))
    if kind == 0:
        values[i] = (np.nan, np.inf, -np.inf)[rng.integers(3)]
        return f'{name}[{i}] = {values[i]}'
    if kind == 1:
        j = min(n, i + int(rng.integers(1, 50)))
        values[i:j] = values[i:j][::-1]
        return f'{name}[{i}:{j}] reversed'
    if kind == 2:
        values[i:] += float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, 3))
        return f'{name}[{i}:] jumps'
    if kind == 3:
        values[i] = values[max(i - 1, 0)]
        return f'{name}[{i}] repeats'
    if kind == 4:
        keep = int(rng.integers(0, 6))
        arrays[name] = values[:keep].copy()
        return f'{name} cut to {keep}'
    if kind == 5:
        values[:] = values[0]
        return f'{name} constant'
    if kind == 6:
        values[i] = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(6, 30))
        return f'{name}[{i}] = {values[i]:g}'
    if kind == 7:
        values *= 10 ** rng.uniform(-12, -3)
        return f'{name} scaled down'
    arrays[name] = values[: n // 2].copy()
    return f'{name} halved'


def _alarm(signum, frame):
    raise TimeoutError('hang')


def run(seed: int, count: int) -> int:
    rng = np.random.default_rng(seed)
    motor = draw_motor(rng)
    recorded, tip = record_with_tip(motor, Mode(30.0, 0.02, 0.3), rng, move=Move(spikes=0))
    tip = tip + rng.normal(0.0, 1e-6, tip.size)
    failures, codes = 0, {}
    signal.signal(signal.SIGALRM, _alarm)
    for case in range(count):
        arrays = {f: np.array(getattr(recorded, f), dtype=float) for f in FIELDS[:4]}
        arrays['tip'] = np.array(tip, dtype=float)
        done = [_mutate(rng, arrays) for _ in range(int(rng.integers(1, 4)))]
        if arrays['state_time'].size != arrays['position'].size or \
                arrays['tip'].size != arrays['state_time'].size:
            size = min(arrays['state_time'].size, arrays['position'].size, arrays['tip'].size)
            for f in ('state_time', 'position', 'tip'):
                arrays[f] = arrays[f][:size]
        if arrays['command_time'].size != arrays['voltage'].size:
            size = min(arrays['command_time'].size, arrays['voltage'].size)
            arrays['command_time'], arrays['voltage'] = (arrays['command_time'][:size],
                                                         arrays['voltage'][:size])
        folder = Path(tempfile.mkdtemp(prefix='fuzz_identify_'))
        err = io.StringIO()
        try:
            mutated = replace(recorded, **{f: arrays[f] for f in FIELDS[:4]})
            try:
                bag = write(folder / 'bag', mutated, tip=arrays['tip'])
            except (OverflowError, ValueError, struct.error):
                # a stamp no message holds (non-finite, or beyond int32 seconds)
                codes['unwritable'] = codes.get('unwritable', 0) + 1
                continue
            signal.alarm(ALARM)
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                try:
                    code = identify([str(bag), '--json'])
                except SystemExit as exit:
                    code = exit.code
            signal.alarm(0)
            codes[code] = codes.get(code, 0) + 1
            if code not in (0, 2) or 'Traceback' in err.getvalue():
                failures += 1
                print(f'case {case}: exit {code}: {done}: {err.getvalue()[-300:]!r}')
        except BaseException as error:  # noqa: B902 (what the fuzz is for)
            signal.alarm(0)
            failures += 1
            print(f'case {case}: {done}: {error!r}\n' +
                  ''.join(traceback.format_exc().splitlines(True)[-6:]))
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    print(f'seed {seed}: {count} bags, exits {codes}, {failures} failures')
    return failures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--count', type=int, default=100)
    args = parser.parse_args()
    run(args.seed, args.count)


if __name__ == '__main__':
    main()

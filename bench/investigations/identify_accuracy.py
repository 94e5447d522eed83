"""cover_planner.identify's errors over many random modes, against the independent oracle of
cover_sim/synthetic_move.py (a 120 deg move in 0.2 s, 1e-5 rad position noise, 1 um
deflection noise, as test_identify draws them): the worst and 99th-percentile relative
errors of frequency, damping and lever, and the draws out of the 1 % / 20 % / 5 % bounds.

Three draws: `full`, the whole range (10-80 Hz, zeta 0.005-0.1, L 0.1-0.5 m, seeds as
np.random.default_rng(seed) with test_identify's draw_mode), `corner`, the heavily damped
high modes with a short lever where the errors are largest (65-80 Hz, zeta 0.03-0.1
log-uniform, L 0.1-0.2 m), and `stalls`, the whole range in a closed-loop record of a random
motor in realtime-like timing (cover_sim.synthetic_motor: jitter and stalls of 5-50 ms) put
through resample and one_move as cover-identify does; its draws that the record's drift
after the commands stop leaves too little free vibration are counted apart. About 2.5 s a
draw, on both CPUs.

Run: .venv/bin/python bench/investigations/identify_accuracy.py [full|corner|stalls]
[--draws 300]
"""
from __future__ import annotations

import argparse
import math
from multiprocessing import Pool

import numpy as np

from cover_planner.identify import IdentificationError, Record, identify, one_move, resample
from cover_planner.vibration import Mode
from cover_sim.synthetic_motor import Move, draw_motor, record_with_tip
from cover_sim.synthetic_move import BOUNDS, DEFLECTION_NOISE, POSITION_NOISE, draw_mode, move


def draw_corner(rng) -> tuple[float, float, float]:
    return (float(rng.uniform(65.0, 80.0)),
            float(math.exp(rng.uniform(math.log(0.03), math.log(0.1)))),
            float(rng.uniform(0.1, 0.2)))


def errors(job: tuple[str, int]) -> list[float]:
    """Relative errors of (frequency, damping, lever) for one seed (NaN where the record
    cannot give the mode)."""
    kind, seed = job
    rng = np.random.default_rng(seed)
    if kind == 'stalls':
        motor, truth = draw_motor(rng), draw_mode(rng)
        recorded, tip = record_with_tip(motor, Mode(*truth), rng, realtime=True,
                                        move=Move(spikes=0, after=0.6))
        tip = tip + rng.normal(0.0, DEFLECTION_NOISE, tip.size)
        try:
            record = one_move(resample(recorded.state_time, recorded.position,
                                       recorded.state_time, tip), 0)[0]
            mode = identify(record).mode
        except IdentificationError:
            return [math.nan] * 3
    else:
        truth = (draw_corner if kind == 'corner' else draw_mode)(rng)
        mode = identify(Record(*move(*truth, rng, POSITION_NOISE, DEFLECTION_NOISE))).mode
    return [mode.frequency / truth[0] - 1.0, mode.damping / truth[1] - 1.0,
            mode.lever / truth[2] - 1.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('kind', choices=('full', 'corner', 'stalls'))
    parser.add_argument('--draws', type=int, default=300)
    args = parser.parse_args()
    with Pool(2) as pool:
        found = np.abs(np.array(pool.map(errors, [(args.kind, s) for s in range(args.draws)])))
    refused = np.flatnonzero(np.isnan(found[:, 0]))
    seeds = np.flatnonzero(~np.isnan(found[:, 0]))
    found = found[seeds]
    out = seeds[(found > np.array(BOUNDS)).any(axis=1)]
    print(f'{args.kind}: {args.draws} draws (seeds 0-{args.draws - 1}), {refused.size} '
          f'refused (too little free vibration)')
    for name, row in (('worst', found.max(axis=0)),
                      ('99th percentile', np.percentile(found, 99, axis=0))):
        print(f'  {name:16s} frequency {row[0]:.2%}  damping {row[1]:.1%}  lever {row[2]:.2%}')
    print(f'  out of bounds: {out.size} (seeds {", ".join(map(str, out)) or "none"})')


if __name__ == '__main__':
    main()

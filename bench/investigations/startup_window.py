"""How often a request just after start-up is refused stale_feedback: a sim that idled before
the controller heard it samples the still cover every idle period (20 Hz); a request comes
a uniformly random time after the controller's first sample. The control law alone
(control.ControlLaw, simulated stamps), no ROS.
Run: .venv/bin/python bench/investigations/startup_window.py [--trials N] [--within S]
"""
from __future__ import annotations

import argparse

import numpy as np

from cover_planner.codes import Refused
from cover_planner.control import ControlLaw, ControlSettings
from cover_planner.trajectory import profile_points
from cover_planner.optimal import optimal_profile

MS = 1_000_000


def refused(law_settings: ControlSettings, request_ns: int, idle_ns: int) -> bool:
    law = ControlLaw(law_settings, realtime=False)
    stamp = 0
    while stamp <= request_ns:
        law.feedback(0.0, 0.0, stamp)
        stamp += idle_ns
    try:
        law.accept(profile_points(optimal_profile(0.0, 1.0, 0.2)), request_ns)
    except Refused:
        return True
    return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--trials', type=int, default=2000)
    parser.add_argument('--within', type=float, default=0.2,
                        help='requests come up to this long after the first sample (s)')
    args = parser.parse_args()
    settings = ControlSettings()
    rng = np.random.default_rng(1)
    times = rng.uniform(0.0, args.within, args.trials)
    for low, high in ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.0, args.within)):
        chosen = [t for t in times if low <= t < high]
        count = sum(refused(settings, round(t * 1e9), settings.idle_period_ns) for t in chosen)
        print(f'request {low * 1e3:3.0f}-{high * 1e3:3.0f} ms after the first sample: '
              f'{count} of {len(chosen)} refused ({count / max(len(chosen), 1):.0%})')


if __name__ == '__main__':
    main()

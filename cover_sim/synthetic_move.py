"""An independent oracle for identification tests: the planned move's theta'' through
scipy.signal.lsim of -L / (s^2 + 2 zeta wn s + wn^2), sampled like the sim (1 kHz)."""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from cover_planner.plan import PlanRequest, plan
from cover_planner.vibration import Mode

PERIOD = 1e-3
REST_BEFORE = 0.05
FINE = 20  # oracle steps per sample
#: about a 17-bit encoder's quantisation (4.8e-5 rad steps) and a 1 um deflection sensor
POSITION_NOISE = 1e-5
DEFLECTION_NOISE = 1e-6
#: what identification is held to (doc/recording.md, Measured accuracy): the largest
#: relative errors of the frequency, the damping and the lever
BOUNDS = (0.01, 0.20, 0.05)


def draw_mode(rng) -> tuple[float, float, float]:
    """(Hz, zeta, m) drawn over 10-80 Hz, 0.005-0.1, 0.1-0.5 m (doc/recording.md, Identify)."""
    return (float(rng.uniform(10.0, 80.0)),
            float(math.exp(rng.uniform(math.log(0.005), math.log(0.1)))),
            float(rng.uniform(0.1, 0.5)))


def move(frequency, damping, lever, rng, position_noise=0.0, deflection_noise=0.0,
         after=0.6, angle=math.radians(120.0), duration=0.2, aware=False):
    """Sample times (s), measured hub angle (rad) and tip deflection (m) of a rest-to-rest move
    starting at REST_BEFORE and recorded until `after` s past its end; planned rigid, or for
    the mode (aware: it leaves no vibration)."""
    mode = Mode(frequency, damping, lever) if aware else None
    points = plan(PlanRequest(0.0, angle, duration, mode=mode)).points()
    t = np.arange(0.0, REST_BEFORE + points.duration + after, PERIOD)
    fine = np.arange(0.0, t[-1] + PERIOD / 2, PERIOD / FINE)
    theta, _, acceleration = points.sample(fine - REST_BEFORE)
    natural = 2.0 * math.pi * frequency
    _, q, _ = signal.lsim(([-lever], [1.0, 2.0 * damping * natural, natural**2]),
                          acceleration, fine)
    return (t, theta[::FINE][:t.size] + rng.normal(0.0, position_noise, t.size),
            q[::FINE][:t.size] + rng.normal(0.0, deflection_noise, t.size))

"""Random min-time requests for the tests and benches of optimal.decided_by_one: a torque
and a voltage limit, sometimes a velocity or an acceleration limit too, on random motors."""
from __future__ import annotations

import math

import numpy as np

from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters


def torque_cases(count: int, seed: int):
    """(theta0, move, limits, motor) count times: K1 0.5-5 rad/(V s), Tm 3-100 ms, J 1e-4 to
    1e-2 kg m^2, f 1e-6 to 1e-3 N m s; torque 0.1-5 N m, voltage 5-100 V; a velocity cap
    3-100 rad/s or an acceleration limit 100-3,000 rad/s^2 three times in ten each; moves
    5-360 deg either way from a start within 3 rad of zero."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        motor = MotorParameters(10 ** rng.uniform(-0.3, 0.7), 10 ** rng.uniform(-2.5, -1.0),
                                10 ** rng.uniform(-4.0, -2.0), 10 ** rng.uniform(-6.0, -3.0))
        limits = {'torque': 10 ** rng.uniform(-1.0, 0.7), 'voltage': 10 ** rng.uniform(0.7, 2.0)}
        if rng.random() < 0.3:
            limits['velocity'] = 10 ** rng.uniform(0.5, 2.0)
        if rng.random() < 0.3:
            limits['acceleration'] = 10 ** rng.uniform(2.0, 3.5)
        move = float(rng.choice((-1.0, 1.0))) * math.radians(rng.uniform(5.0, 360.0))
        yield rng.uniform(-3.0, 3.0), move, Limits(**limits), motor

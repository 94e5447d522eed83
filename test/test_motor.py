"""The motor model of eq. 23-26 against scipy.signal as the oracle."""
import math

import numpy as np
import pytest
from scipy import signal

from cover_planner.motor import MotorModel, MotorParameters


def test_zoh_discretisation_matches_cont2discrete():
    params = MotorParameters()
    a_c = np.array([[0.0, 1.0], [0.0, -1.0 / params.time_constant]])
    b_c = np.array([[0.0], [params.gain / params.time_constant]])
    a_d, b_d, *_ = signal.cont2discrete((a_c, b_c, np.eye(2), np.zeros((2, 1))), 1e-3, 'zoh')
    mine_a, mine_b = params.discretise(1e-3)
    assert np.allclose(mine_a, a_d, rtol=0, atol=1e-14)
    assert np.allclose(mine_b, b_d.ravel(), rtol=0, atol=1e-14)


def test_stepping_matches_lsim_of_the_transfer_function():
    params = MotorParameters()
    period = 1e-3
    rng = np.random.default_rng(3)
    voltages = rng.uniform(-24, 24, 400)
    model = MotorModel(params, period, position=0.3)
    positions = [model.position]
    for u in voltages:
        model.step(float(u))
        positions.append(model.position)
    # theta/u = K1 / (Tm s^2 + s), held voltage between samples
    system = signal.lti([params.gain], [params.time_constant, 1.0, 0.0])
    t = np.arange(len(voltages) + 1) * period
    held = np.append(voltages, voltages[-1])
    fine = np.linspace(0, t[-1], 40 * len(voltages) + 1)
    _, reference, _ = signal.lsim(system, held[np.minimum((fine / period + 1e-9).astype(int),
                                                            len(voltages))], fine, interp=False)
    assert np.max(np.abs(np.array(positions) - 0.3 - reference[::40])) < 1e-9


def test_acceleration_and_torque_follow_eq_24_and_21():
    params = MotorParameters()
    model = MotorModel(params, 1e-3)
    model.step(12.0)
    alpha = (params.gain * 12.0 - model.velocity) / params.time_constant
    assert model.acceleration == pytest.approx(alpha)
    assert model.torque() == pytest.approx(params.inertia * alpha + params.damping * model.velocity)


def test_load_torque_enters_through_k2():
    loaded = MotorModel(MotorParameters(load_gain=5.0), 1e-3)
    free = MotorModel(MotorParameters(), 1e-3)
    loaded.step(10.0, load_torque=0.5)
    free.step(10.0 - 5.0 * 0.5 / 1.70)
    assert loaded.velocity == pytest.approx(free.velocity, rel=1e-12)


@pytest.mark.parametrize('field', ['gain', 'time_constant', 'inertia'])
@pytest.mark.parametrize('value', [0.0, -1.0, math.nan, math.inf])
def test_bad_parameters_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        MotorParameters(**{field: value})
